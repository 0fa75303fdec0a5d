// keyshape inspect (--check catches each kind of damage; --render writes sheets a person can read) and keyshape demo
// end to end on a small simulated category, resumed.
#include <gtest/gtest.h>

#include <cstdlib>
#include <set>
#include <thread>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Dataset.hpp"
#include "datasets/Error.hpp"
#include "datasets/LabelMesh.hpp"
#include "datasets/Mesh.hpp"
#include "infer/Perceive.hpp"
#include "tests/common/Fixtures.hpp"
#include "tests/common/SyntheticDataset.hpp"
#include "tools/eval/Eval.hpp"
#include "tools/report/Demo.hpp"
#include "tools/report/Inspect.hpp"
#include "tools/sim/Simulate.hpp"
#include "train/Train.hpp"

namespace keyshape::report {
namespace {
namespace fs = std::filesystem;

bool Mentions(const std::vector<std::string>& problems, const std::string& a, const std::string& b) {
  for (const auto& p : problems)
    if (p.find(a) != std::string::npos && p.find(b) != std::string::npos) return true;
  return false;
}

std::string Joined(const std::vector<std::string>& lines) {
  std::string out;
  for (const auto& l : lines) out += l + "\n";
  return out;
}

/// A PNG that decodes to a picture with more than `colours` distinct colours (not blank, not one flat fill).
void ExpectPicture(const fs::path& png, int colours = 20) {
  const cv::Mat image = cv::imread(png.string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(image.empty()) << png;
  std::set<int> seen;
  for (int y = 0; y < image.rows; y += 3)
    for (int x = 0; x < image.cols; x += 3) {
      const cv::Vec3b c = image.at<cv::Vec3b>(y, x);
      seen.insert(c[0] << 16 | c[1] << 8 | c[2]);
    }
  EXPECT_GT(static_cast<int>(seen.size()), colours) << png;
}

TEST(Inspect, CheckNamesEachKindOfDamage) {
  const fs::path dir = test::TempDir();
  const auto fresh = [&](const std::string& name) {
    const fs::path ds = dir / name;
    testing::WriteSyntheticDataset(ds, {.files = 6, .samples_per_file = 4});
    return ds;
  };
  const fs::path good = fresh("good");
  const InspectResult sound = Inspect(good, {.check = true});
  EXPECT_TRUE(sound.problems.empty()) << Joined(sound.problems);
  EXPECT_NE(sound.summary.find("6 scans, 24 samples"), std::string::npos) << sound.summary;
  EXPECT_NE(sound.summary.find("occupancy fill"), std::string::npos) << sound.summary;

  const DatasetInfo info = ReadDatasetInfo(good);
  const std::string victim = info.files[1].path, other = info.files[3].path;
  struct Damage {
    std::string name;
    std::function<void(const fs::path&)> apply;
    std::string file, what;
  };
  const std::vector<Damage> damages = {
      {"flipped byte", [&](const fs::path& ds) {
         std::string bytes = ReadFileBytes(ds / victim);
         bytes[bytes.size() / 2] ^= 0x20;
         WriteFileAtomic(ds / victim, bytes); }, victim, "checksum"},
      {"truncated file", [&](const fs::path& ds) {
         const std::string bytes = ReadFileBytes(ds / victim);
         WriteFileAtomic(ds / victim, bytes.substr(0, bytes.size() / 3)); }, victim, ""},
      {"missing sample file", [&](const fs::path& ds) { fs::remove(ds / other); }, other, "missing"},
      {"unlisted sample file", [&](const fs::path& ds) { fs::copy_file(ds / other, ds / "samples" / "stray.npz"); },
       "stray.npz", "not listed"},
      {"wrong sample count", [&](const fs::path& ds) {
         auto json = nlohmann::json::parse(ReadFileBytes(ds / "dataset.json"));
         json["samples"] = 999;
         WriteFileAtomic(ds / "dataset.json", json.dump(1)); }, "dataset.json", "999"},
  };
  for (const auto& d : damages) {
    SCOPED_TRACE(d.name);
    const fs::path ds = fresh(test::TempDir().filename().string());
    d.apply(ds);
    const InspectResult r = Inspect(ds, {.check = true});
    ASSERT_FALSE(r.problems.empty());
    EXPECT_TRUE(Mentions(r.problems, fs::path(d.file).filename().string(), d.what)) << Joined(r.problems);
    // The damage is named, the rest still summarised.
    EXPECT_NE(r.summary.find("samples"), std::string::npos);
  }
  // The command: exit 1, each damaged file named on stderr.
  const fs::path ds = fresh("cli");
  fs::remove(ds / other);
  const std::string command = std::string(KEYSHAPE_BINARY) + " inspect " + ds.string() + " --check > " +
                              (dir / "out.txt").string() + " 2> " + (dir / "err.txt").string();
  const int status = std::system(command.c_str());
  EXPECT_EQ(WEXITSTATUS(status), 1);
  const std::string err = ReadFileBytes(dir / "err.txt"), out = ReadFileBytes(dir / "out.txt");
  EXPECT_NE(out.find("damaged: "), std::string::npos) << out;
  EXPECT_NE(err.find("keyshape: error: "), std::string::npos) << err;
  EXPECT_NE(err.find(fs::path(other).filename().string()), std::string::npos) << err;
}

TEST(Inspect, ScanCheckNamesTheDamagedFrame) {
  const fs::path dir = test::TempDir();
  sim::SimulateConfig c;
  c.frames = 4, c.width = 160, c.height = 120;
  const fs::path scan = sim::Simulate(c, dir / "scans").scans.at(0);
  EXPECT_TRUE(Inspect(scan, {.check = true}).problems.empty());
  const fs::path depth = scan / "depth" / "000002.png";
  const std::string png = ReadFileBytes(depth);
  WriteFileAtomic(depth, png.substr(0, png.size() / 2));
  const InspectResult r = Inspect(scan, {.check = true});
  EXPECT_TRUE(Mentions(r.problems, "000002.png", "(frame 2)")) << Joined(r.problems);
  EXPECT_NE(r.summary.find("1 damaged"), std::string::npos) << r.summary;
}

TEST(Inspect, RenderWritesSheetsAPersonCanRead) {
  const fs::path dir = test::TempDir();
  testing::WriteSyntheticDataset(dir / "ds", {.files = 6, .samples_per_file = 4, .handles = true});
  const InspectResult r = Inspect(dir / "ds", {.render = dir / "png", .render_items = 3});
  ASSERT_EQ(r.rendered.size(), 1u);
  ExpectPicture(dir / "png" / "samples.png");
  // A run's curves from its metrics.csv.
  fs::create_directories(dir / "run");
  WriteFileAtomic(dir / "run" / "run.json", "{\"category\": \"mug\", \"dataset\": \"ds\"}\n");
  WriteFileAtomic(dir / "run" / "metrics.csv",
                  "epoch,learning_rate,train_loss,train_occupancy_loss,train_keypoint_mm,val_loss,val_iou,val_visible_iou,"
                  "val_fscore_5mm,val_chamfer_mm,val_keypoint_mm,seconds\n"
                  "1,0.001,1.2,0.5,40,1.0,0.30,0.40,0.3,nan,30,10\n2,0.0005,0.8,0.3,20,0.7,0.60,0.40,0.6,5.0,12,10\n");
  const InspectResult run = Inspect(dir / "run", {.render = dir / "png"});
  EXPECT_TRUE(run.problems.empty()) << Joined(run.problems);
  EXPECT_NE(run.summary.find("2 epochs"), std::string::npos) << run.summary;
  ExpectPicture(dir / "png" / "training.png", 5);
  // A run of several categories (train --joint) names each, and says its val figures are their means.
  WriteFileAtomic(dir / "run" / "run.json",
                  "{\"category\": \"mug\", \"dataset\": \"ds\", \"categories\": [{\"category\": \"mug\", "
                  "\"dataset\": \"ds\"}, {\"category\": \"shoe\", \"dataset\": \"shoes\"}]}\n");
  const std::string joint = Inspect(dir / "run", {}).summary;
  EXPECT_NE(joint.find("one network for 2 categories (val figures: their means)"), std::string::npos) << joint;
  EXPECT_NE(joint.find("shoe, dataset shoes"), std::string::npos) << joint;
  WriteFileAtomic(dir / "run" / "metrics.csv", train::EpochMetrics::CsvHeader() + "\n1,2,3\n");
  EXPECT_TRUE(Mentions(Inspect(dir / "run", {}).problems, "metrics.csv", "line 2"));
}

/// Runs `command` (a shell line), returning its stdout.
std::string Output(const std::string& command) {
  std::string out;
  if (FILE* pipe = popen(command.c_str(), "r")) {
    char buffer[4096];
    for (size_t n; (n = fread(buffer, 1, sizeof buffer, pipe)) > 0;) out.append(buffer, n);
    pclose(pipe);
  }
  return out;
}

TEST(Viewer, HeadlessChromiumRendersASampleAndAMesh) {
  const char* chromium = "/usr/bin/chromium";
  if (!fs::exists(chromium)) GTEST_SKIP() << "Debian's chromium is not installed (tools/setup --test installs it)";
  const fs::path dir = test::TempDir();
  testing::WriteSyntheticDataset(dir / "ds", {.files = 4, .samples_per_file = 2, .handles = true});
  const DatasetInfo info = ReadDatasetInfo(dir / "ds");
  // The scan folders beside the dataset hold the meshes; a tetrahedron stands in for the first scan's object.
  fs::create_directories(dir / "scans" / info.files[0].scan / "label");
  TriangleMesh tetra;
  tetra.vertices = {{0, 0, 0}, {0.1f, 0, 0}, {0, 0.1f, 0}, {0, 0, 0.1f}};
  tetra.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  WriteMesh(dir / "scans" / info.files[0].scan / "label" / "object.ply", tetra);

  const fs::path log = dir / "serve.log";
  const std::string pid = Output(std::string(KEYSHAPE_BINARY) + " inspect " + (dir / "ds").string() + " --serve 0 > " +
                                 log.string() + " 2>&1 & echo $!");
  std::string port;
  for (int wait = 0; wait < 100 && port.empty(); ++wait) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    const std::string text = fs::exists(log) ? ReadFileBytes(log) : "";
    const size_t at = text.find("http://127.0.0.1:");
    if (at != std::string::npos) port = text.substr(at + 17, text.find('/', at + 17) - at - 17);
  }
  ASSERT_FALSE(port.empty()) << (fs::exists(log) ? ReadFileBytes(log) : "no log");
  const std::string browser = std::string(chromium) +
                              " --headless --no-sandbox --use-angle=swiftshader --enable-unsafe-swiftshader "
                              "--window-size=1100,700 --virtual-time-budget=15000 ";
  const std::string page = "'http://127.0.0.1:" + port + "/?file=0&sample=1";
  const std::string dom = Output(browser + "--dump-dom " + page + "' 2>/dev/null");
  EXPECT_NE(dom.find("rendered sample 1 of"), std::string::npos) << dom.substr(0, 2000);
  Output(browser + "--screenshot=" + (dir / "viewer.png").string() + " " + page + "' 2>/dev/null");
  const std::string mesh = Output(browser + "--dump-dom " + page + "&show=object' 2>/dev/null");
  EXPECT_NE(mesh.find("rendered the object mesh of"), std::string::npos) << mesh.substr(0, 2000);
  Output("kill " + pid);
  // The 3D view (right of the 260 px file list, below the bar) is not blank: the voxels are drawn.
  const cv::Mat shot = cv::imread((dir / "viewer.png").string(), cv::IMREAD_COLOR);
  ASSERT_FALSE(shot.empty());
  int coloured = 0;
  for (int y = 80; y < shot.rows; y += 2)
    for (int x = 270; x < shot.cols - 400; x += 2) {
      const cv::Vec3b c = shot.at<cv::Vec3b>(y, x);
      coloured += std::abs(int(c[0]) - int(c[2])) > 40;  // blue or green voxels, not the grey background
    }
  EXPECT_GT(coloured, 200) << "screenshot: " << (dir / "viewer.png");
}

TEST(Demo, RunsEndToEndAndResumes) {
  const fs::path dir = test::TempDir();
  DemoConfig c;
  c.out = dir / "demo";
  c.scenes = 20, c.frames = 8, c.width = 320, c.height = 240, c.epochs = 1;
  const DemoResult first = RunDemo(c);
  ASSERT_EQ(first.steps.size(), 7u);  // simulate, dataset build, train, export, eval, infer, plan
  const std::string html = ReadFileBytes(first.report);
  EXPECT_NE(html.find("shape completion (keyshape)"), std::string::npos);
  EXPECT_NE(html.find("6-DoF pose + template"), std::string::npos);
  EXPECT_NE(html.find("summary.png"), std::string::npos);
  ExpectPicture(c.out / "summary.png");
  ExpectPicture(c.out / "training.png", 5);
  ExpectPicture(c.out / "plan.png");  // the first test mug's plan (keyshape plan), in the report
  EXPECT_NE(html.find("<h2>Planning</h2>"), std::string::npos);
  const auto metrics = nlohmann::json::parse(ReadFileBytes(c.out / "metrics.json"));
  // Simulated scans: every method is scored against the truth too, and a sixth row scores the training target (the
  // labels) against it. The labels lie near the truth: a wrong pose, frame or grid in placing the truth would put it
  // centimetres away (IoU near 0, keypoints off by tens of mm).
  EXPECT_EQ(metrics["against_truth"], true);
  EXPECT_EQ(metrics["safety_judged_by"], "truth");
  ASSERT_EQ(metrics["methods"].size(), 6u);
  const auto& labels = metrics["methods"][5];
  EXPECT_EQ(labels["method"], "labels (the training target)");
  EXPECT_TRUE(labels["label"]["iou"].is_null());
  EXPECT_GT(labels["truth"]["iou"].get<double>(), 0.5) << labels.dump();
  for (const auto& [name, mm] : labels["truth"]["keypoint_mm"].items()) EXPECT_LT(mm.get<double>(), 10.0) << name;
  EXPECT_GT(metrics["methods"][0]["safety"]["cases"].get<int>(), 0);
  EXPECT_NE(html.find("Against the simulator's truth"), std::string::npos);
  // Export chose the decode level against the scans' label meshes. Moved into each val sample's grid, the label mesh
  // lies on its distance target's ridge, where the target is the band (it falls off either side of a face): a wrong
  // pose or frame would put it where the target is far from the band.
  const DatasetInfo built = ReadDatasetInfo(c.out / "dataset");
  const auto model_meta = nlohmann::json::parse(infer::Perceiver(c.out / "model.pt").info().metadata);
  EXPECT_EQ(model_meta["decode"]["against"], "label mesh") << model_meta["decode"].dump();
  const std::vector<DatasetFile> val = built.Split("val");
  ASSERT_FALSE(val.empty());
  const auto surfaces = LabelMeshSurfaces(built, val, c.out / "scans");
  ASSERT_TRUE(surfaces.has_value());
  const SampleBlock block = ReadSampleFile(built, val[0]);
  ASSERT_GE(surfaces->size(), static_cast<size_t>(block.count));
  const double voxel = built.Voxel();
  std::vector<double> off;  // |target - band| at the nearest voxel centre, in voxels
  for (const Eigen::Vector3f& p : surfaces->front()) {
    int64_t index = 0;
    for (int a = 0; a < 3; ++a) {
      index = index * built.resolution + std::clamp(static_cast<int>(p[a] / voxel), 0, built.resolution - 1);
    }
    off.push_back(std::abs(block.distance[index] - built.distance_band_m) / voxel);
  }
  ASSERT_GT(off.size(), 1000u);
  std::sort(off.begin(), off.end());
  EXPECT_LT(off[off.size() / 2], 0.5);  // a voxel centre within half a diagonal of the face
  EXPECT_LT(off[off.size() * 9 / 10], 1.0);
  // Every never-seen instance of the dataset has its bundle (at 320 x 240 and 8 frames some handles are not
  // reconstructed well enough to label: those scans are recorded as failed and left out).
  const DatasetInfo info = ReadDatasetInfo(c.out / "dataset");
  int novel = 0;
  for (const auto& f : info.files) {
    if (f.split == "train") continue;
    ++novel;
    EXPECT_TRUE(fs::exists(c.out / "infer" / f.scan / "object.sdf")) << f.scan;
  }
  EXPECT_GE(novel, 2);
  EXPECT_EQ(info.failed.empty(), html.find("failed") == std::string::npos);
  // inspect --check follows the dataset to its scans (beside it): sound, until a scan loses frames.
  const InspectResult checked = Inspect(c.out / "dataset", {.check = true});
  EXPECT_TRUE(checked.problems.empty()) << Joined(checked.problems);
  EXPECT_NE(checked.summary.find("scan folders found for " + std::to_string(info.files.size())), std::string::npos);
  // Again: everything is up to date, the same numbers come out.
  const DemoResult second = RunDemo(c);
  EXPECT_EQ(ReadFileBytes(c.out / "metrics.json"), metrics.dump(2) + "\n");
  // simulate, dataset build and train find their work done; export, eval, infer and plan run again (eval and export
  // compare 20,000-point surfaces, most of the second run).
  double first_total = 0, second_total = 0;
  for (size_t s = 0; s < 3; ++s) first_total += first.steps[s].seconds, second_total += second.steps[s].seconds;
  std::printf("resumed: simulate, dataset build and train %.1f s, against %.1f s the first time\n", second_total,
              first_total);
  EXPECT_LT(second_total, first_total / 3);  // 33 s against 158 s on this 2-core machine, beside another build
  // Damaged truth: one line naming the file, and metrics.json as it was.
  std::string test_scan;
  for (const auto& f : info.files)
    if (f.split == "test") test_scan = f.scan;
  const fs::path keypoints = c.out / "scans" / test_scan / "truth" / "keypoints.json";
  const std::string kept = ReadFileBytes(keypoints);
  test::WriteText(keypoints, "{\"frame\": \"world\", \"keypoints\": [{\"name\": \"bottom_center\"}]}");
  eval::EvalConfig broken{.model = c.out / "model.pt", .dataset = c.out / "dataset"};
  try {
    eval::Evaluate(broken);
    ADD_FAILURE() << "damaged truth was read";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find(keypoints.string()), std::string::npos) << error.what();
  }
  test::WriteText(keypoints, kept);
  const fs::path scan = c.out / "scans" / info.files[0].scan;
  for (int frame = 4; frame < 8; ++frame) fs::remove(scan / "depth" / (std::string("00000") + char('0' + frame) + ".png"));
  const InspectResult damaged = Inspect(c.out / "dataset", {.check = true});
  EXPECT_TRUE(Mentions(damaged.problems, info.files[0].scan, "")) << Joined(damaged.problems);
}

// Shoes through every stage: their grid (0.40 m) and keypoints travel from the scans to the dataset and the model, the
// safety experiment places them in the shelf's slot, and a model refuses a frame of another category.
TEST(Demo, ShoesGoThroughEveryStage) {
  const fs::path dir = test::TempDir();
  DemoConfig c;
  c.out = dir / "demo", c.category = "shoe";  // shoe_0003, 0008 and 0012 fall in test, 0015 in val
  c.scenes = 16, c.frames = 8, c.width = 320, c.height = 240, c.epochs = 1;
  const DemoResult result = RunDemo(c);
  ASSERT_EQ(result.steps.size(), 7u);
  const DatasetInfo info = ReadDatasetInfo(c.out / "dataset");
  EXPECT_EQ(info.category, "shoe");
  EXPECT_EQ(info.extent_m, 0.40);  // the category's: no stage was told
  EXPECT_EQ(info.resolution, 32);
  EXPECT_EQ(info.keypoint_names,
            (std::vector<std::string>{"toe_top", "toe_bottom", "heel_bottom", "heel_top", "tongue", "sole_center"}));
  EXPECT_EQ(info.keypoint_mirror, (std::vector<int>{0, 1, 2, 3, 4, 5}));
  const infer::Perceiver perceiver(c.out / "model.pt");
  EXPECT_EQ(perceiver.info().category, "shoe");
  EXPECT_EQ(perceiver.info().extent_m, 0.40);
  EXPECT_EQ(perceiver.info().keypoint_names, info.keypoint_names);
  EXPECT_EQ(perceiver.info().keypoint_mirror, info.keypoint_mirror);
  const auto metrics = nlohmann::json::parse(ReadFileBytes(c.out / "metrics.json"));
  EXPECT_EQ(metrics["safety_task"], "shoe_on_shelf");
  EXPECT_EQ(metrics["safety_judged_by"], "truth");
  ASSERT_EQ(metrics["methods"].size(), 6u);
  for (int m = 0; m < 5; ++m) {  // the completer and every baseline, each in every slot
    EXPECT_GT(metrics["methods"][m]["safety"]["cases"].get<int>(), 0) << metrics["methods"][m]["method"];
    EXPECT_TRUE(metrics["methods"][m]["safety"]["holder_test"].is_null());  // the mug container's own check
  }
  const std::string html = ReadFileBytes(result.report);
  EXPECT_NE(html.find("shoe_on_shelf"), std::string::npos);
  EXPECT_EQ(html.find("holder test FN"), std::string::npos);
  ExpectPicture(c.out / "summary.png");
  ExpectPicture(c.out / "plan.png");  // the first test shoe in the slot
  // The shoe model refuses a mug's frame, naming the scan and the frame.
  sim::SimulateConfig mug{.scenes = 1, .frames = 2, .width = 160, .height = 120};
  const fs::path mug_scan = sim::Simulate(mug, dir / "mugs").scans.front();
  try {
    infer::PerceiveScanFrame(perceiver, mug_scan, 1);
    ADD_FAILURE() << "a mug frame was completed by the shoe model";
  } catch (const InputError& error) {
    EXPECT_NE(std::string(error.what()).find((mug_scan / "scan.json").string()), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("frame 1"), std::string::npos) << error.what();
    EXPECT_NE(std::string(error.what()).find("shoe"), std::string::npos) << error.what();
  }
}

}  // namespace
}  // namespace keyshape::report
