#pragma once
/// Camera poses T_world_camera (camera-to-world) and their TUM text form "stamp tx ty tz qx qy qz qw".

#include <filesystem>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Geometry>

namespace keyshape {

/// A pose with its stamp: a time in seconds (TUM ground truth) or a frame index (scan poses.txt).
struct StampedPose {
  double stamp = 0;
  Eigen::Isometry3d T_world_camera = Eigen::Isometry3d::Identity();
};

/// Largest |‖q‖ − 1| accepted before a quaternion is normalised; beyond it the line is rejected.
inline constexpr double kQuaternionNormTolerance = 1e-2;

/// Parses "stamp tx ty tz qx qy qz qw" (spaces or tabs). Throws std::invalid_argument saying what is wrong
/// (wrong field count, unparseable number, non-finite value, quaternion far from unit norm).
StampedPose ParseTumLine(std::string_view line);
/// Formats a pose as a TUM line; numbers in their shortest exact decimal form, so reading it back is lossless.
std::string FormatTumLine(const StampedPose& pose);

/// The rigid motion in `values`, a 4x4 matrix row by row (16 numbers), with its rotation re-orthonormalised. Throws
/// std::invalid_argument saying what is wrong: not 16 numbers, a non-finite entry, a last row other than 0 0 0 1, or a
/// 3x3 block that is not a rotation (tolerance 1e-3).
Eigen::Isometry3d RigidFromRowMajor(const std::vector<double>& values);

/// Reads a TUM trajectory, skipping blank lines and '#' comments. Throws InputError naming the file and line.
std::vector<StampedPose> ReadTumTrajectory(const std::filesystem::path& path);
/// Writes a TUM trajectory atomically, one line per pose.
void WriteTumTrajectory(const std::filesystem::path& path, const std::vector<StampedPose>& poses);

}  // namespace keyshape
