#pragma once
/// Test fixtures: temporary folders, the optional real data in ../shared/data, synthetic RGBD sequences.

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <sys/types.h>

#include <Eigen/Geometry>
#include <gtest/gtest.h>
#include <opencv2/core/mat.hpp>

#include "datasets/Camera.hpp"
#include "datasets/Mesh.hpp"

namespace keyshape::test {

/// A child process: the program args[0] with `args`, the variables `env` ("NAME=value") added to this process's
/// environment, stdout and stderr into the file `log`. Killed (SIGKILL) when destroyed still running.
class Child {
 public:
  Child(const std::vector<std::string>& args, const std::vector<std::string>& env, const std::string& log);
  ~Child();
  Child(const Child&) = delete;
  Child& operator=(const Child&) = delete;
  /// Its exit status (-N: killed by signal N) once it has ended, waiting up to `timeout`; nullopt while it runs.
  std::optional<int> Wait(std::chrono::milliseconds timeout);
  /// SIGKILL; whether it was still running.
  bool Kill();

 private:
  pid_t pid_ = 0;
  bool done_ = false;
  int status_ = 0;
};

/// A TCP port of the loopback interface that was free a moment ago.
int FreePort();

/// Runs the program args[0] with `args` (output discarded) and SIGKILLs it after `after`; returns whether it was
/// still running then.
bool SpawnAndKill(const std::vector<std::string>& args, std::chrono::milliseconds after);

/// The seed of a kill test's moments: KEYSHAPE_KILL_SEED when set (to rerun a failure), else a fresh one per run, so
/// that every run kills at other moments. Kill tests print it with SCOPED_TRACE.
unsigned KillSeed();

/// The seed of a seeded test: KEYSHAPE_TEST_SEED when set, else `fallback`, the seed its bounds were measured at. Its
/// bounds are 1.5 times the worst of seeds 1-5 (docs/development.md): rerun it with another seed to check them.
uint64_t TestSeed(uint64_t fallback);

/// The running test's own folder, TMPDIR/keyshape-tests/BUILD/SUITE.TEST (BUILD: a hash of the keyshape binary's
/// path): emptied on the first call in a test, kept for later calls in the same test.
std::filesystem::path TempDir();

/// ../shared/data/real/<name>; empty path when the real material is absent (a user's fresh clone).
std::filesystem::path RealData(const std::string& name);

/// Skips the test with a clear message when `path` (from RealData) is absent.
#define KS_SKIP_WITHOUT(path)                                                                          \
  if ((path).empty()) GTEST_SKIP() << "../shared/data/real is absent (fresh clone): real-data test skipped"

/// A small camera for synthetic frames.
CameraIntrinsics SmallCamera(int width = 64, int height = 48);

/// Deterministic colour (CV_8UC3) and 16-bit depth (CV_16UC1, some zeros) for frame `index`.
cv::Mat SyntheticColor(const CameraIntrinsics& camera, int index);
cv::Mat SyntheticDepthRaw(const CameraIntrinsics& camera, int index);

/// A smooth camera path: frame `index` of a circle around the origin, looking inward.
Eigen::Isometry3d SyntheticPose(int index);

/// Writes a TUM RGB-D folder: rgb/, depth/ (scale 5000), rgb.txt, depth.txt, groundtruth.txt at 100 Hz
/// covering the frames' 30 Hz stamps, and TUM3-style settings in camera.yaml. Returns the frame stamps.
std::vector<double> WriteTumSequence(const std::filesystem::path& folder, int frames,
                                     const CameraIntrinsics& camera = SmallCamera());

/// Writes a 7-Scenes sequence folder (depth in mm, pose files, camera-intrinsics.txt).
void WriteSevenScenesSequence(const std::filesystem::path& folder, int frames,
                              const CameraIntrinsics& camera = SmallCamera());

/// A closed UV sphere facing outward: `slices` around the z axis, `stacks` from pole to pole.
TriangleMesh UvSphere(const Eigen::Vector3d& centre, double radius, int slices, int stacks);

/// A closed prism standing on `base_centre` with its axis along +z: `sides` vertices around a circle of `radius`
/// (stretched by `stretch_x` along x) at angles (j + 0.5) / sides of a turn, so 4 sides make an axis-aligned box;
/// many sides make a cylinder. Outward-facing.
TriangleMesh ClosedPrism(const Eigen::Vector3d& base_centre, double radius, double height, int sides,
                         double stretch_x = 1);

/// The axis-aligned box [lo, hi]: 8 vertices (bit 0: x, bit 1: y, bit 2: z at hi), 12 outward-facing triangles.
TriangleMesh AxisBox(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi);

/// Writes `text` to `path`, creating folders.
void WriteText(const std::filesystem::path& path, const std::string& text);
/// Reads a whole text file.
std::string ReadText(const std::filesystem::path& path);

}  // namespace keyshape::test
