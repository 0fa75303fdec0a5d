// CLI smoke tests and the bad-input table: every bad input gives exit 1, one error line naming the file
// (and frame), and leaves nothing at the output path.
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdlib>
#include <functional>
#include <map>
#include <set>
#include <sstream>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>

#include "datasets/Dataset.hpp"
#include "datasets/Import.hpp"
#include "datasets/Pose.hpp"
#include "datasets/RobotScan.hpp"
#include "datasets/Scan.hpp"
#include "label/Label.hpp"
#include "reconstruct/Reconstruct.hpp"
#include "tests/common/Fixtures.hpp"
#include "tools/cli/Cli.hpp"

namespace keyshape {
namespace {
namespace fs = std::filesystem;

struct RunResult {
  int code = -1;
  std::string out, err;
};

RunResult RunKeyshape(const std::string& arguments) {
  const fs::path dir = test::TempDir();
  const std::string command = std::string(KEYSHAPE_BINARY) + " " + arguments + " >" + (dir / "stdout").string() +
                              " 2>" + (dir / "stderr").string() + " </dev/null";
  const int status = std::system(command.c_str());
  RunResult result;
  result.code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  result.out = test::ReadText(dir / "stdout");
  result.err = test::ReadText(dir / "stderr");
  return result;
}

/// Lines of stderr that are not progress lines ("import: 3/5 (60%)").
std::vector<std::string> MessageLines(const std::string& err) {
  std::vector<std::string> lines;
  std::istringstream in(err);
  for (std::string line; std::getline(in, line);) {
    if (line.find("%)") == std::string::npos) lines.push_back(line);
  }
  return lines;
}

TEST(Cli, HelpForEverySubcommand) {
  for (const char* command : {"", "scan", "scan import", "scan info", "mesh", "mesh info", "simulate", "reconstruct",
                              "calibrate", "label", "voxelize", "dataset", "dataset build", "dataset merge", "train", "export",
                              "infer", "plan", "eval", "inspect", "demo"}) {
    const RunResult result = RunKeyshape(std::string(command) + " --help");
    EXPECT_EQ(result.code, 0) << command;
    EXPECT_NE(result.out.find("Usage"), std::string::npos) << command << ": " << result.out;
  }
}

TEST(Cli, BadUsageExitsTwo) {
  const auto dir = test::TempDir();
  for (const std::string arguments :
       {"", "frobnicate", "scan", "scan import --in x --out y", "scan import --format kitti --in x --out y",
        "scan import --format tum --in x --out y --depth-scale -5", "scan import --format tum --in x --out y --intrinsics 1,2",
        "scan info", "mesh info m.ply --scale 0", "scan info a --no-such-flag", "simulate --category cup --out x",
        "simulate --frames 0 --out x", "simulate --noise lidar --out x", "simulate", "simulate --category mesh:a.obj --sheet x.png",
        "simulate --out x --pose-noise-mm -1", "simulate --out x --mesh-up w --category mesh:a.obj", "reconstruct",
        "simulate --out x --robot ur5", "simulate --out x --hand-eye-error-mm 3",
        "simulate --out x --robot iiwa14 --pose-noise-mm 1", "simulate --out x --robot iiwa14 --joint-noise-deg -1",
        "calibrate", "calibrate s --rounds 0",
        "reconstruct s --refine magic", "reconstruct s --voxel-size 0", "reconstruct s --voxel-size 0.004 --truncation 0.002",
        "label", "label s --workspace 1,2,3", "label s --workspace 0,0,0,1,1,x", "label s --workspace 1,0,0,0,1,1",
        "label s --cut-height 0.05", "label s --frame -1", "label s --visible-tolerance 0", "voxelize s",
        "voxelize s --dataset d --resolution 2", "voxelize s --dataset d --extent -1", "dataset", "dataset build --scans x",
        "dataset build --scans x --out y --shard 3", "dataset build --scans x --out y --shard 2/2",
        "dataset build --scans x --out y --shard a/b", "dataset merge --out y", "train --dataset d",
        "train --dataset d --out r --device cuda", "train --dataset d --out r --width 6", "export r",
        "infer --model m --scan s --frame -1 --out o", "eval --model m --dataset d --out o --split nope",
        "plan --bundle b --task mug_in_a_box", "plan --bundle b --container-radius 0", "plan --out o"}) {
    const RunResult result = RunKeyshape(arguments);
    EXPECT_EQ(result.code, 2) << arguments << "\n" << result.err;
    EXPECT_FALSE(result.err.empty()) << arguments;
  }
}

// A flag made from a setting sets its field: scaled (mm to m), as a size (2G), as a box, as a path.
TEST(Cli, SettingFlagsSetTheirFields) {
  reconstruct::ReconstructConfig recon;
  CLI::App reconstruct_app;
  cli::AddSettings(&reconstruct_app, recon);
  reconstruct_app.parse("--motion-sigma-mm 2.5 --max-memory 2G --refine full --max-coarsenings 3 --threads 2", false);
  EXPECT_EQ(recon.icp.prior_sigma_m, 2.5 * 1e-3);
  EXPECT_EQ(recon.max_memory_bytes, size_t{2} << 30);
  EXPECT_EQ(recon.refine, "full");
  EXPECT_EQ(recon.max_coarsenings, 3);
  EXPECT_EQ(recon.tsdf.threads, 2);
  EXPECT_EQ(recon.tsdf.voxel_size_m, reconstruct::TsdfConfig{}.voxel_size_m);  // untouched
  EXPECT_NE(reconstruct_app.help().find("--motion-sigma-mm FLOAT:NONNEGATIVE=1\n"), std::string::npos)
      << reconstruct_app.help();  // the default in the flag's unit

  label::LabelConfig labels;
  CLI::App label_app;
  cli::AddSettings(&label_app, labels);
  label_app.parse("--workspace=-0.5,-0.5,0,0.5,0.5,0.3 --background empty_scene --keypoints k.yaml --category shoe", false);
  ASSERT_TRUE(labels.segment.workspace.has_value());
  EXPECT_EQ(labels.segment.workspace->min(), Eigen::Vector3d(-0.5, -0.5, 0));
  EXPECT_EQ(labels.segment.workspace->max(), Eigen::Vector3d(0.5, 0.5, 0.3));
  EXPECT_EQ(labels.background, "empty_scene");
  EXPECT_EQ(labels.keypoints_file, "k.yaml");
  EXPECT_EQ(labels.category, "shoe");
  CLI::App bad_app;
  label::LabelConfig bad;
  cli::AddSettings(&bad_app, bad);
  EXPECT_THROW(bad_app.parse("--workspace 1,0,0,0,1,1", false), cli::UsageError);

  CLI::App subset_app;
  EXPECT_THROW(cli::AddSettings(&subset_app, recon, {"tsdf.no_such_setting"}), std::logic_error);
}

TEST(Cli, ImportThenInfoOnSyntheticTum) {
  const auto dir = test::TempDir();
  test::WriteTumSequence(dir / "tum", 5);
  const std::string import = "scan import --format tum --in " + (dir / "tum").string() + " --out " + (dir / "scan").string();
  RunResult result = RunKeyshape(import);
  ASSERT_EQ(result.code, 0) << result.err;
  EXPECT_NE(result.out.find("imported 5 frames"), std::string::npos) << result.out;
  EXPECT_NE(result.err.find("import: 5/5 (100%)"), std::string::npos) << result.err;  // plain progress off a terminal
  result = RunKeyshape(import);  // a rerun is a no-op
  EXPECT_EQ(result.code, 0);
  EXPECT_NE(result.out.find("up to date"), std::string::npos) << result.out;
  result = RunKeyshape("scan info " + (dir / "scan").string());
  ASSERT_EQ(result.code, 0) << result.err;
  EXPECT_NE(result.out.find("frames        5"), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("64 x 48"), std::string::npos);
  result = RunKeyshape("scan info --json " + (dir / "scan").string());
  EXPECT_NE(result.out.find("\"frames\": 5"), std::string::npos) << result.out;
}

TEST(Cli, ImportOfTheRealTumKeyframes) {
  const auto folder = test::RealData("tum_fr3_cabinet_keyframes");
  KS_SKIP_WITHOUT(folder);
  const auto out = test::TempDir() / "tum";
  const RunResult result = RunKeyshape("scan import --format tum --in " + folder.string() +
                               " --poses truth_cam_poses.txt --associate index --out " + out.string());
  ASSERT_EQ(result.code, 0) << result.err;
  EXPECT_EQ(ScanReader(out).size(), 58);
}

TEST(Cli, MeshInfo) {
  const auto dir = test::TempDir();
  test::WriteText(dir / "tetra.obj", "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
  const RunResult result = RunKeyshape("mesh info " + (dir / "tetra.obj").string());
  ASSERT_EQ(result.code, 0) << result.err;
  EXPECT_NE(result.out.find("closed        yes"), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("166666.667 cm^3"), std::string::npos) << result.out;  // 1/6 m^3
}

/// One row of the bad-input table: how to break a good input, the command, and what the error must say.
struct BadInput {
  std::string name;
  std::function<void(const fs::path& tum, const fs::path& scan)> damage;
  std::string command;    ///< with TUM = the TUM source folder, SCAN = a good scan, OUT = the output path
  std::string expected;   ///< in the error line: the offending file's name and what is wrong
  std::string frame;      ///< "(frame N)" when the error is about one frame, else empty
};

std::string Substitute(std::string text, const std::string& key, const std::string& value) {
  for (size_t at; (at = text.find(key)) != std::string::npos;) text.replace(at, key.size(), value);
  return text;
}

const std::string kImport = "scan import --format tum --in TUM --out OUT";

std::vector<BadInput> BadInputs() {
  auto first_depth = [](const fs::path& tum) {
    std::vector<fs::path> files;
    for (const auto& e : fs::directory_iterator(tum / "depth")) files.push_back(e.path());
    std::sort(files.begin(), files.end());
    return files;
  };
  auto truth_line = [](const fs::path& tum, int data_line, const std::string& replacement) {
    std::istringstream in(test::ReadText(tum / "groundtruth.txt"));
    std::string text;
    int k = 0;
    for (std::string line; std::getline(in, line);) text += (line[0] != '#' && k++ == data_line ? replacement : line) + "\n";
    test::WriteText(tum / "groundtruth.txt", text);
  };
  auto edit_json = [](const fs::path& scan, const std::string& from, const std::string& to) {
    test::WriteText(scan / "scan.json", Substitute(test::ReadText(scan / "scan.json"), from, to));
  };
  // The imported scan as a robot scan: the iiwa14 at its zero posture in every frame, the camera on its flange.
  auto make_robot = [](const fs::path& scan, const std::string& joint_line_2 = "") {
    ScanInfo info = ParseScanJson(test::ReadText(scan / "scan.json"), scan / "scan.json");
    info.pose_source = "kinematics";
    info.robot = RobotInfo{};
    test::WriteText(scan / "scan.json", FormatScanJson(info));
    std::vector<JointSample> joints;
    for (int i = 0; i < info.frames; ++i) joints.push_back({i, 0.1 * i, Eigen::VectorXd::Zero(7)});
    WriteJointLog(JointsPath(scan), joints);
    WriteHandEye(HandEyePath(scan), HandEye{});
    if (!joint_line_2.empty()) {
      std::string log = test::ReadText(JointsPath(scan));
      const size_t begin = log.find("\n2 ") + 1;
      log.replace(begin, log.find('\n', begin) - begin, joint_line_2);
      test::WriteText(JointsPath(scan), log);
    }
  };
  return {
      {"missing input folder", [](auto& tum, auto&) { fs::remove_all(tum); }, kImport, "input folder not found", ""},
      {"missing frame file", [](auto&, auto& scan) { fs::remove(DepthPath(scan, 2)); }, "scan info SCAN",
       "000002.png (frame 2): frame file is missing", "(frame 2)"},
      {"corrupt depth PNG", [=](auto& tum, auto&) { test::WriteText(first_depth(tum)[1], "\x89PNG\r\n\x1a\ngarbage"); },
       kImport, "corrupt PNG", "(frame 1)"},
      {"truncated depth PNG in a scan", [](auto&, auto& scan) {
         const std::string png = test::ReadText(DepthPath(scan, 3));
         test::WriteText(DepthPath(scan, 3), png.substr(0, png.size() / 2)); }, "scan info SCAN",
       "000003.png (frame 3): corrupt PNG", "(frame 3)"},
      {"truncated JPEG colour", [](auto& tum, auto&) {
         std::vector<uint8_t> jpeg;
         cv::imencode(".jpg", test::SyntheticColor(test::SmallCamera(), 1), jpeg);
         std::vector<fs::path> files;
         for (const auto& e : fs::directory_iterator(tum / "rgb")) files.push_back(e.path());
         std::sort(files.begin(), files.end());
         test::WriteText(files[1], std::string(jpeg.begin(), jpeg.begin() + jpeg.size() / 2)); },
       kImport, "corrupt JPEG: Premature end of JPEG file", "(frame 1)"},
      {"8-bit depth", [=](auto& tum, auto&) {
         cv::imwrite(first_depth(tum)[2].string(), cv::Mat(48, 64, CV_8UC1, cv::Scalar(7))); }, kImport,
       "8-bit depth image, a 16-bit PNG is required", "(frame 2)"},
      {"colour/depth size mismatch", [](auto& tum, auto&) {
         for (const auto& e : fs::directory_iterator(tum / "rgb")) {
           cv::imwrite(e.path().string(), cv::Mat(24, 32, CV_8UC3, cv::Scalar(1, 2, 3)));
         } }, kImport, "colour image is 32x24 but its depth image is 64x48", "(frame 0)"},
      {"NaN quaternion", [=](auto& tum, auto&) { truth_line(tum, 4, "1305031102.0383 1 2 3 nan 0 0 1"); }, kImport,
       "groundtruth.txt: line 7: non-finite value 'nan'", ""},
      {"non-unit quaternion", [=](auto& tum, auto&) { truth_line(tum, 4, "1305031102.0383 1 2 3 0.5 0.5 0.5 1.5"); },
       kImport, "groundtruth.txt: line 7: quaternion (qx qy qz qw) has norm 1.73", ""},
      {"fewer poses than frames", [](auto&, auto& scan) {
         const std::string poses = test::ReadText(scan / "poses.txt");
         test::WriteText(scan / "poses.txt", poses.substr(0, poses.rfind('\n', poses.size() - 2) + 1)); },
       "scan info SCAN", "poses.txt: has 4 poses for 5 frames", ""},
      {"unparseable scan.json", [](auto&, auto& scan) { test::WriteText(scan / "scan.json", "{\"format\": \"keyshape-scan\","); },
       "scan info SCAN", "scan.json: not valid JSON", ""},
      {"unknown format version", [=](auto&, auto& scan) { edit_json(scan, "\"version\": 1", "\"version\": 7"); },
       "scan info SCAN", "scan.json: unsupported scan version 7", ""},
      {"empty trajectory", [](auto& tum, auto&) { test::WriteText(tum / "groundtruth.txt", "# nothing here\n"); },
       kImport, "groundtruth.txt: trajectory is empty", ""},
      {"negative depth scale", [=](auto&, auto& scan) { edit_json(scan, "\"depth_scale\": 5000.0", "\"depth_scale\": -5000.0"); },
       "scan info SCAN", "scan.json: camera.depth_scale must be positive, got -5000", ""},
      {"mesh file that is not a mesh", [](auto& tum, auto&) { test::WriteText(tum / "object.ply", "ply\nthis is a poem\n"); },
       "mesh info TUM/object.ply", "object.ply: not a readable mesh", ""},
      {"missing settings file", [](auto& tum, auto&) { fs::remove(tum / "camera.yaml"); }, kImport + " --camera cam.yaml",
       "cam.yaml: file not found", ""},
      {"rgb.txt with a broken line", [](auto& tum, auto&) { test::WriteText(tum / "rgb.txt", "# x\nabc rgb/1.png\n"); },
       kImport, "rgb.txt: line 2: expected \"timestamp filename\"", ""},
      {"reconstruct: truncated depth PNG", [](auto&, auto& scan) {
         const std::string png = test::ReadText(DepthPath(scan, 0));
         test::WriteText(DepthPath(scan, 0), png.substr(0, png.size() / 2)); }, "reconstruct SCAN --refine none",
       "000000.png (frame 0): corrupt PNG", "(frame 0)"},
      {"reconstruct: poses file with a NaN", [](auto&, auto& scan) {
         std::string poses = test::ReadText(scan / "poses.txt");
         poses.replace(poses.find(' '), 1, " nan ");
         test::WriteText(scan / "poses.txt", poses); }, "reconstruct SCAN", "poses.txt", ""},
      {"reconstruct: a memory budget no voxel size meets", [](const fs::path&, const fs::path&) {},
       "reconstruct SCAN --refine none --max-memory 100K --max-coarsenings 1", "needs more than --max-memory", ""},
      {"simulate: mesh file missing", [](const fs::path&, const fs::path&) {},
       "simulate --category mesh:TUM/mug.obj --frames 1 --out OUT", "mug.obj: mesh file not found", ""},
      {"simulate: not a mesh", [](const fs::path&, const fs::path&) {},
       "simulate --category mesh:TUM/rgb.txt --frames 1 --out OUT", "rgb.txt: ", ""},
      {"simulate: mesh in millimetres",
       [](const fs::path& tum, const fs::path&) {
         test::WriteText(tum / "mm.obj", "v 0 0 0\nv 100 0 0\nv 0 100 0\nv 0 0 100\nf 1 3 2\nf 1 2 4\nf 1 4 3\nf 2 3 4\n");
       },
       "simulate --category mesh:TUM/mm.obj --frames 1 --out OUT", "mm.obj: the mesh is 100 m across", ""},
      {"voxelize before label", [](const fs::path&, const fs::path&) {}, "voxelize SCAN --dataset OUT",
       "label/frames.json: missing: run `keyshape label` on the scan first", ""},
      {"voxelize labels made before label version 4",
       [](const fs::path&, const fs::path& scan) {
         test::WriteText(scan / "label" / "frames.json", R"({"frames": []})");
         test::WriteText(scan / "label" / "report.json", R"({"format": "keyshape-label-report", "version": 3})");
       },
       "voxelize SCAN --dataset OUT",
       "label/report.json: labels of version 3 lie outside both faces of a thin wall (made before the depth fit): "
       "run `keyshape label` on the scan again", ""},
      {"dataset build without scans", [](const fs::path& tum, const fs::path&) { fs::create_directories(tum / "none"); },
       "dataset build --scans TUM/nothing --out OUT", "nothing: scans folder not found", ""},
      {"train on a folder that is no dataset", [](const fs::path&, const fs::path&) {}, "train --dataset TUM --out OUT",
       "dataset.json: missing: not a dataset folder", ""},
      {"train on a dataset of version 2, from before the point decoder",
       [](const fs::path& tum, const fs::path&) {
         test::WriteText(tum / "old" / "dataset.json", R"({"format": "keyshape-dataset", "version": 2, "files": []})");
       },
       "train --dataset TUM/old --out OUT", "dataset version 2 predates the point decoder's training points", ""},
      {"export of a folder that is no run", [](const fs::path&, const fs::path&) {}, "export TUM --out OUT",
       "not a training run (no run.json)", ""},
      {"infer with a missing model", [](const fs::path&, const fs::path&) {},
       "infer --model TUM/model.pt --scan SCAN --frame 0 --out OUT", "model.pt: missing", ""},
      {"infer with a file that is no model", [](const fs::path& tum, const fs::path&) { test::WriteText(tum / "junk.pt", "junk"); },
       "infer --model TUM/junk.pt --scan SCAN --frame 0 --out OUT", "junk.pt: not a TorchScript archive", ""},
      {"plan of a folder that is no bundle", [](const fs::path&, const fs::path&) {}, "plan --bundle TUM --out OUT",
       "result.json: missing: not a keyshape bundle", ""},
      {"plan with a URDF for its scene", [](const fs::path& tum, const fs::path&) {
         test::WriteText(tum / "arm.urdf", "<?xml version=\"1.0\"?>\n<robot name=\"arm\"><link name=\"base\"/></robot>\n"); },
       "plan --bundle TUM --scene TUM/arm.urdf --out OUT", "arm.urdf: not SDFormat: its root element is <robot>", ""},
      {"plan with a broken SDFormat scene", [](const fs::path& tum, const fs::path&) {
         test::WriteText(tum / "scene.sdf", "<?xml version=\"1.0\"?>\n<sdf version=\"1.7\"><model name=\"m\"><link>"
                                            "</link></model></sdf>\n"); },
       "plan --bundle TUM --scene TUM/scene.sdf --out OUT", "element[link] is not specified", ""},
      {"plan with a scene whose mesh is missing", [](const fs::path& tum, const fs::path&) {
         test::WriteText(tum / "scene.sdf", "<?xml version=\"1.0\"?>\n<sdf version=\"1.7\"><model name=\"m\"><link "
                                            "name=\"l\"><collision name=\"c\"><geometry><mesh><uri>nowhere.obj</uri>"
                                            "</mesh></geometry></collision></link></model></sdf>\n"); },
       "plan --bundle TUM --scene TUM/scene.sdf --out OUT", "scene.sdf: the mesh of collision m::l::c: ", ""},
      {"plan with a scene without the task frame", [](const fs::path& tum, const fs::path&) {
         test::WriteText(tum / "scene.sdf", "<?xml version=\"1.0\"?>\n<sdf version=\"1.7\"><model name=\"m\"><link "
                                            "name=\"l\"><collision name=\"c\"><geometry><box><size>1 1 1</size></box>"
                                            "</geometry></collision></link></model></sdf>\n"); },
       "plan --bundle TUM --scene TUM/scene.sdf --out OUT", "scene.sdf: no frame \"container::place\"", ""},
      {"simulate of a mesh folder with a mesh that has no keypoints", [](const fs::path& tum, const fs::path&) {
         fs::create_directories(tum / "meshes");
         test::WriteText(tum / "meshes" / "box.obj", "v 0 0 0\nv 0.1 0 0\nv 0 0.1 0\nv 0 0 0.1\nf 1 3 2\nf 1 2 4\n"
                                                     "f 1 4 3\nf 2 3 4\n"); },
       "simulate --category mesh:TUM/meshes --out OUT",
       "box.obj: no keypoints beside it: box.keypoints.yaml is missing", ""},
      {"eval with a missing model", [](const fs::path&, const fs::path&) {},
       "eval --model TUM/none.pt --dataset TUM --out OUT", "none.pt: missing", ""},
      {"inspect of a folder that is no keyshape folder", [](const fs::path&, const fs::path&) {}, "inspect TUM",
       "not a dataset, scan or run folder", ""},
      {"inspect --check of a scan with a truncated depth PNG", [](auto&, auto& scan) {
         const std::string png = test::ReadText(DepthPath(scan, 1));
         test::WriteText(DepthPath(scan, 1), png.substr(0, png.size() / 2)); }, "inspect SCAN --check",
       "1 damaged or missing file, the first: ", "(frame 1)"},
      {"label before reconstruct", [](const fs::path&, const fs::path&) {}, "label SCAN",
       "poses_refined.txt: missing: run `keyshape reconstruct` on the scan first", ""},
      {"label: recon/ without its mesh", [](const fs::path& tum, const fs::path& scan) {
         fs::create_directories(scan / "recon");
         test::WriteText(scan / "recon/poses_refined.txt", test::ReadText(scan / "poses.txt"));
         test::WriteText(tum / "keypoints.json", "{\"frame\": \"world\", \"keypoints\": [}");
       }, "label SCAN --keypoints TUM/keypoints.json", "scene.ply: missing", ""},
      {"robot scan: joint count not matching the chain", [=](auto&, auto& scan) { make_robot(scan, "2 0.2 0 0 0 0 0 0"); },
       "reconstruct SCAN", "line 4: 6 joint angles, the robot has 7", "(frame 2)"},
      {"robot scan: angle outside its limits", [=](auto&, auto& scan) { make_robot(scan, "2 0.2 0 0 0 2.5 0 0 0"); },
       "reconstruct SCAN", "joint iiwa_joint_4 at 143.239 degrees is outside its limits [-120, 120]", "(frame 2)"},
      {"robot scan: URDF without the named link", [=](auto&, auto& scan) {
         make_robot(scan);
         test::WriteText(scan / "arm.urdf", "<robot name=\"arm\"><link name=\"base\"/></robot>");
         edit_json(scan, "\"iiwa14\"", "\"arm.urdf\"");
         edit_json(scan, "\"flange_link\": \"\"", "\"flange_link\": \"tool0\""); },
       "reconstruct SCAN", "arm.urdf: no link \"tool0\" (links: base)", ""},
      {"robot scan: non-rigid hand-eye", [=](auto&, auto& scan) {
         make_robot(scan);
         test::WriteText(HandEyePath(scan), "{\"format\": \"keyshape-hand-eye\", \"version\": 1, \"T_flange_camera\": "
                                            "[[2,0,0,0],[0,1,0,0],[0,0,1,0.05],[0,0,0,1]]}"); },
       "reconstruct SCAN", "hand_eye.json: field 'T_flange_camera' is not a rigid motion", ""},
      {"calibrate: a scan without joints", [](const fs::path&, const fs::path&) {}, "calibrate SCAN",
       "not a robot scan", ""},
  };
}

/// docs/bad_inputs.md: the table of bad inputs and the message each gives, kept equal to what the binary prints.
/// KEYSHAPE_UPDATE_DOCS=1 rewrites it from this run.
std::string BadInputDoc(const std::vector<std::array<std::string, 3>>& rows) {
  const auto cell = [](std::string text) { return Substitute(text, "|", "\\|"); };
  std::string out =
      "# Bad inputs and what keyshape says\n\n"
      "Each row breaks a good input (a small TUM sequence `TUM`, a scan imported from it `SCAN`) in one way and runs one\n"
      "command. Every one exits 1 with this one line on stderr, naming the file (and the frame), and writes nothing at\n"
      "the output path `OUT`. The table is a test (`Cli.BadInputTable` in tests/tools/test_cli.cpp): the messages are\n"
      "compared with what the binary prints; `KEYSHAPE_UPDATE_DOCS=1 build/test_cli --gtest_filter=Cli.BadInputTable`\n"
      "rewrites it.\n\n| case | command | message |\n|---|---|---|\n";
  for (const auto& [name, command, message] : rows) {
    out += "| " + cell(name) + " | `keyshape " + cell(command) + "` | `" + cell(message) + "` |\n";
  }
  return out;
}

TEST(Cli, BadInputTable) {
  const auto rows = BadInputs();
  ASSERT_GE(rows.size(), 25u);
  std::vector<std::array<std::string, 3>> documented;
  for (const BadInput& row : rows) {
    SCOPED_TRACE(row.name);
    const auto dir = test::TempDir() / Substitute(row.name, " ", "_");
    const fs::path tum = dir / "tum", scan = dir / "scan", out = dir / "out";
    test::WriteTumSequence(tum, 5);
    ImportScan(PlanImport({.format = "tum", .input = tum}), scan);
    row.damage(tum, scan);
    const std::string scan_json_before = fs::exists(scan / "scan.json") ? test::ReadText(scan / "scan.json") : "";
    const std::string command = Substitute(Substitute(Substitute(row.command, "TUM", tum.string()), "SCAN", scan.string()),
                                           "OUT", out.string());
    const RunResult result = RunKeyshape(command);
    EXPECT_EQ(result.code, 1) << command << "\n" << result.err;
    const auto lines = MessageLines(result.err);
    ASSERT_EQ(lines.size(), 1u) << result.err;
    EXPECT_EQ(lines[0].rfind("keyshape: error: ", 0), 0u) << lines[0];
    EXPECT_NE(lines[0].find(row.expected), std::string::npos) << lines[0];
    if (!row.frame.empty()) {
      EXPECT_NE(lines[0].find(row.frame), std::string::npos) << lines[0];
    }
    EXPECT_FALSE(fs::exists(out)) << "output written";
    EXPECT_FALSE(fs::exists(out.string() + ".partial")) << "staging left behind";
    if (!scan_json_before.empty()) {
      EXPECT_EQ(test::ReadText(scan / "scan.json"), scan_json_before);  // the input is untouched
    }
    // For the docs, the folders by their names in the table.
    std::string message = lines[0];
    for (const auto& [path, name] : {std::pair{tum, "TUM"}, {scan, "SCAN"}, {out, "OUT"}}) {
      message = Substitute(message, path.string(), name);
    }
    documented.push_back({row.name, row.command, message});
  }
  const fs::path doc = fs::path(KEYSHAPE_SOURCE_DIR) / "docs" / "bad_inputs.md";
  const std::string expected = BadInputDoc(documented);
  if (std::getenv("KEYSHAPE_UPDATE_DOCS")) test::WriteText(doc, expected);
  EXPECT_EQ(fs::exists(doc) ? test::ReadText(doc) : "", expected)
      << doc << " differs from what the binary prints: KEYSHAPE_UPDATE_DOCS=1 build/test_cli --gtest_filter=Cli.BadInputTable";
}

TEST(Cli, AFullDiskGivesOneClearErrorAndKeepsEarlierOutputs) {
  const auto dir = test::TempDir();
  const fs::path small = dir / "small";
  fs::create_directories(small);
  if (std::system(("mount -t tmpfs -o size=3m tmpfs " + small.string() + " 2>/dev/null").c_str()) != 0) {
    GTEST_SKIP() << "cannot mount a small tmpfs here (needs root): full-disk test skipped";
  }
  struct Unmount {
    fs::path at;
    ~Unmount() { [[maybe_unused]] const int status = std::system(("umount " + at.string()).c_str()); }
  } unmount{small};
  RunResult result = RunKeyshape("simulate --scenes 1 --frames 2 --width 80 --height 60 --out " + (small / "a").string());
  ASSERT_EQ(result.code, 0) << result.err;
  const std::string poses = test::ReadText(small / "a" / "mug_0000" / "poses.txt");
  // 30 frames at 640 x 480 need some 15 MB: the disk fills up part way.
  result = RunKeyshape("simulate --scenes 1 --frames 30 --out " + (small / "b").string());
  EXPECT_EQ(result.code, 1);
  const auto lines = MessageLines(result.err);
  ASSERT_EQ(lines.size(), 1u) << result.err;
  EXPECT_NE(lines[0].find("write failed (disk full?)"), std::string::npos) << lines[0];
  EXPECT_NE(lines[0].find("mug_0000.partial/"), std::string::npos) << lines[0];  // the file, in the staging folder
  EXPECT_FALSE(fs::exists(small / "b" / "mug_0000" / "scan.json"));              // no half scan in place
  EXPECT_EQ(ScanReader(small / "a" / "mug_0000").size(), 2);                      // the earlier scan is intact
  EXPECT_EQ(test::ReadText(small / "a" / "mug_0000" / "poses.txt"), poses);
}

// docs/datasets.md's worked example, at small size: a new category from a folder of meshes with their keypoints, with
// commands only (examples/category_from_meshes/run.sh): simulate, dataset build, train, export, eval. The simulator's
// own mugs fill the folder, and the two real scanned mugs join them when the real data is there.
TEST(Example, ANewCategoryFromMeshesWithCommandsOnly) {
  const fs::path dir = test::TempDir(), out = dir / "example";
  const fs::path ycb = test::RealData("mesh_ycb_025_mug"), graspnet = test::RealData("mesh_mug_6dofgraspnet");
  const bool real = fs::exists(ycb) && fs::exists(graspnet);
  if (!real) std::printf("no real data: the folder holds the simulator's mugs alone\n");
  const int meshes = 17 + (real ? 2 : 0);
  const std::string command = "cd " + std::string(KEYSHAPE_SOURCE_DIR) + " && KEYSHAPE=" + KEYSHAPE_BINARY +
                              " MESHES=17 SCENES=" + std::to_string(meshes) +
                              " FRAMES=8 WIDTH=320 HEIGHT=240 EPOCHS=1 examples/category_from_meshes/run.sh " +
                              out.string() + (real ? " " + ycb.parent_path().string() : "") + " >" +
                              (dir / "log").string() + " 2>&1";
  ASSERT_EQ(std::system(command.c_str()), 0) << test::ReadText(dir / "log");
  // The dataset: the new category, its grid from the meshes' size, splits by mesh with every split holding some.
  const DatasetInfo info = ReadDatasetInfo(out / "dataset");
  EXPECT_EQ(info.category, "cup");
  EXPECT_EQ(info.keypoint_names, (std::vector<std::string>{"bottom_center", "top_center", "handle_center"}));
  const ScanInfo first = ScanReader(out / "scans" / "cup_0000").info();
  EXPECT_EQ(info.extent_m, first.grid_extent_m);
  EXPECT_GT(info.extent_m, 0.15);
  std::map<std::string, std::set<std::string>> splits_of;  // instance -> splits
  for (const DatasetFile& f : info.files) splits_of[f.instance].insert(f.split);
  EXPECT_EQ(static_cast<int>(splits_of.size()) + static_cast<int>(info.failed.size()), meshes);
  for (const auto& [instance, splits] : splits_of) EXPECT_EQ(splits.size(), 1u) << instance;
  for (const char* split : {"train", "val", "test"}) EXPECT_GT(info.SplitSamples(split), 0) << split;
  if (real) {
    EXPECT_TRUE(splits_of.count("ycb_025_mug") && splits_of.count("graspnet_mug"));
  }
  // The label's keypoints came from each mesh's own, through its alignment to the scan (truth/ unread): they lie near
  // the true ones.
  std::vector<double> errors;
  for (const DatasetFile& f : info.files) {
    const auto label = nlohmann::json::parse(test::ReadText(out / "scans" / f.scan / "label" / "keypoints.json"));
    const auto truth = nlohmann::json::parse(test::ReadText(out / "scans" / f.scan / "truth" / "keypoints.json"));
    for (size_t k = 0; k < 3; ++k) {
      const auto a = label["keypoints"][k]["world"].get<std::vector<double>>();
      const auto b = truth["keypoints"][k]["world"].get<std::vector<double>>();
      errors.push_back(std::hypot(a[0] - b[0], a[1] - b[1], a[2] - b[2]));
    }
    const auto report = nlohmann::json::parse(test::ReadText(out / "scans" / f.scan / "label" / "report.json"));
    EXPECT_GT(report["model_fit"]["within_5mm"].get<double>(), 0.7) << f.scan;
  }
  std::sort(errors.begin(), errors.end());
  std::printf("label keypoints against the truth: median %.1f mm, worst %.1f mm\n", 1e3 * errors[errors.size() / 2],
              1e3 * errors.back());
  EXPECT_LT(errors[errors.size() / 2], 0.008);
  // The eval table: every method scored against the truth; no safety task for a category the planner does not know.
  const auto metrics = nlohmann::json::parse(test::ReadText(out / "metrics.json"));
  EXPECT_EQ(metrics["against_truth"], true);
  EXPECT_EQ(metrics["safety_task"], "");
  ASSERT_EQ(metrics["methods"].size(), 6u);
  EXPECT_TRUE(metrics["methods"][0]["truth"]["fscore_5mm"].is_number());
  EXPECT_EQ(metrics["methods"][0]["safety"]["cases"], 0);
}

TEST(Cli, SimulateThenScanInfo) {
  const auto dir = test::TempDir();
  const std::string simulate = "simulate --category mug --scenes 2 --frames 3 --width 80 --height 60 --out " +
                               (dir / "sim").string();
  RunResult result = RunKeyshape(simulate);
  ASSERT_EQ(result.code, 0) << result.err;
  EXPECT_NE(result.out.find("simulated 2 scans of 3 frames"), std::string::npos) << result.out;
  result = RunKeyshape(simulate);
  EXPECT_NE(result.out.find("2 already up to date"), std::string::npos) << result.out;
  result = RunKeyshape("scan info " + (dir / "sim" / "mug_0001").string());
  ASSERT_EQ(result.code, 0) << result.err;
  EXPECT_NE(result.out.find("category      mug"), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("80 x 60"), std::string::npos) << result.out;
  result = RunKeyshape(simulate + " --seed 5");  // other settings: refused, nothing touched
  EXPECT_EQ(result.code, 1);
  EXPECT_NE(result.err.find("--overwrite"), std::string::npos) << result.err;
  result = RunKeyshape("simulate --category shoe --sheet " + (dir / "sheet.png").string());
  ASSERT_EQ(result.code, 0) << result.err;
  EXPECT_EQ(cv::imread((dir / "sheet.png").string()).cols, 1024);
  result = RunKeyshape("simulate --category mug --list-parameters");
  EXPECT_NE(result.out.find("| `height_m` | 0.07 | 0.13 | m |"), std::string::npos) << result.out;
}

// simulate --robot, then calibrate in place: the scans' hand_eye.json and poses.txt move to the estimate, which is
// nearer the true mount than the recorded one; the recorded calibration is kept; label and voxelize then run on it.
TEST(Cli, SimulateARobotThenCalibrateInPlace) {
  const auto dir = test::TempDir();
  RunResult result = RunKeyshape("simulate --robot iiwa14 --scenes 2 --frames 16 --width 320 --height 240 --out " +
                                 (dir / "arm").string());
  ASSERT_EQ(result.code, 0) << result.err;
  const fs::path a = dir / "arm" / "mug_0000", b = dir / "arm" / "mug_0001";
  const std::string recorded = test::ReadText(HandEyePath(a)), poses = test::ReadText(a / "poses.txt");
  result = RunKeyshape("calibrate " + a.string() + " " + b.string() + " --rounds 1");
  ASSERT_EQ(result.code, 0) << result.err;
  EXPECT_NE(result.out.find("updated hand_eye.json and poses.txt of 2 scans"), std::string::npos) << result.out;
  EXPECT_NE(result.out.find("1-sigma"), std::string::npos) << result.out;
  for (const fs::path& scan : {a, b}) {
    EXPECT_EQ(test::ReadText(scan / "hand_eye.recorded.json"), recorded);
    const Eigen::Isometry3d truth = ReadHandEye(HandEyePath(scan / "truth"), 7).T_flange_camera;
    const Eigen::Isometry3d before = ReadHandEye(scan / "hand_eye.recorded.json", 7).T_flange_camera;
    const Eigen::Isometry3d after = ReadHandEye(HandEyePath(scan), 7).T_flange_camera;
    EXPECT_LT((after.translation() - truth.translation()).norm(), 0.5 * (before.translation() - truth.translation()).norm());
    // poses.txt follows the new calibration, as the reader does.
    const ScanReader reader(scan);
    const auto written = ReadTumTrajectory(scan / "poses.txt");
    for (int i = 0; i < reader.size(); ++i) {
      EXPECT_LT((written[i].T_world_camera.matrix() - reader.poses()[i].matrix()).cwiseAbs().maxCoeff(), 1e-9);
    }
  }
  EXPECT_NE(test::ReadText(a / "poses.txt"), poses);
  // A joint-log scan flows through the rest of the pipeline unchanged: masks as the truth's, samples written.
  ASSERT_EQ(RunKeyshape("reconstruct " + a.string()).code, 0);
  ASSERT_EQ(RunKeyshape("label " + a.string()).code, 0);
  const cv::Mat mask = cv::imread((a / "label/masks/000008.png").string(), cv::IMREAD_GRAYSCALE);
  const cv::Mat truth = cv::imread((a / "truth/masks/000008.png").string(), cv::IMREAD_GRAYSCALE);
  ASSERT_FALSE(mask.empty());
  const double both = cv::countNonZero(mask & truth), either = cv::countNonZero(mask | truth);
  EXPECT_GT(both / either, 0.85);
  result = RunKeyshape("voxelize " + a.string() + " --dataset " + (dir / "ds").string());
  ASSERT_EQ(result.code, 0) << result.err;
  EXPECT_NE(result.out.find("16 samples"), std::string::npos) << result.out;
}

TEST(Cli, SimulateThenReconstruct) {
  const auto dir = test::TempDir();
  ASSERT_EQ(RunKeyshape("simulate --category mug --frames 4 --width 320 --height 240 --out " + (dir / "sim").string()).code, 0);
  const fs::path scan = dir / "sim" / "mug_0000";
  RunResult result = RunKeyshape("reconstruct " + scan.string());
  ASSERT_EQ(result.code, 0) << result.err;
  EXPECT_NE(result.out.find("reconstructed 4 frames (0 failed to align)"), std::string::npos) << result.out;
  for (const char* file : {"poses_refined.txt", "scene.ply", "scene.tsdf", "report.json"}) {
    EXPECT_TRUE(fs::is_regular_file(scan / "recon" / file)) << file;
  }
  result = RunKeyshape("reconstruct " + (dir / "missing").string());
  EXPECT_EQ(result.code, 1);
  EXPECT_NE(result.err.find("missing"), std::string::npos) << result.err;
}

TEST(Cli, ExistingOutputIsNeverDamaged) {
  const auto dir = test::TempDir();
  test::WriteTumSequence(dir / "a", 3);
  test::WriteTumSequence(dir / "b", 4);
  ASSERT_EQ(RunKeyshape("scan import --format tum --in " + (dir / "a").string() + " --out " + (dir / "scan").string()).code, 0);
  const std::string before = test::ReadText(dir / "scan" / "scan.json");
  RunResult result = RunKeyshape("scan import --format tum --in " + (dir / "b").string() + " --out " + (dir / "scan").string());
  EXPECT_EQ(result.code, 1);
  EXPECT_NE(result.err.find("output exists and holds something else"), std::string::npos) << result.err;
  EXPECT_EQ(test::ReadText(dir / "scan" / "scan.json"), before);
  result = RunKeyshape("scan import --format tum --in " + (dir / "b").string() + " --out " + (dir / "scan").string() + " --overwrite");
  EXPECT_EQ(result.code, 0) << result.err;
  EXPECT_EQ(ScanReader(dir / "scan").size(), 4);
}

}  // namespace
}  // namespace keyshape
