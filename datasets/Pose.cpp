#include "datasets/Pose.hpp"

#include <cmath>
#include <fstream>
#include <optional>
#include <stdexcept>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/Text.hpp"

namespace keyshape {

StampedPose ParseTumLine(std::string_view line) {
  const auto tokens = SplitWhitespace(line);
  if (tokens.size() != 8) {
    throw std::invalid_argument("expected 8 numbers \"stamp tx ty tz qx qy qz qw\", got " +
                                std::to_string(tokens.size()) + " fields");
  }
  double values[8];
  for (int i = 0; i < 8; ++i) {
    const auto value = ParseDouble(tokens[i]);
    if (!value) throw std::invalid_argument("cannot parse number '" + std::string(tokens[i]) + "'");
    if (!std::isfinite(*value)) throw std::invalid_argument("non-finite value '" + std::string(tokens[i]) + "'");
    values[i] = *value;
  }
  Eigen::Quaterniond q(values[7], values[4], values[5], values[6]);
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > kQuaternionNormTolerance) {
    throw std::invalid_argument("quaternion (qx qy qz qw) has norm " + FormatDouble(norm) + ", expected 1");
  }
  StampedPose pose;
  pose.stamp = values[0];
  pose.T_world_camera.linear() = q.normalized().toRotationMatrix();
  pose.T_world_camera.translation() = Eigen::Vector3d(values[1], values[2], values[3]);
  return pose;
}

std::string FormatTumLine(const StampedPose& pose) {
  Eigen::Quaterniond q(pose.T_world_camera.rotation());
  if (q.w() < 0) q.coeffs() *= -1;  // canonical sign, so equal rotations print equally
  const Eigen::Vector3d t = pose.T_world_camera.translation();
  std::string line = FormatDouble(pose.stamp);
  for (double v : {t.x(), t.y(), t.z(), q.x(), q.y(), q.z(), q.w()}) line += " " + FormatDouble(v);
  return line;
}

std::vector<StampedPose> ReadTumTrajectory(const std::filesystem::path& path) {
  std::ifstream in(path);
  if (!in) throw InputError(path, std::filesystem::exists(path) ? "cannot open" : "file not found");
  std::vector<StampedPose> poses;
  std::string line;
  for (int line_number = 1; std::getline(in, line); ++line_number) {
    const auto tokens = SplitWhitespace(line);
    if (tokens.empty() || tokens.front().front() == '#') continue;
    try {
      poses.push_back(ParseTumLine(line));
    } catch (const std::invalid_argument& error) {
      throw InputError(path, "line " + std::to_string(line_number) + ": " + error.what());
    }
  }
  if (in.bad()) throw InputError(path, "read error");
  return poses;
}

void WriteTumTrajectory(const std::filesystem::path& path, const std::vector<StampedPose>& poses) {
  std::string text;
  for (const auto& pose : poses) text += FormatTumLine(pose) + "\n";
  WriteFileAtomic(path, text);
}

Eigen::Isometry3d RigidFromRowMajor(const std::vector<double>& values) {
  if (values.size() != 16) {
    throw std::invalid_argument("expected 16 numbers of a 4x4 matrix, got " + std::to_string(values.size()));
  }
  Eigen::Matrix4d m;
  for (int i = 0; i < 16; ++i) {
    if (!std::isfinite(values[i])) throw std::invalid_argument("non-finite matrix entry " + FormatDouble(values[i]));
    m(i / 4, i % 4) = values[i];
  }
  if ((m.row(3) - Eigen::RowVector4d(0, 0, 0, 1)).cwiseAbs().maxCoeff() > 1e-6) {
    throw std::invalid_argument("last row of the 4x4 matrix is not 0 0 0 1");
  }
  const Eigen::Matrix3d r = m.topLeftCorner<3, 3>();
  if ((r.transpose() * r - Eigen::Matrix3d::Identity()).cwiseAbs().maxCoeff() > 1e-3 || r.determinant() < 0) {
    throw std::invalid_argument("the 3x3 block of the 4x4 matrix is not a rotation");
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(r, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.linear() = svd.matrixU() * svd.matrixV().transpose();
  pose.translation() = m.topRightCorner<3, 1>();
  return pose;
}

}  // namespace keyshape
