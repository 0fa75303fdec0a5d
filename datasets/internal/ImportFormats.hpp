#pragma once
/// Per-format planners behind PlanImport, and the parsing helpers they share.

#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "datasets/Import.hpp"

namespace keyshape::internal {

ImportPlan PlanTumImport(const ImportConfig& config);
ImportPlan PlanSevenScenesImport(const ImportConfig& config);
ImportPlan PlanRedwoodImport(const ImportConfig& config);

/// `file` itself when absolute, else `folder / file`.
std::filesystem::path Resolve(const std::filesystem::path& folder, const std::filesystem::path& file);
/// All numbers in a text file, whitespace separated; throws InputError on a token that is not a number.
std::vector<double> ReadNumbers(const std::filesystem::path& path);
/// A plan with the source's depth scale and pose source: the flags' when given, else the format's defaults.
ImportPlan StartPlan(const ImportConfig& config, double default_depth_scale, const char* default_pose_source);
/// Fills width and height from the first frame's depth image, applies the --intrinsics override, validates.
void FinishCamera(const ImportConfig& config, ImportPlan& plan);
/// "<format> import of <absolute input>" plus the options that change the result.
std::string DescribeSource(const ImportConfig& config, const std::string& details);

}  // namespace keyshape::internal
