#include "label/Segment.hpp"

#include <algorithm>
#include <cmath>
#include <deque>
#include <stdexcept>
#include <string>
#include <utility>

#include <Eigen/Eigenvalues>
#include <pcl/ModelCoefficients.h>
#include <pcl/PointIndices.h>
#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>
#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/FrameLabels.hpp"

namespace keyshape::label {
namespace fs = std::filesystem;
namespace {

nlohmann::json Json(const Eigen::Vector3d& v) { return {v.x(), v.y(), v.z()}; }

pcl::PointCloud<pcl::PointXYZ>::Ptr Cloud(const std::vector<Eigen::Vector3f>& points, const std::vector<int>& indices) {
  auto cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  cloud->reserve(indices.size());
  for (const int i : indices) cloud->push_back(pcl::PointXYZ(points[i].x(), points[i].y(), points[i].z()));
  return cloud;
}

/// Least-squares plane through the points within `threshold` of `plane` (a few rounds), keeping its orientation.
Plane Refine(Plane plane, const std::vector<Eigen::Vector3f>& points, const std::vector<int>& indices, double threshold,
             int* inliers) {
  for (int round = 0; round < 3; ++round) {
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    int count = 0;
    for (const int i : indices) {
      if (std::abs(plane.SignedDistance(points[i].cast<double>())) < threshold) mean += points[i].cast<double>(), ++count;
    }
    if (count < 3) break;
    mean /= count;
    Eigen::Matrix3d scatter = Eigen::Matrix3d::Zero();
    for (const int i : indices) {
      const Eigen::Vector3d p = points[i].cast<double>();
      if (std::abs(plane.SignedDistance(p)) < threshold) scatter += (p - mean) * (p - mean).transpose();
    }
    Eigen::Vector3d normal = Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d>(scatter).eigenvectors().col(0);
    if (normal.dot(plane.normal) < 0) normal = -normal;
    plane = {normal, -normal.dot(mean)};
    *inliers = count;
  }
  return plane;
}

}  // namespace

void SegmentConfig::Validate() const {
  KS_THROW_UNLESS(plane_threshold_m > 0 && table_margin_m >= 0 && cluster_tolerance_m > 0 && min_cluster_points > 0 &&
                      background_threshold_m > 0,
                  plane_threshold_m, table_margin_m, cluster_tolerance_m, min_cluster_points, background_threshold_m);
  KS_THROW_UNLESS(!workspace || (!workspace->isEmpty() && workspace->min().allFinite() && workspace->max().allFinite()),
                  "the workspace box needs x0 < x1, y0 < y1, z0 < z1");
}

Eigen::AlignedBox3d ScanWorkspace(const std::vector<Eigen::Isometry3d>& T_world_camera) {
  KS_THROW_UNLESS(!T_world_camera.empty(), "no camera poses");
  // The point nearest all optical axes: sum over cameras of (I - d d^T) (c - o) = 0.
  Eigen::Matrix3d A = Eigen::Matrix3d::Zero();
  Eigen::Vector3d b = Eigen::Vector3d::Zero();
  for (const auto& T : T_world_camera) {
    const Eigen::Vector3d d = T.linear().col(2).normalized();
    const Eigen::Matrix3d P = Eigen::Matrix3d::Identity() - d * d.transpose();
    A += P, b += P * T.translation();
  }
  Eigen::Vector3d focus;
  std::vector<double> distances;
  if (std::abs(A.determinant()) > 1e-9 * std::pow(static_cast<double>(T_world_camera.size()), 3)) {
    focus = A.ldlt().solve(b);
  } else {  // all axes parallel (one camera, or a pure translation): a metre in front of the middle camera
    const auto& middle = T_world_camera[T_world_camera.size() / 2];
    focus = middle.translation() + middle.linear().col(2).normalized();
  }
  for (const auto& T : T_world_camera) distances.push_back((T.translation() - focus).norm());
  std::nth_element(distances.begin(), distances.begin() + distances.size() / 2, distances.end());
  const double half = std::max(0.15, 0.5 * distances[distances.size() / 2]);
  return {focus - Eigen::Vector3d::Constant(half), focus + Eigen::Vector3d::Constant(half)};
}

Tabletop SegmentTabletop(const std::vector<Eigen::Vector3f>& points, const Eigen::AlignedBox3d& workspace,
                         const Eigen::Vector3d& viewpoint, const SegmentConfig& config, const std::vector<uint8_t>* keep) {
  config.Validate();
  std::vector<int> inside;
  for (int i = 0; i < static_cast<int>(points.size()); ++i) {
    if (workspace.contains(points[i].cast<double>())) inside.push_back(i);
  }
  if (inside.size() < 100) {
    throw std::runtime_error("only " + std::to_string(inside.size()) + " surface points inside the workspace");
  }
  // RANSAC on at most 30,000 evenly picked points (PCL's fixed seed: same input, same plane), then least squares on
  // all inliers.
  std::vector<int> sample;
  const size_t stride = std::max<size_t>(1, inside.size() / 30000);
  for (size_t k = 0; k < inside.size(); k += stride) sample.push_back(inside[k]);
  pcl::SACSegmentation<pcl::PointXYZ> ransac;
  ransac.setModelType(pcl::SACMODEL_PLANE);
  ransac.setMethodType(pcl::SAC_RANSAC);
  ransac.setDistanceThreshold(config.plane_threshold_m);
  ransac.setMaxIterations(2000);
  ransac.setInputCloud(Cloud(points, sample));
  pcl::ModelCoefficients coefficients;
  pcl::PointIndices plane_inliers;
  ransac.segment(plane_inliers, coefficients);
  if (coefficients.values.size() != 4 || plane_inliers.indices.size() < 50) {
    throw std::runtime_error("no table plane among the " + std::to_string(inside.size()) + " points of the workspace");
  }
  Eigen::Vector3d normal(coefficients.values[0], coefficients.values[1], coefficients.values[2]);
  double offset = coefficients.values[3] / normal.norm();
  normal.normalize();
  if (normal.dot(viewpoint) + offset < 0) normal = -normal, offset = -offset;
  Tabletop result;
  result.table = Refine({normal, offset}, points, inside, config.plane_threshold_m, &result.table_inliers);

  std::vector<int> above;
  for (const int i : inside) {
    if ((!keep || (*keep)[i]) && result.table.SignedDistance(points[i].cast<double>()) > config.table_margin_m) {
      above.push_back(i);
    }
  }
  if (above.empty()) throw std::runtime_error("nothing stands on the table inside the workspace");
  const auto cloud = Cloud(points, above);
  auto tree = std::make_shared<pcl::search::KdTree<pcl::PointXYZ>>();
  tree->setInputCloud(cloud);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> clustering;
  clustering.setClusterTolerance(config.cluster_tolerance_m);
  clustering.setMinClusterSize(config.min_cluster_points);
  clustering.setMaxClusterSize(static_cast<int>(above.size()));
  clustering.setSearchMethod(tree);
  clustering.setInputCloud(cloud);
  std::vector<pcl::PointIndices> found;
  clustering.extract(found);
  for (const auto& indices : found) {
    Cluster cluster;
    for (const int k : indices.indices) {
      const int i = above[k];
      cluster.indices.push_back(i);
      cluster.centroid += points[i].cast<double>();
      cluster.bounds.extend(points[i].cast<double>());
    }
    std::sort(cluster.indices.begin(), cluster.indices.end());
    cluster.centroid /= static_cast<double>(cluster.indices.size());
    result.clusters.push_back(std::move(cluster));
  }
  std::stable_sort(result.clusters.begin(), result.clusters.end(),
                   [](const Cluster& a, const Cluster& b) { return a.indices.size() > b.indices.size(); });
  return result;
}

std::vector<uint8_t> AwayFromBackground(const std::vector<Eigen::Vector3f>& points,
                                        const std::vector<Eigen::Vector3f>& background, double threshold_m) {
  KS_THROW_UNLESS(!background.empty(), "the background has no surface");
  std::vector<int> all(background.size());
  for (size_t i = 0; i < all.size(); ++i) all[i] = static_cast<int>(i);
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(Cloud(background, all));
  std::vector<uint8_t> away(points.size());
  std::vector<int> index(1);
  std::vector<float> squared(1);
  const float limit = static_cast<float>(threshold_m * threshold_m);
  for (size_t i = 0; i < points.size(); ++i) {
    const pcl::PointXYZ p(points[i].x(), points[i].y(), points[i].z());
    away[i] = tree.nearestKSearch(p, 1, index, squared) == 0 || squared[0] > limit;
  }
  return away;
}

int FocusCluster(const Tabletop& tabletop, const Eigen::Vector3d& focus) {
  int best = -1;
  double nearest = 0;
  const Eigen::Vector3d at = tabletop.table.Project(focus);
  for (int c = 0; c < static_cast<int>(tabletop.clusters.size()); ++c) {
    const double distance = (tabletop.table.Project(tabletop.clusters[c].centroid) - at).norm();
    if (best < 0 || distance < nearest) best = c, nearest = distance;
  }
  return best;
}

ObjectExtent Describe(const Cluster& cluster) {
  ObjectExtent object;
  object.points = static_cast<int>(cluster.indices.size());
  object.centroid = cluster.centroid;
  object.bounds = cluster.bounds;
  return object;
}

FrameSegmentation SegmentFrame(const cv::Mat& depth_m, const CameraIntrinsics& camera, const SegmentConfig& config,
                               double max_depth_m) {
  KS_THROW_UNLESS(depth_m.type() == CV_32FC1 && depth_m.cols == camera.width && depth_m.rows == camera.height,
                  depth_m.cols, depth_m.rows);
  std::vector<Eigen::Vector3f> points;
  std::vector<int> pixel_of;  // point -> v * width + u
  cv::Mat point_of(depth_m.size(), CV_32SC1, cv::Scalar(-1));
  Eigen::AlignedBox3d extent;
  for (int v = 0; v < depth_m.rows; ++v) {
    for (int u = 0; u < depth_m.cols; ++u) {
      const float d = depth_m.at<float>(v, u);
      if (!(d > 0) || d > max_depth_m) continue;
      const Eigen::Vector3d p = camera.Unproject(Eigen::Vector2d(u, v), d);
      point_of.at<int>(v, u) = static_cast<int>(points.size());
      points.push_back(p.cast<float>());
      pixel_of.push_back(v * depth_m.cols + u);
      extent.extend(p);
    }
  }
  if (points.size() < 100) throw std::runtime_error("fewer than 100 depth readings within " + std::to_string(max_depth_m) + " m");
  const Eigen::AlignedBox3d workspace = config.workspace ? *config.workspace : extent;
  const Tabletop tabletop = SegmentTabletop(points, workspace, Eigen::Vector3d::Zero(), config);
  FrameSegmentation result;
  result.table_camera = tabletop.table;
  result.instances = cv::Mat(depth_m.size(), CV_16UC1, cv::Scalar(0));
  // Each cluster grown back down to the table over neighbouring pixels whose points are close in space: clustering
  // left out the margin above the table.
  const double cut = std::min(config.table_margin_m, 0.004);
  std::deque<int> queue;
  for (size_t c = 0; c < tabletop.clusters.size() && c < 65535; ++c) {
    const uint16_t id = static_cast<uint16_t>(c + 1);
    for (const int i : tabletop.clusters[c].indices) {
      result.instances.at<uint16_t>(pixel_of[i] / depth_m.cols, pixel_of[i] % depth_m.cols) = id;
      queue.push_back(pixel_of[i]);
    }
    result.found.push_back(Describe(tabletop.clusters[c]));
  }
  while (!queue.empty()) {
    const int at = queue.front();
    queue.pop_front();
    const int v = at / depth_m.cols, u = at % depth_m.cols;
    const uint16_t id = result.instances.at<uint16_t>(v, u);
    const Eigen::Vector3f& p = points[point_of.at<int>(v, u)];
    for (const auto& [du, dv] : {std::pair{1, 0}, std::pair{-1, 0}, std::pair{0, 1}, std::pair{0, -1}}) {
      const int x = u + du, y = v + dv;
      if (x < 0 || y < 0 || x >= depth_m.cols || y >= depth_m.rows || result.instances.at<uint16_t>(y, x) != 0) continue;
      const int k = point_of.at<int>(y, x);
      if (k < 0 || (points[k] - p).norm() > config.cluster_tolerance_m) continue;
      const Eigen::Vector3d q = points[k].cast<double>();
      if (!workspace.contains(q) || tabletop.table.SignedDistance(q) <= cut) continue;
      result.instances.at<uint16_t>(y, x) = id;
      queue.push_back(y * depth_m.cols + x);
    }
  }
  return result;
}

void WriteFrameSegmentation(const fs::path& out, int frame, const FrameSegmentation& segmentation) {
  fs::create_directories(out);
  std::vector<uint8_t> png;
  cv::imencode(".png", segmentation.instances, png);
  WriteFileAtomic(out / "instances.png", std::string_view(reinterpret_cast<const char*>(png.data()), png.size()));
  nlohmann::json instances = nlohmann::json::array();
  for (size_t i = 0; i < segmentation.found.size(); ++i) {
    const auto [box, pixels] = MaskExtent(segmentation.instances == static_cast<int>(i + 1));
    instances.push_back({{"id", i + 1}, {"pixels", pixels}, {"bbox", {box.x, box.y, box.width, box.height}},
                         {"centroid_camera", Json(segmentation.found[i].centroid)}});
  }
  WriteFileAtomic(out / "instances.json",
                  nlohmann::json{{"frame", frame},
                                 {"table_camera", {{"normal", Json(segmentation.table_camera.normal)},
                                                   {"offset", segmentation.table_camera.offset}}},
                                 {"instances", instances}}.dump(2) + "\n");
}

}  // namespace keyshape::label
