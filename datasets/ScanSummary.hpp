#pragma once
/// `keyshape scan info`: what a scan holds, computed by streaming its frames once.

#include <string>

#include <Eigen/Core>

#include "datasets/Progress.hpp"
#include "datasets/Scan.hpp"

namespace keyshape {

/// Statistics of one scan. Depth statistics are over valid pixels (depth > 0) of all frames.
struct ScanSummary {
  ScanInfo info;
  double depth_min_m = 0;
  double depth_median_m = 0;  ///< to the 1 mm bin
  double depth_max_m = 0;
  double valid_fraction = 0;  ///< valid depth pixels / all pixels
  double trajectory_length_m = 0;   ///< sum of distances between consecutive camera centres
  double rotation_total_deg = 0;    ///< sum of angles between consecutive camera orientations
  Eigen::Vector3d camera_min_m = Eigen::Vector3d::Zero();  ///< bounding box of camera centres, world frame
  Eigen::Vector3d camera_max_m = Eigen::Vector3d::Zero();
};

/// Reads every frame of `scan` once, one at a time. Throws InputError on the first bad frame.
ScanSummary SummarizeScan(const ScanReader& scan, const ProgressCallback& progress = {});
/// Human-readable summary, several lines.
std::string FormatSummaryText(const ScanSummary& summary);
/// The same as a JSON object (2-space indented).
std::string FormatSummaryJson(const ScanSummary& summary);

}  // namespace keyshape
