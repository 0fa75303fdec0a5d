#include "tools/sim/Simulate.hpp"

#include <algorithm>
#include <cmath>
#include <optional>
#include <atomic>
#include <cstdio>
#include <exception>
#include <mutex>
#include <thread>

#include <nlohmann/json.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Category.hpp"
#include "datasets/Error.hpp"
#include "datasets/Image.hpp"
#include "datasets/Pose.hpp"
#include "datasets/Rasterizer.hpp"
#include "datasets/RobotScan.hpp"
#include "datasets/Scan.hpp"
#include "datasets/Text.hpp"
#include "tools/sim/Mug.hpp"
#include "tools/sim/Shoe.hpp"
#include "tools/sim/Truth.hpp"

namespace keyshape::sim {
namespace fs = std::filesystem;

std::string SceneSettings(const SimulateConfig& c, int index, bool background) {
  nlohmann::json settings = FingerprintJson(c);
  settings["scene"] = index;
  settings["background"] = background;
  return settings.dump();
}

namespace {

constexpr const char* kMeshPrefix = "mesh:";
constexpr uint64_t kHandEyeStream = 1ull << 40;  ///< an Rng stream no scene index reaches
/// A scene's stream of its drawn viewpoints (--viewpoints varied), beside its object (1), scene (2), path (3), poses
/// (4, 5) and frames (10, 11).
constexpr uint64_t kViewpointStream = 6;

bool IsMesh(const std::string& category) { return category.rfind(kMeshPrefix, 0) == 0; }

/// The mesh settings with the path that `category` names ("mesh:PATH").
MeshObjectConfig MeshConfig(const SimulateConfig& config) {
  MeshObjectConfig mesh = config.mesh;
  mesh.path = config.category.substr(std::char_traits<char>::length(kMeshPrefix));
  return mesh;
}


ScanInfo MakeScanInfo(const SimulateConfig& config, const std::string& category, int index, bool background) {
  ScanInfo info;
  info.camera = SimulatedCamera(config.width, config.height);
  info.depth_scale = 1000;
  info.frames = config.frames;
  info.pose_source = "kinematics";
  if (config.arm.enabled()) info.robot = ArmRobotInfo(config.arm);
  info.category = background ? "background" : category;
  Fingerprint fingerprint;
  fingerprint.Add(SceneSettings(config, index, background));
  char text[200];
  std::snprintf(text, sizeof(text), "keyshape simulate %s scene %d%s (seed %llu, %s noise) [settings %s]",
                config.category.c_str(), index, background ? " without its object" : "",
                static_cast<unsigned long long>(config.seed), NoiseModelName(config.noise).c_str(),
                fingerprint.Hex().c_str());
  info.source = text;
  return info;
}

/// One scan of `scene` along `truth_poses`: frames in parallel, truth alongside, renamed into place at the end.
struct ScanJob {
  const SimulateConfig& config;
  const Scene& scene;
  bool with_object;
  std::vector<Eigen::Isometry3d> truth_poses, reported_poses;
  Rng frame_rng;
  const ArmScan* arm = nullptr;  ///< a robot scan: its joint logs
  const HandEye* recorded_hand_eye = nullptr;
};

/// A robot scan's own files (joints.txt, hand_eye.json) and their truth.
void WriteArmFiles(const ArmScan& arm, const HandEye& recorded, const fs::path& scan, const fs::path& truth) {
  WriteJointLog(JointsPath(scan), arm.recorded_joints);
  WriteHandEye(HandEyePath(scan), recorded);
  fs::create_directories(truth);
  WriteJointLog(JointsPath(truth), arm.true_joints);
  WriteHandEye(HandEyePath(truth), {SimulatedHandEye(), {}, "keyshape simulate: the true mount"});
}

int WriteScan(const ScanJob& job, const fs::path& path, const ScanInfo& info, bool overwrite,
              const std::function<void()>& frame_done) {
  ScanWriter writer(path, info, job.reported_poses, overwrite);
  const fs::path truth = writer.staging_path() / "truth";
  WriteSceneTruth(truth, job.scene, job.with_object, job.truth_poses, job.config);
  if (job.arm) WriteArmFiles(*job.arm, *job.recorded_hand_eye, writer.staging_path(), truth);
  const std::vector<RenderItem> items = job.scene.Items(job.with_object);
  const int frames = static_cast<int>(job.truth_poses.size());
  std::vector<FrameLabel> records(frames);
  std::atomic<int> next{0}, resumed{0};
  std::exception_ptr failure;
  std::mutex mutex;
  auto work = [&] {
    for (int i = next++; i < frames; i = next++) {
      try {
        const bool staged = writer.HasFrame(i);
        const RenderedView view = Render(items, info.camera, job.truth_poses[i], {.color = !staged, .normals = !staged});
        if (job.with_object) records[i] = RecordFrameTruth(truth, i, view, job.scene, info.camera, job.truth_poses[i]);
        if (staged) {
          ++resumed;
        } else {
          Rng rng = job.frame_rng.Fork(static_cast<uint64_t>(i));
          writer.WriteFrame(i, {ApplyColorNoise(job.config.noise, view.color_bgr, rng),
                                ApplyDepthNoise(job.config.noise, view.depth_m, view.normals_camera, info.camera, rng)});
        }
        const std::lock_guard lock(mutex);
        frame_done();
      } catch (...) {
        const std::lock_guard lock(mutex);
        if (!failure) failure = std::current_exception();
        next = frames;
      }
    }
  };
  const int threads = std::max(1, job.config.threads > 0 ? job.config.threads
                                                         : static_cast<int>(std::thread::hardware_concurrency()));
  std::vector<std::thread> pool;
  for (int t = 1; t < std::min(threads, frames); ++t) pool.emplace_back(work);
  work();
  for (auto& thread : pool) thread.join();
  if (failure) std::rethrow_exception(failure);
  if (job.with_object) WriteFramesTruth(truth, records);
  writer.Finish();
  return resumed;
}

}  // namespace

void SimulateConfig::Validate() const {
  KS_THROW_UNLESS(category == "mug" || category == "shoe" || (IsMesh(category) && category.size() > 5),
                  "category must be mug, shoe or mesh:PATH", category);
  if (IsMesh(category)) MeshConfig(*this).Validate();
  KS_THROW_UNLESS(scenes > 0 && scenes <= 100000, scenes);
  KS_THROW_UNLESS(frames > 0 && frames <= 100000, frames);
  KS_THROW_UNLESS(width >= 16 && height >= 16 && width <= 4096 && height <= 4096, width, height);
  KS_THROW_UNLESS(threads >= 0, threads);
  pose_noise.Validate();
  arm.Validate();
  scene.Validate();
  trajectory.Validate();
  KS_THROW_UNLESS(viewpoints == "fixed" || viewpoints == "varied", viewpoints);
}

SimulateConfig WithArm(SimulateConfig config, const std::string& robot) {
  config.arm.robot = robot;
  config.noise = NoiseModel::kRealsense;  // the wrist camera works at 0.3 m, inside the Kinect model's 0.4 m minimum
  config.trajectory = ArmTrajectory();
  config.scene.workspace_half_m = kArmWorkspaceHalfM;
  return config;
}

CameraIntrinsics SimulatedCamera(int width, int height) {
  CameraIntrinsics camera;
  camera.width = width;
  camera.height = height;
  camera.fx_px = camera.fy_px = 525.0 * width / 640.0;
  camera.cx_px = 0.5 * (width - 1);
  camera.cy_px = 0.5 * (height - 1);
  return camera;
}

std::string SceneName(const SimulateConfig& config, int index) {
  char suffix[16];
  std::snprintf(suffix, sizeof(suffix), "_%04d", index);
  return (IsMesh(config.category) ? config.mesh.category : config.category) + suffix;
}

double MeshGridExtent(const std::vector<ObjectModel>& objects, double scale_jitter) {
  double diagonal = 0;
  for (const ObjectModel& object : objects) diagonal = std::max(diagonal, double(object.mesh.Bounds().diagonal().norm()));
  // The largest object at its largest scale across the grid, with the front margin (15 %) before it; whole cm.
  return std::ceil(100 * diagonal * (1 + scale_jitter) / 0.85) / 100;
}

ObjectModel MakeObject(const SimulateConfig& config, Rng& rng) {
  if (config.category == "mug") return BuildMug(SampleMugParams(rng));
  if (config.category == "shoe") return BuildShoe(SampleShoeParams(rng));
  return LoadMeshObject(MeshConfig(config));
}

SimulateConfig DrawViewpoints(const SimulateConfig& config, int index) {
  if (config.viewpoints == "fixed") return config;
  KS_THROW_UNLESS(config.viewpoints == "varied", config.viewpoints);
  const ViewpointRanges& r = kVariedViewpoints;
  Rng rng = Rng(config.seed).Fork(static_cast<uint64_t>(index)).Fork(kViewpointStream);
  SimulateConfig scene = config;
  TrajectoryConfig& t = scene.trajectory;
  t.min_elevation_deg = rng.Uniform(r.min_elevation_deg, r.max_elevation_deg - r.min_elevation_span_deg);
  t.max_elevation_deg = rng.Uniform(t.min_elevation_deg + r.min_elevation_span_deg, r.max_elevation_deg);
  t.min_distance_m = rng.Uniform(r.min_distance_m, r.max_distance_m - r.min_distance_span_m);
  t.max_distance_m = rng.Uniform(t.min_distance_m + r.min_distance_span_m, r.max_distance_m);
  t.azimuth_span_deg = rng.Uniform(r.min_sweep_deg, r.max_sweep_deg);
  const int fewest = std::max(1, (config.frames + 2) / 3), most = std::max(fewest, 2 * config.frames);
  scene.frames = std::min(most, fewest + static_cast<int>(rng.Uniform(0, most - fewest + 1)));
  return scene;
}

std::vector<fs::path> ExportMeshes(const SimulateConfig& config, const fs::path& out) {
  config.Validate();
  KS_THROW_UNLESS(!IsMesh(config.category), "--export-meshes makes meshes of mug or shoe", config.category);
  fs::create_directories(out);
  const Rng root(config.seed);
  std::vector<fs::path> written;
  for (int index = 0; index < config.scenes; ++index) {
    Rng object_rng = root.Fork(static_cast<uint64_t>(index)).Fork(1);  // the draw of scene `index`'s object
    const ObjectModel object = MakeObject(config, object_rng);
    const std::string name = SceneName(config, index);
    std::string yaml = "# " + name + ": keypoints in the mesh's frame and units (metres, z up)\nframe: object\nup: z\n"
                       "keypoints:\n";
    for (const Keypoint& k : object.keypoints) {
      yaml += "  " + k.name + ": [" + FormatDouble(k.position.x()) + ", " + FormatDouble(k.position.y()) + ", " +
              FormatDouble(k.position.z()) + "]\n";
    }
    WriteMesh(out / (name + ".ply"), object.mesh);
    WriteFileAtomic(out / (name + ".keypoints.yaml"), yaml);
    written.push_back(out / (name + ".ply"));
  }
  return written;
}

SimulateResult Simulate(const SimulateConfig& config, const fs::path& out, bool overwrite,
                        const ProgressCallback& progress) {
  config.Validate();
  // Mesh files are read once for all scenes, and before anything is written: a bad file leaves no output.
  std::vector<MeshSource> sources;
  std::vector<ObjectModel> mesh_objects;
  double mesh_extent_m = 0;
  if (IsMesh(config.category)) {
    sources = ListMeshSources(MeshConfig(config));
    for (const MeshSource& source : sources) mesh_objects.push_back(LoadMeshObject(MeshConfig(config), source));
    mesh_extent_m = MeshGridExtent(mesh_objects, config.mesh.scale_jitter);
  }
  fs::create_directories(out);
  SimulateResult result;
  std::vector<SimulateConfig> scenes;
  int total = 0;
  for (int index = 0; index < config.scenes; ++index) {
    scenes.push_back(DrawViewpoints(config, index));
    total += scenes.back().frames * (config.background_scan ? 2 : 1);
  }
  int done = 0;
  auto frame_done = [&] {
    ++done;
    if (progress) progress(done, total);
  };
  const Rng root(config.seed);
  // One rig per run: every scan shares the recorded hand-eye calibration and its error.
  Rng hand_eye_rng = root.Fork(kHandEyeStream);
  const HandEye recorded_hand_eye = config.arm.enabled() ? RecordedHandEye(config.arm, hand_eye_rng) : HandEye{};
  for (int index = 0; index < config.scenes; ++index) {
    const SimulateConfig& scene_config = scenes[index];
    const int per_scene = scene_config.frames * (config.background_scan ? 2 : 1);
    const fs::path path = out / SceneName(config, index), background = path.string() + "_background";
    const std::string category = IsMesh(config.category) ? config.mesh.category : config.category;
    ScanInfo info = MakeScanInfo(scene_config, category, index, false);
    // A mesh with keypoints is the scan's model: label aligns it and carries its keypoints; splits follow the mesh.
    const MeshSource* source = sources.empty() ? nullptr : &sources[index % sources.size()];
    if (source && !source->keypoints.empty()) {
      info.instance = source->Name();
      info.object_model = fs::absolute(source->mesh).lexically_normal().string();
      if (!BuiltinGridExtent(category)) info.grid_extent_m = mesh_extent_m;
    }
    const ScanInfo background_info = MakeScanInfo(scene_config, category, index, true);
    const bool object_done = !overwrite && ScanIsUpToDate(path, info);
    for (const auto& [scan, scan_info] : {std::pair{path, info}, std::pair{background, background_info}}) {
      std::error_code error;
      if (!overwrite && fs::exists(scan, error) && !ScanIsUpToDate(scan, scan_info)) {
        throw InputError(scan, "exists and holds another scan or other settings (remove it or pass --overwrite)");
      }
    }
    const bool background_done = !config.background_scan || (!overwrite && ScanIsUpToDate(background, background_info));
    result.scans.push_back(path);
    if (config.background_scan) result.scans.push_back(background);
    if (object_done && background_done) {
      result.scans_up_to_date += config.background_scan ? 2 : 1;
      done += per_scene;
      if (progress) progress(done, total);
      continue;
    }
    Rng rng = root.Fork(static_cast<uint64_t>(index));
    Rng object_rng = rng.Fork(1), scene_rng = rng.Fork(2), path_rng = rng.Fork(3);
    const Scene scene = MakeScene(
        source ? JitterScale(mesh_objects[index % sources.size()], config.mesh.scale_jitter, object_rng)
               : MakeObject(config, object_rng),
        config.scene, scene_rng);
    const Eigen::Vector3d target = scene.object_world.Bounds().center().cast<double>();
    const auto truth = ScanTrajectory(target, scene_config.frames, scene_config.trajectory, path_rng);
    for (const bool with_object : {true, false}) {
      if (!with_object && !config.background_scan) break;
      if (with_object ? object_done : background_done) {
        ++result.scans_up_to_date;
        done += scene_config.frames;
        continue;
      }
      Rng pose_rng = rng.Fork(with_object ? 4 : 5);
      std::optional<ArmScan> arm;
      if (config.arm.enabled()) {
        try {
          arm = FlyArm(truth, config.arm, recorded_hand_eye, pose_rng);
        } catch (const std::invalid_argument& error) {
          throw InputError(path, std::string(error.what()) + ": bring the views closer (--min/--max-elevation)");
        }
      }
      const ScanJob job{scene_config, scene, with_object, arm ? arm->truth_poses : truth,
                        arm ? arm->reported_poses : KinematicPoses(truth, config.pose_noise, pose_rng),
                        rng.Fork(with_object ? 10 : 11), arm ? &*arm : nullptr, &recorded_hand_eye};
      result.frames_resumed +=
          WriteScan(job, with_object ? path : background, with_object ? info : background_info, overwrite, frame_done);
    }
  }
  return result;
}

}  // namespace keyshape::sim
