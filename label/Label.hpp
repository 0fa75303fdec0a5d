#pragma once
/// `keyshape label`: from a reconstructed scan to labels with no human in the loop (SCAN/label/): the object's closed
/// mesh cut from the fused scene, a full and a visible mask for every frame, and the keypoints per frame.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "datasets/FrameLabels.hpp"
#include "datasets/Progress.hpp"
#include "datasets/Scan.hpp"
#include "label/Close.hpp"
#include "label/DepthFit.hpp"
#include "label/Keypoints.hpp"
#include "label/ModelFit.hpp"
#include "label/Masks.hpp"
#include "label/Segment.hpp"

namespace keyshape::label {

struct LabelConfig {
  std::string category;             ///< keypoint heuristic; empty: the scan's category
  SegmentConfig segment;
  CloseConfig close;
  DepthFitConfig depth_fit;         ///< the closed object's mesh moved onto the readings of each face
  MaskConfig masks;
  double cut_height_m = 0.004;      ///< the object's surface starts this far above the table (below: table)
  std::filesystem::path background; ///< a scan of the same scene without the object; empty: table plane + clusters
  std::filesystem::path keypoints_file;  ///< user keypoints instead of the category heuristic
  int threads = 0;                  ///< frames labelled at once; 0: one per core

  /// Every setting once (datasets/Settings.hpp): the table cut first, so that fingerprints keep their order.
  template <typename Visitor>
  void Visit(Visitor&& v) { VisitFields(*this, v); }
  template <typename Visitor>
  void Visit(Visitor&& v) const { VisitFields(*this, v); }

  void Validate() const;

 private:
  template <typename Self, typename Visitor>
  static void VisitFields(Self& c, Visitor& v) {
    v(Setting{.key = "cut_height_m",
              .flag = "--cut-height",
              .help = "Surface less than this above the table (m) is table",
              .check = SettingCheck::kNonNegative},
      c.cut_height_m);
    v(Setting{.key = "category",
              .flag = "--category",
              .help = "Keypoint heuristic: mug or shoe (default: the scan's category)",
              .show_default = false},
      c.category);
    c.segment.Visit(v);
    c.close.Visit(v);
    c.depth_fit.Visit(v);
    c.masks.Visit(v);
    v(Setting{.key = "background",
              .flag = "--background",
              .help = "Scan of the same scene without the object: surface near its surface is background "
                      "(reconstructed first if needed)",
              .show_default = false,
              .added_later = true},
      c.background);
    v(Setting{.key = "keypoints_file",
              .flag = "--keypoints",
              .help = "Keypoint file (JSON or YAML: names -> world or object-frame positions) instead of the heuristic",
              .show_default = false},
      c.keypoints_file);
    v(ThreadsSetting("threads"), c.threads);
  }
};

/// One object standing on the table.
struct Instance : ObjectExtent {
  ClosedObject closed;             ///< its closed mesh (LabelScan only), world frame
  std::string problem;             ///< why it has no mesh, when it has none
};

struct Labels {
  Eigen::AlignedBox3d workspace;
  Plane table;
  int table_inliers = 0;
  std::vector<Instance> instances;  ///< every object found, largest first
  int object = 0;                   ///< the instance the scan is about (nearest the workspace centre)
  const ClosedObject& closed() const { return instances[object].closed; }
  std::vector<NamedPoint> keypoints;  ///< world frame
  std::string keypoint_source;      ///< "mug heuristic", "file PATH", "model PATH", or "none (...)"
  std::optional<ModelFit> model_fit;  ///< the scan's object_model aligned to the object, when its keypoints came so
  std::vector<FrameLabel> frames;
  DepthFitStats depth_fit;          ///< how far the object's mesh moved onto the readings
  double segment_s = 0, close_s = 0, fit_s = 0, masks_s = 0;
};

/// Labels a scan that `keyshape reconstruct` has run on (reads SCAN/recon/scene.ply and poses_refined.txt) and writes
/// SCAN/label/ through SCAN/label.partial/: object.ply, masks/ (visible), masks_full/, keypoints.json, frames.json,
/// report.json, and every object on the table as an instance: instances/NN.ply and instances/masks/ (16-bit ids). With config.background, that scan is reconstructed first when it has no recon/. Throws InputError
/// naming the scan when there is no object, or the keypoint heuristic is unsure (then nothing is written).
Labels LabelScan(const std::filesystem::path& scan, const LabelConfig& config, const ProgressCallback& progress = {});

/// `keyshape label --frame`: frame `frame` of `scan` segmented alone (SegmentFrame) and written into
/// SCAN/label/frame_NNNNNN/ (WriteFrameSegmentation). Throws InputError naming the frame's depth file when the frame
/// shows no object on a table.
struct FrameLabelling {
  FrameSegmentation segmentation;
  std::filesystem::path out;  ///< the folder written
};
FrameLabelling LabelSingleFrame(const ScanReader& scan, int frame, const SegmentConfig& config);

}  // namespace keyshape::label
