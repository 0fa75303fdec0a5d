// `keyshape label SCAN`: flags -> LabelConfig -> LabelScan -> SCAN/label/ (or --frame: one view's instances).
#include <cmath>
#include <cstdio>
#include <memory>
#include <sstream>

#include "datasets/Error.hpp"
#include "datasets/Scan.hpp"
#include "datasets/Text.hpp"
#include "label/Label.hpp"
#include "tools/cli/Cli.hpp"

namespace keyshape::cli {
namespace {

struct LabelFlags {
  std::string scan;
  std::string workspace;
  std::string background;
  std::string keypoints;
  int frame = -1;
  label::LabelConfig config;
};

Eigen::AlignedBox3d ParseWorkspace(const std::string& text) {
  std::vector<double> values;
  std::stringstream in(text);
  for (std::string token; std::getline(in, token, ',');) {
    const auto value = ParseDouble(token);
    if (!value || !std::isfinite(*value)) throw UsageError("--workspace: \"" + token + "\" is not a number");
    values.push_back(*value);
  }
  if (values.size() != 6) throw UsageError("--workspace needs six numbers x0,y0,z0,x1,y1,z1, got " + text);
  const Eigen::Vector3d low(values[0], values[1], values[2]), high(values[3], values[4], values[5]);
  if (!(low.array() < high.array()).all()) throw UsageError("--workspace needs x0 < x1, y0 < y1, z0 < z1, got " + text);
  return {low, high};
}

/// --frame: the one view's table and instances, into SCAN/label/frame_NNNNNN/.
void RunFrame(const LabelFlags& flags) {
  const ScanReader scan(flags.scan);
  if (flags.frame >= scan.size()) {
    throw UsageError("--frame " + std::to_string(flags.frame) + ": the scan has " + std::to_string(scan.size()) + " frames");
  }
  const label::FrameLabelling found = label::LabelSingleFrame(scan, flags.frame, flags.config.segment);
  std::printf("frame %d: table found, %zu objects on it -> %s/instances.png (16-bit ids, 0 = none)\n", flags.frame,
              found.segmentation.found.size(), found.out.c_str());
}

void RunLabel(LabelFlags& flags) {
  if (!flags.workspace.empty()) flags.config.segment.workspace = ParseWorkspace(flags.workspace);
  flags.config.background = flags.background;
  flags.config.keypoints_file = flags.keypoints;
  ValidateFlags(flags.config);
  if (flags.frame >= 0) return RunFrame(flags);
  label::Labels labels;
  {
    Progress progress("label");
    labels = label::LabelScan(flags.scan, flags.config, std::ref(progress));
  }
  double visible = 0;
  for (const auto& frame : labels.frames) visible += frame.VisibleFraction() / labels.frames.size();
  std::printf("labelled %zu frames into %s/label: object %d of %zu on the table, %zu triangles (%s), "
              "%zu keypoints (%s), mean visible fraction %.2f\n",
              labels.frames.size(), flags.scan.c_str(), labels.object + 1, labels.instances.size(),
              labels.closed().mesh.triangles.size(), labels.closed().closed ? "closed" : "NOT closed",
              labels.keypoints.size(), labels.keypoint_source.c_str(), visible);
  std::printf("time: segment %.2f s, close %.2f s, masks %.2f s\n", labels.segment_s, labels.close_s, labels.masks_s);
}

}  // namespace

void AddLabelCommand(CLI::App& app) {
  auto flags = std::make_shared<LabelFlags>();
  auto& c = flags->config;
  CLI::App* sub = app.add_subcommand(
      "label", "Cut the object from a reconstructed scan: closed mesh, masks and keypoints per frame (SCAN/label/)");
  sub->add_option("SCAN", flags->scan, "Scan folder, after `keyshape reconstruct`")->required();
  sub->add_option("--category", c.category, "Keypoint heuristic: mug or shoe (default: the scan's category)");
  sub->add_option("--workspace", flags->workspace,
                  "Box x0,y0,z0,x1,y1,z1 (world frame, metres) holding the table and the object; default: around "
                  "the point the cameras looked at");
  sub->add_option("--background", flags->background,
                  "Scan of the same scene without the object: surface near its surface is background "
                  "(reconstructed first if needed)");
  sub->add_option("--keypoints", flags->keypoints,
                  "Keypoint file (JSON or YAML: names -> world or object-frame positions) instead of the heuristic");
  sub->add_option("--frame", flags->frame,
                  "Label one frame alone from its depth (table plane + clusters), into SCAN/label/frame_NNNNNN/")
      ->check(CLI::NonNegativeNumber);
  sub->add_option("--cut-height", c.cut_height_m, "Surface less than this above the table (m) is table")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  sub->add_option("--cluster-tolerance", c.segment.cluster_tolerance_m,
                  "Points closer than this (m) belong to the same object")
      ->check(kPositive)
      ->capture_default_str();
  sub->add_option("--visible-tolerance", c.masks.visible_tolerance_m,
                  "Observed depth nearer than the object's by more than this (m) hides it")
      ->check(kPositive)
      ->capture_default_str();
  sub->add_option("--threads", c.threads, "Threads (0: one per core)")->check(CLI::NonNegativeNumber);
  sub->callback([flags] { RunLabel(*flags); });
}

}  // namespace keyshape::cli
