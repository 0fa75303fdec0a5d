// `keyshape label SCAN`: flags -> LabelConfig -> LabelScan -> SCAN/label/ (or --frame: one view's instances).
#include <cstdio>
#include <memory>

#include "datasets/Error.hpp"
#include "datasets/Scan.hpp"
#include "label/Label.hpp"
#include "tools/cli/Cli.hpp"

namespace keyshape::cli {
namespace {

struct LabelFlags {
  std::string scan;
  int frame = -1;
  label::LabelConfig config;
};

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
  CLI::App* sub = app.add_subcommand(
      "label", "Cut the object from a reconstructed scan: closed mesh, masks and keypoints per frame (SCAN/label/)");
  sub->add_option("SCAN", flags->scan, "Scan folder, after `keyshape reconstruct`")->required();
  AddSettings(sub, flags->config);
  sub->add_option("--frame", flags->frame,
                  "Label one frame alone from its depth (table plane + clusters), into SCAN/label/frame_NNNNNN/")
      ->check(kNonNegative);
  sub->callback([flags] { RunLabel(*flags); });
}

}  // namespace keyshape::cli
