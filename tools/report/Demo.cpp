#include "tools/report/Demo.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <fstream>
#include <optional>
#include <sstream>

#include <nlohmann/json.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Dataset.hpp"
#include "datasets/Error.hpp"
#include "datasets/FrameLabels.hpp"
#include "datasets/Image.hpp"
#include "datasets/Scan.hpp"
#include "datasets/ShapeMetrics.hpp"
#include "infer/Bundle.hpp"
#include "infer/Perceive.hpp"
#include "tools/eval/Eval.hpp"
#include "tools/eval/Seen.hpp"
#include "tools/pipeline/Build.hpp"
#include "tools/report/Figures.hpp"
#include "tools/report/PlanFigure.hpp"
#include "tools/sim/Simulate.hpp"
#include "tools/sim/Truth.hpp"
#include "train/Train.hpp"

namespace keyshape::report {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

/// One never-seen instance through `infer`, compared with the simulator's truth.
struct NovelInstance {
  std::string scan, split;
  int frame = 0;
  double fscore = 0, chamfer_mm = 0;
  std::vector<double> keypoint_mm;
  cv::Mat row_tiles[4];
};

std::string Escape(const std::string& text) {
  std::string out;
  for (const char c : text) {
    if (c == '<') out += "&lt;";
    else if (c == '>') out += "&gt;";
    else if (c == '&') out += "&amp;";
    else out += c;
  }
  return out;
}

std::string Fixed(double x, int digits) {
  if (!std::isfinite(x)) return "-";
  char text[32];
  std::snprintf(text, sizeof text, "%.*f", digits, x);
  return text;
}

/// The frame of `scan` that sees most of the object (its label's visible pixels).
int ChooseFrame(const fs::path& scan, int frames) {
  int best = 0;
  int best_px = -1;
  for (const FrameLabel& f : ReadFrameLabels(scan / "label" / "frames.json")) {
    if (f.index >= 0 && f.index < frames && f.px_count_visib > best_px) best = f.index, best_px = f.px_count_visib;
  }
  return best;
}

NovelInstance RunNovel(const infer::Perceiver& perceiver, const fs::path& scan_path, const std::string& split,
                       const fs::path& bundle, int tile_px) {
  NovelInstance n;
  n.scan = scan_path.filename().string(), n.split = split;
  const ScanReader scan(scan_path);
  n.frame = ChooseFrame(scan_path, scan.size());
  char mask_name[32];
  std::snprintf(mask_name, sizeof mask_name, "%06d.png", n.frame);
  const fs::path mask_path = scan_path / "label" / "masks" / mask_name;
  const RgbdFrame frame = scan.ReadFrame(n.frame);
  const cv::Mat mask = ReadMaskImage(mask_path, n.frame);
  // The true pose puts the result in the truth's frame (the reported one is 5 mm / 1 degree off): the completer
  // itself works in the camera's frame, so this changes only where the output is drawn.
  const sim::ObjectTruth object_truth = sim::ReadObjectTruth(scan_path);
  if (n.frame >= static_cast<int>(object_truth.T_world_camera.size())) {
    throw InputError(scan_path / "truth" / "poses.txt", n.frame, "no pose");
  }
  const Eigen::Isometry3d T_world_camera = object_truth.T_world_camera[n.frame];
  const infer::Perception p = perceiver.Perceive(frame.depth_m, mask, scan.info().camera, T_world_camera);
  infer::WriteBundle(bundle, p, perceiver.info(), scan_path.string() + " frame " + std::to_string(n.frame));

  const TriangleMesh& truth = object_truth.object_world;
  const std::vector<Eigen::Vector3d>& true_keypoints = object_truth.keypoints_world;
  // Recall against the true surface seen from outside, as eval scores it (tools/eval/Seen.hpp).
  const std::vector<Eigen::Vector3f> truth_points = SampleSurface(truth, kGridSurfacePoints, 2);
  const SurfaceComparison compared = CompareSurfaces(SampleSurface(p.mesh_world, kGridSurfacePoints, 1), truth_points,
                                                     eval::SeenPoints(truth, truth_points), kFscoreThresholdM);
  n.fscore = compared.fscore, n.chamfer_mm = 1e3 * compared.chamfer_m;
  std::vector<Eigen::Vector3d> predicted;
  for (size_t k = 0; k < p.keypoints.size(); ++k) {
    predicted.push_back(p.keypoints[k].world);
    n.keypoint_mm.push_back(k < true_keypoints.size() ? 1e3 * (p.keypoints[k].world - true_keypoints[k]).norm() : NAN);
  }

  // The observed points: the depth pixels of the mask, in the world frame.
  std::vector<Eigen::Vector3f> observed;
  const CameraIntrinsics& camera = scan.info().camera;
  for (int y = 0; y < mask.rows; y += 2)
    for (int x = 0; x < mask.cols; x += 2) {
      const float d = frame.depth_m.at<float>(y, x);
      if (!mask.at<uint8_t>(y, x) || !(d > 0)) continue;
      observed.push_back((T_world_camera * camera.Unproject({x, y}, d)).cast<float>());
    }
  std::vector<Eigen::Vector3d> keypoints_camera;
  for (const auto& k : predicted) keypoints_camera.push_back(T_world_camera.inverse() * k);
  const Eigen::AlignedBox3f box = truth.Bounds();
  const Eigen::Vector3d centre = box.center().cast<double>();
  const double radius = 0.55 * box.diagonal().norm();
  const Eigen::Vector3d eye = T_world_camera.translation();
  Eigen::Vector3d side = eye - centre;  // a quarter turn about the vertical: what the camera could not see
  side = Eigen::Vector3d(-side.y(), side.x(), 0.4 * side.head<2>().norm());
  const cv::Scalar grey(190, 190, 190), blue(220, 120, 30), green(120, 190, 120);
  n.row_tiles[0] = FrameTile(frame.color_bgr, mask, camera, keypoints_camera, tile_px);
  n.row_tiles[1] = RenderScene({{{&p.mesh_world, grey}}, {{observed, blue}}, predicted}, eye, centre, radius, tile_px);
  n.row_tiles[2] = RenderScene({{{&p.mesh_world, grey}}, {{observed, blue}}, predicted}, centre + side, centre, radius, tile_px);
  n.row_tiles[3] = RenderScene({{{&truth, green}}, {}, true_keypoints}, centre + side, centre, radius, tile_px);
  return n;
}

std::string MetricsHtml(const eval::EvalResult& eval) {
  std::ostringstream s;
  for (const eval::ResultTable& t : eval.Tables()) {
    s << "<h3>" << Escape(t.title) << "</h3>\n<table><tr>";
    for (const auto& h : t.header) s << "<th>" << Escape(h) << "</th>";
    s << "</tr>\n";
    for (const auto& row : t.rows) {
      s << "<tr>";
      for (const auto& cell : row) s << "<td>" << Escape(cell) << "</td>";
      s << "</tr>\n";
    }
    s << "</table>\n";
  }
  return s.str();
}

}  // namespace

void DemoConfig::Validate() const {
  KS_THROW_UNLESS(!out.empty(), "an output folder");
  KS_THROW_UNLESS(category == "mug" || category == "shoe", "category: mug or shoe", category);
  KS_THROW_UNLESS(scenes >= 4 && scenes <= 10000, "scenes: 4 to 10000", scenes);
  KS_THROW_UNLESS(frames >= 8 && frames <= 1000, "frames: 8 to 1000", frames);
  KS_THROW_UNLESS(width >= 64 && height >= 48, "image of at least 64 x 48", width, height);
  KS_THROW_UNLESS(epochs >= 1 && epochs <= 1000, "epochs: 1 to 1000", epochs);
  KS_THROW_UNLESS(threads >= 0, threads);
}

namespace {

/// The demo's steps, each timed and listed with the keyshape command it amounts to.
struct Steps {
  const std::function<ProgressCallback(const std::string&)>& stage;
  DemoResult& result;
  template <typename Body>
  void Run(const std::string& name, const std::string& command, const Body& body) {
    const Clock::time_point start = Clock::now();
    ProgressCallback progress = stage ? stage(name) : ProgressCallback{};
    body(progress);
    result.steps.push_back({name, command, std::chrono::duration<double>(Clock::now() - start).count()});
  }
};

/// simulate, then dataset build; the dataset must hold training and test instances.
DatasetInfo SimulateAndBuild(const DemoConfig& config, Steps& steps) {
  const fs::path out = config.out;
  const std::string o = out.string();
  sim::SimulateConfig simulate;
  simulate.category = config.category;
  simulate.scenes = config.scenes, simulate.frames = config.frames, simulate.seed = config.seed;
  simulate.width = config.width, simulate.height = config.height;
  simulate.pose_noise = {.translation_mm = 5, .rotation_deg = 1};
  simulate.threads = config.threads;
  steps.Run("simulate",
            "keyshape simulate --category " + config.category + " --scenes " + std::to_string(config.scenes) + " --frames " +
                std::to_string(config.frames) + " --width " + std::to_string(config.width) + " --height " +
                std::to_string(config.height) + " --pose-noise-mm 5 --pose-noise-deg 1 --seed " +
                std::to_string(config.seed) + " --out " + o + "/scans",
            [&](const ProgressCallback& progress) { sim::Simulate(simulate, out / "scans", false, progress); });
  pipeline::BuildConfig build;
  build.jobs = config.threads;
  pipeline::BuildResult built;
  steps.Run("dataset build", "keyshape dataset build --scans " + o + "/scans --out " + o + "/dataset",
            [&](const ProgressCallback& progress) {
              built = pipeline::BuildDataset(out / "scans", out / "dataset", build, progress);
            });
  DatasetInfo info = ReadDatasetInfo(out / "dataset");
  if (info.SplitSamples("train") == 0 || info.SplitSamples("test") == 0) {
    throw InputError(out / "dataset" / "dataset.json", std::nullopt,
                     "the demo needs training and test instances: built " + std::to_string(built.built + built.up_to_date) +
                         " scans, " + std::to_string(built.failed) + " failed");
  }
  return info;
}

/// train (resuming an interrupted run), then export.
train::TrainResult TrainAndExport(const DemoConfig& config, Steps& steps) {
  const fs::path out = config.out;
  const std::string o = out.string();
  train::TrainConfig training;
  training.dataset = out / "dataset", training.out = out / "run";
  training.epochs = config.epochs, training.seed = config.seed, training.threads = config.threads;
  training.resume = fs::exists(out / "run" / "run.json");
  train::TrainResult trained;
  steps.Run("train", "keyshape train --dataset " + o + "/dataset --out " + o + "/run --epochs " + std::to_string(config.epochs),
            [&](const ProgressCallback& progress) { trained = train::Train(training, progress); });
  steps.Run("export", "keyshape export " + o + "/run --out " + o + "/model.pt",
            [&](const ProgressCallback&) { train::ExportModel(out / "run", out / "model.pt"); });
  return trained;
}

/// eval on the test split with every baseline, into metrics.json.
eval::EvalResult EvaluateTestSplit(const DemoConfig& config, Steps& steps) {
  const fs::path out = config.out;
  const std::string o = out.string();
  eval::EvalConfig eval;
  eval.model = out / "model.pt", eval.dataset = out / "dataset", eval.split = "test", eval.baselines = true;
  eval.scans = out / "scans";
  eval.threads = config.threads;
  eval::EvalResult evaluated;
  steps.Run("eval", "keyshape eval --model " + o + "/model.pt --dataset " + o + "/dataset --split test --baselines --out " +
                        o + "/metrics.json",
            [&](const ProgressCallback& progress) {
              evaluated = eval::Evaluate(eval, progress);
              WriteFileAtomic(out / "metrics.json", evaluated.Json());
            });
  return evaluated;
}

/// infer on each never-seen (val, test) instance: its planner bundle and its row of the summary.
std::vector<NovelInstance> InferNovel(const DemoConfig& config, const DatasetInfo& info, Steps& steps, int tile) {
  const fs::path out = config.out;
  std::vector<NovelInstance> novel;
  steps.Run("infer", "keyshape infer --model " + out.string() + "/model.pt --scan SCAN --frame I --mask "
                     "SCAN/label/masks/I.png --out " + out.string() + "/infer/SCAN  (each never-seen instance)",
            [&](const ProgressCallback& progress) {
              const infer::Perceiver perceiver(out / "model.pt", {.threads = config.threads});
              std::vector<std::pair<std::string, std::string>> scans;  // (scan, split)
              for (const DatasetFile& f : info.files)
                if (f.split != "train") scans.emplace_back(f.scan, f.split);
              for (size_t i = 0; i < scans.size(); ++i) {
                novel.push_back(RunNovel(perceiver, out / "scans" / scans[i].first, scans[i].second,
                                         out / "infer" / scans[i].first, tile));
                if (progress) progress(static_cast<int>(i + 1), static_cast<int>(scans.size()));
              }
            });
  return novel;
}

/// The planning task of the demo's category.
std::string DemoTask(const DemoConfig& config) {
  return config.category == "shoe" ? "shoe_on_shelf" : "mug_in_container";
}

/// One never-seen test instance's planned placement into the task's default holder (the 80 mm container, the 130 mm
/// slot), with its truth on the same path.
struct PlannedInstance {
  std::string scan, outcome;
  bool truth_collides = false;
  double ms = 0;
};

/// keyshape plan on each never-seen test instance's bundle (OUT/infer/SCAN/plan/); the first one's picture is also
/// OUT/plan.png.
std::vector<PlannedInstance> PlanNovel(const DemoConfig& config, const std::vector<NovelInstance>& novel, Steps& steps) {
  const fs::path out = config.out;
  std::vector<PlannedInstance> planned;
  steps.Run("plan", "keyshape plan --bundle " + out.string() + "/infer/SCAN --task " + DemoTask(config) +
                        " --truth " + out.string() + "/scans/SCAN  (each never-seen test instance)",
            [&](const ProgressCallback& progress) {
              for (size_t i = 0; i < novel.size(); ++i) {
                if (novel[i].split != "test") continue;
                PlanCommandConfig plan;
                plan.plan.bundle = out / "infer" / novel[i].scan;
                plan.plan.task = DemoTask(config);
                plan.truth_scan = out / "scans" / novel[i].scan;
                const PlanCommandResult r = RunPlan(plan);
                planned.push_back({novel[i].scan, r.plan.outcome, r.truth_contact.has_value(), r.plan.total_ms});
                if (planned.size() == 1) WriteFileAtomic(out / "plan.png", ReadFileBytes(r.picture));
                if (progress) progress(static_cast<int>(i + 1), static_cast<int>(novel.size()));
              }
            });
  return planned;
}

/// summary.png (a row per never-seen instance, scored against the truth) and training.png (the curves).
void WritePictures(const DemoConfig& config, const DatasetInfo& info, const std::vector<NovelInstance>& novel,
                   const train::TrainResult& trained) {
  const fs::path& out = config.out;
  Sheet sheet;
  sheet.title = "keyshape demo: never-seen " + config.category + "s completed from one frame";
  sheet.columns = {"frame, label mask, keypoints", "completed (grey), observed (blue)", "the same, a quarter turn",
                   "simulator truth"};
  sheet.legend = info.keypoint_names;
  for (const auto& n : novel) {
    std::string caption = n.scan + "\n" + n.split + ", frame " + std::to_string(n.frame) + "\nF@5mm " + Fixed(n.fscore, 2) +
                          "\nChamfer " + Fixed(n.chamfer_mm, 1) + " mm";
    for (size_t k = 0; k < n.keypoint_mm.size(); ++k) {  // "bottom_center" -> "bottom"
      std::string name = k < info.keypoint_names.size() ? info.keypoint_names[k] : std::to_string(k);
      if (name.ends_with("_center")) name.resize(name.size() - 7);
      caption += "\n" + name + " " + Fixed(n.keypoint_mm[k], 0) + " mm";
    }
    sheet.rows.push_back({caption, {n.row_tiles[0], n.row_tiles[1], n.row_tiles[2], n.row_tiles[3]}});
  }
  WritePng(out / "summary.png", sheet.Compose());
  WritePng(out / "training.png", PlotTrainingCurves(trained.epochs));
}

/// index.html: the data, the failed scans, the steps and their times, the metrics table, the pictures.
std::string ReportHtml(const DemoConfig& config, const DatasetInfo& info, const DemoResult& result,
                       const eval::EvalResult& evaluated, const std::vector<PlannedInstance>& planned) {
  std::ostringstream html;
  html << "<!doctype html>\n<html><head><meta charset=\"utf-8\"><title>keyshape demo</title>\n<style>body{font-family:"
          "sans-serif;max-width:1200px;margin:2em auto;color:#222}table{border-collapse:collapse;margin:1em 0}td,th{border:"
          "1px solid #ccc;padding:4px 8px;text-align:right}td:first-child,th:first-child{text-align:left}code{background:"
          "#f4f4f4;padding:1px 4px}img{max-width:100%}</style></head><body>\n<h1>keyshape demo</h1>\n<p>"
       << config.scenes << " simulated " << config.category << " instances, " << config.frames << " frames each; dataset "
       << info.SplitSamples("train") << " train / " << info.SplitSamples("val") << " val / " << info.SplitSamples("test")
       << " test samples (splits by instance); " << config.epochs << " epochs.</p>\n";
  if (!info.failed.empty()) {
    html << "<p>" << info.failed.size() << " scans failed and were left out of the dataset:</p>\n<ul>\n";
    for (const auto& [scan, why] : info.failed) html << "<li>" << Escape(scan) << ": " << Escape(why) << "</li>\n";
    html << "</ul>\n";
  }
  html << "<h2>Steps</h2>\n<table><tr><th>step</th>"
          "<th>seconds</th><th>equivalent command</th></tr>\n";
  for (const auto& s : result.steps) {
    html << "<tr><td>" << s.name << "</td><td>" << Fixed(s.seconds, 0) << "</td><td style=\"text-align:left\"><code>"
         << Escape(s.command) << "</code></td></tr>\n";
  }
  html << "</table>\n<h2>Test split against the baselines</h2>\n<p>" << evaluated.samples
       << " frames of never-seen instances (<code>metrics.json</code>), scored against the simulator's truth and, "
          "beside it, against the dataset's labels. False negatives and positives: the safety experiment ("
       << (config.category == "shoe" ? "placing each shoe in a shelf's slot 90-140 mm wide"
                                     : "placing each mug upright in cylindrical holders of 70-95 mm radius")
       << ", what really collides decided by the true mesh; see docs/evaluation.md).</p>\n"
       << MetricsHtml(evaluated) << "<h2>Never-seen instances</h2>\n<p>One frame each, with the label stage's mask; "
       << "planner bundles in <code>infer/</code>. Scores against the simulator's true mesh and keypoints.</p>\n"
       << "<img src=\"summary.png\" alt=\"completed instances\">\n<h2>Planning</h2>\n<p>Each never-seen test "
       << config.category << "'s bundle planned by <code>keyshape plan --task " << DemoTask(config) << "</code> into "
       << (config.category == "shoe" ? "the 130 mm slot" : "the 80 mm holder")
       << " (docs/planning.md): the kPAM action, the grasp, the "
          "IIWA's path, FCL's checks; the true mesh rides the same path.</p>\n<table><tr><th>scan</th><th>outcome</th>"
          "<th>the true mesh on the path</th><th>ms</th></tr>\n";
  for (const auto& p : planned) {
    html << "<tr><td>" << Escape(p.scan) << "</td><td>" << p.outcome << "</td><td>"
         << (p.truth_collides ? "collides" : "free") << "</td><td>" << Fixed(p.ms, 0) << "</td></tr>\n";
  }
  html << "</table>\n<img src=\"plan.png\" alt=\"the first test instance's plan\">\n<h2>Training</h2>\n<img "
          "src=\"training.png\" alt=\"training curves\">\n</body></html>\n";
  return html.str();
}

}  // namespace

DemoResult RunDemo(const DemoConfig& config, const std::function<ProgressCallback(const std::string&)>& stage) {
  config.Validate();
  const fs::path out = config.out;
  fs::create_directories(out);
  DemoResult result;
  Steps steps{stage, result};
  const DatasetInfo info = SimulateAndBuild(config, steps);
  const train::TrainResult trained = TrainAndExport(config, steps);
  const eval::EvalResult evaluated = EvaluateTestSplit(config, steps);
  const std::vector<NovelInstance> novel = InferNovel(config, info, steps, 256);
  const std::vector<PlannedInstance> planned = PlanNovel(config, novel, steps);
  WritePictures(config, info, novel, trained);
  WriteFileAtomic(out / "index.html", ReportHtml(config, info, result, evaluated, planned));
  result.report = out / "index.html";
  return result;
}

}  // namespace keyshape::report
