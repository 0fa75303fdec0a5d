// Rendering cost of one simulated frame: the rasterizer alone, and the whole frame (render, sensor noise, PNG).
// Target (issue 3): under 10 ms per 640x480 tabletop frame on one core.
#include <benchmark/benchmark.h>
#include <malloc.h>

#include <opencv2/core.hpp>

#include "datasets/Image.hpp"
#include "datasets/Rasterizer.hpp"
#include "tools/sim/Mug.hpp"
#include "tools/sim/Scene.hpp"
#include "tools/sim/SensorNoise.hpp"
#include "tools/sim/Simulate.hpp"
#include "tools/sim/Trajectory.hpp"

namespace {

using namespace keyshape;
using namespace keyshape::sim;

struct Fixture {
  Scene scene;
  std::vector<Eigen::Isometry3d> poses;
  CameraIntrinsics camera = SimulatedCamera(640, 480);
  Fixture() {
    Rng rng(7);
    SceneConfig config;
    config.distractors = 3;
    scene = MakeScene(BuildMug(SampleMugParams(rng)), config, rng);
    poses = ScanTrajectory(scene.object_world.Bounds().center().cast<double>(), 16, {}, rng);
  }
};

const Fixture& Shared() {
  static const Fixture fixture;
  return fixture;
}

void BM_RenderDepthOnly(benchmark::State& state) {
  const Fixture& f = Shared();
  const auto items = f.scene.Items();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(Render(items, f.camera, f.poses[i++ % f.poses.size()], {.color = false}));
  }
}
BENCHMARK(BM_RenderDepthOnly)->Unit(benchmark::kMillisecond);

void BM_RenderColorNormals(benchmark::State& state) {
  const Fixture& f = Shared();
  const auto items = f.scene.Items();
  size_t i = 0;
  for (auto _ : state) {
    benchmark::DoNotOptimize(Render(items, f.camera, f.poses[i++ % f.poses.size()], {.color = true, .normals = true}));
  }
}
BENCHMARK(BM_RenderColorNormals)->Unit(benchmark::kMillisecond);

void BM_KinectNoise(benchmark::State& state) {
  const Fixture& f = Shared();
  const RenderedView view = Render(f.scene.Items(), f.camera, f.poses[0], {.color = true, .normals = true});
  Rng rng(1);
  for (auto _ : state) {
    benchmark::DoNotOptimize(ApplyDepthNoise(NoiseModel::kKinect, view.depth_m, view.normals_camera, f.camera, rng));
    benchmark::DoNotOptimize(ApplyColorNoise(NoiseModel::kKinect, view.color_bgr, rng));
  }
}
BENCHMARK(BM_KinectNoise)->Unit(benchmark::kMillisecond);

void BM_EncodePngs(benchmark::State& state) {
  const Fixture& f = Shared();
  const RenderedView view = Render(f.scene.Items(), f.camera, f.poses[0], {.color = true, .normals = true});
  for (auto _ : state) {
    benchmark::DoNotOptimize(EncodeColorPng(view.color_bgr));
    benchmark::DoNotOptimize(EncodeDepthPng(view.depth_m, 1000));
  }
}
BENCHMARK(BM_EncodePngs)->Unit(benchmark::kMillisecond);

// What `simulate` does per frame apart from the small truth records and writing files: the view, kinect noise on
// depth and colour, and the three PNGs (colour, depth, mask).
void BM_SimulatedFrame(benchmark::State& state) {
  const Fixture& f = Shared();
  const auto items = f.scene.Items();
  Rng rng(1);
  size_t i = 0;
  for (auto _ : state) {
    const Eigen::Isometry3d& pose = f.poses[i++ % f.poses.size()];
    const RenderedView view = Render(items, f.camera, pose, {.color = true, .normals = true});
    const cv::Mat mask = view.instance == kObjectInstance;
    benchmark::DoNotOptimize(EncodeMaskPng(mask));
    benchmark::DoNotOptimize(EncodeColorPng(ApplyColorNoise(NoiseModel::kKinect, view.color_bgr, rng)));
    benchmark::DoNotOptimize(
        EncodeDepthPng(ApplyDepthNoise(NoiseModel::kKinect, view.depth_m, view.normals_camera, f.camera, rng), 1000));
  }
}
BENCHMARK(BM_SimulatedFrame)->Unit(benchmark::kMillisecond);

}  // namespace

int main(int argc, char** argv) {
  mallopt(M_MMAP_THRESHOLD, 64 << 20);  // as the keyshape binary does (tools/main.cpp)
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
}
