#include "tests/common/Fixtures.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <signal.h>
#include <spawn.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <functional>
#include <random>
#include <set>
#include <sstream>
#include <thread>

#include <opencv2/imgcodecs.hpp>

extern char** environ;

namespace keyshape::test {

unsigned KillSeed() {
  if (const char* seed = std::getenv("KEYSHAPE_KILL_SEED")) return static_cast<unsigned>(std::stoul(seed));
  return std::random_device{}();
}

uint64_t TestSeed(uint64_t fallback) {
  const char* seed = std::getenv("KEYSHAPE_TEST_SEED");
  return seed ? std::stoull(seed) : fallback;
}

Child::Child(const std::vector<std::string>& args, const std::vector<std::string>& env, const std::string& log) {
  std::vector<std::string> copy = args;
  std::vector<char*> argv;
  for (auto& a : copy) argv.push_back(a.data());
  argv.push_back(nullptr);
  std::vector<std::string> variables = env;  // ours first: the first of a name wins
  for (char** e = environ; *e != nullptr; ++e) variables.emplace_back(*e);
  std::vector<char*> envp;
  for (auto& v : variables) envp.push_back(v.data());
  envp.push_back(nullptr);
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 1, log.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  posix_spawn_file_actions_adddup2(&actions, 1, 2);
  EXPECT_EQ(posix_spawn(&pid_, argv[0], &actions, nullptr, argv.data(), envp.data()), 0);
  posix_spawn_file_actions_destroy(&actions);
}

Child::~Child() {
  if (!done_) {
    Kill();
    Wait(std::chrono::seconds(10));
  }
}

bool Child::Kill() { return !done_ && kill(pid_, SIGKILL) == 0; }

std::optional<int> Child::Wait(std::chrono::milliseconds timeout) {
  const auto until = std::chrono::steady_clock::now() + timeout;
  while (!done_) {
    int status = 0;
    const pid_t got = waitpid(pid_, &status, WNOHANG);
    if (got == pid_) {
      done_ = true;
      status_ = WIFEXITED(status) ? WEXITSTATUS(status) : -WTERMSIG(status);
    } else if (got < 0 || std::chrono::steady_clock::now() >= until) {
      return std::nullopt;
    } else {
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
  }
  return status_;
}

bool SpawnAndKill(const std::vector<std::string>& args, std::chrono::milliseconds after) {
  Child child(args, {}, "/dev/null");
  std::this_thread::sleep_for(after);
  const bool running = child.Kill();
  child.Wait(std::chrono::seconds(60));
  return running;
}

int FreePort() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  address.sin_port = 0;
  socklen_t size = sizeof address;
  EXPECT_EQ(bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
  EXPECT_EQ(getsockname(fd, reinterpret_cast<sockaddr*>(&address), &size), 0);
  close(fd);
  return ntohs(address.sin_port);
}

namespace fs = std::filesystem;

fs::path TempDir() {
  const auto* info = ::testing::UnitTest::GetInstance()->current_test_info();
  std::string name = std::string(info->test_suite_name()) + "." + info->name();
  for (char& c : name) {
    if (c == '/') c = '_';
  }
  // One folder per build (its keyshape binary's path): two builds' suites run at once (a developer's and
  // fresh-check's) do not clear each other's folders.
  char build[32];
  std::snprintf(build, sizeof build, "%016zx", std::hash<std::string>{}(KEYSHAPE_BINARY));
  const fs::path dir = fs::temp_directory_path() / "keyshape-tests" / build / name;
  static std::set<std::string> cleaned;  // each test starts from an empty folder, once
  if (cleaned.insert(name).second) fs::remove_all(dir);
  fs::create_directories(dir);
  return dir;
}

fs::path RealData(const std::string& name) {
  const fs::path path = fs::path(KEYSHAPE_SHARED_DATA) / "real" / name;
  return fs::exists(path) ? path : fs::path();
}

CameraIntrinsics SmallCamera(int width, int height) {
  CameraIntrinsics camera;
  camera.width = width;
  camera.height = height;
  camera.fx_px = camera.fy_px = 0.8 * width;
  camera.cx_px = (width - 1) / 2.0;
  camera.cy_px = (height - 1) / 2.0;
  return camera;
}

cv::Mat SyntheticColor(const CameraIntrinsics& camera, int index) {
  cv::Mat color(camera.height, camera.width, CV_8UC3);
  cv::RNG rng(1000 + index);
  rng.fill(color, cv::RNG::UNIFORM, 0, 256);
  return color;
}

cv::Mat SyntheticDepthRaw(const CameraIntrinsics& camera, int index) {
  cv::Mat depth(camera.height, camera.width, CV_16UC1);
  cv::RNG rng(2000 + index);
  rng.fill(depth, cv::RNG::UNIFORM, 2000, 20000);  // 0.4 m to 4 m at 5000 per metre
  for (int v = 0; v < depth.rows; v += 7) depth.at<uint16_t>(v, v % depth.cols) = 0;  // holes
  return depth;
}

Eigen::Isometry3d SyntheticPose(int index) {
  const double angle = 0.05 * index;
  Eigen::Isometry3d pose = Eigen::Isometry3d::Identity();
  pose.translation() = Eigen::Vector3d(std::cos(angle), std::sin(angle), 0.5);
  pose.linear() = (Eigen::AngleAxisd(angle + M_PI / 2, Eigen::Vector3d::UnitZ()) *
                   Eigen::AngleAxisd(-M_PI / 2 - 0.3, Eigen::Vector3d::UnitX()))
                      .toRotationMatrix();
  return pose;
}

void WriteText(const fs::path& path, const std::string& text) {
  fs::create_directories(path.parent_path());
  std::ofstream(path, std::ios::binary) << text;
}

std::string ReadText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

namespace {
std::string TumPoseLine(double stamp, const Eigen::Isometry3d& pose) {
  const Eigen::Quaterniond q(pose.linear());
  const Eigen::Vector3d t = pose.translation();
  char line[256];
  std::snprintf(line, sizeof(line), "%.4f %.6f %.6f %.6f %.9f %.9f %.9f %.9f\n", stamp, t.x(), t.y(), t.z(), q.x(),
                q.y(), q.z(), q.w());
  return line;
}
}  // namespace

std::vector<double> WriteTumSequence(const fs::path& folder, int frames, const CameraIntrinsics& camera) {
  fs::create_directories(folder / "rgb");
  fs::create_directories(folder / "depth");
  std::string rgb = "# color images\n# timestamp filename\n", depth = "# depth maps\n# timestamp filename\n";
  std::vector<double> stamps;
  for (int i = 0; i < frames; ++i) {
    const double stamp = 1305031102.0 + i / 30.0;
    stamps.push_back(stamp);
    char name[64];
    std::snprintf(name, sizeof(name), "%.6f.png", stamp);
    cv::imwrite((folder / "rgb" / name).string(), SyntheticColor(camera, i));
    // Depth stamped 5 ms after colour, as on a real Kinect: association must still pair them.
    char depth_name[64];
    std::snprintf(depth_name, sizeof(depth_name), "%.6f.png", stamp + 0.005);
    cv::imwrite((folder / "depth" / depth_name).string(), SyntheticDepthRaw(camera, i));
    rgb += std::to_string(stamp) + " rgb/" + name + "\n";
    char depth_line[128];
    std::snprintf(depth_line, sizeof(depth_line), "%.6f depth/%s\n", stamp + 0.005, depth_name);
    depth += depth_line;
  }
  // Ground truth at 100 Hz; the pose at a frame's depth stamp equals SyntheticPose(frame).
  std::string truth = "# ground truth trajectory\n# timestamp tx ty tz qx qy qz qw\n";
  for (int i = 0; i < frames; ++i) {
    for (int k = -1; k <= 1; ++k) {
      const double stamp = stamps[i] + 0.005 + k * 0.01;
      truth += TumPoseLine(stamp, k == 0 ? SyntheticPose(i) : SyntheticPose(i + 1000));
    }
  }
  WriteText(folder / "rgb.txt", rgb);
  WriteText(folder / "depth.txt", depth);
  WriteText(folder / "groundtruth.txt", truth);
  char settings[256];
  std::snprintf(settings, sizeof(settings), "%%YAML:1.0\nCamera.fx: %.3f\nCamera.fy: %.3f\nCamera.cx: %.3f\nCamera.cy: %.3f\n"
                "DepthMapFactor: 5000.0\n", camera.fx_px, camera.fy_px, camera.cx_px, camera.cy_px);
  WriteText(folder / "camera.yaml", settings);
  return stamps;
}

void WriteSevenScenesSequence(const fs::path& folder, int frames, const CameraIntrinsics& camera) {
  fs::create_directories(folder);
  for (int i = 0; i < frames; ++i) {
    char stem[32];
    std::snprintf(stem, sizeof(stem), "frame-%06d", i);
    cv::imwrite((folder / (std::string(stem) + ".color.png")).string(), SyntheticColor(camera, i));
    cv::Mat depth_mm = SyntheticDepthRaw(camera, i) / 5;  // 5000 per metre -> mm
    cv::imwrite((folder / (std::string(stem) + ".depth.png")).string(), depth_mm);
    std::ostringstream pose;
    pose.precision(17);
    const Eigen::Matrix4d m = SyntheticPose(i).matrix();
    for (int r = 0; r < 4; ++r) pose << m(r, 0) << "\t" << m(r, 1) << "\t" << m(r, 2) << "\t" << m(r, 3) << "\n";
    WriteText(folder / (std::string(stem) + ".pose.txt"), pose.str());
  }
  std::ostringstream k;
  k.precision(17);
  k << camera.fx_px << " 0 " << camera.cx_px << "\n0 " << camera.fy_px << " " << camera.cy_px << "\n0 0 1\n";
  WriteText(folder / "camera-intrinsics.txt", k.str());
}

TriangleMesh ClosedPrism(const Eigen::Vector3d& base_centre, double radius, double height, int sides, double stretch_x) {
  TriangleMesh mesh;
  for (const double z : {0.0, height}) {
    for (int j = 0; j < sides; ++j) {
      const double a = 2 * M_PI * (j + 0.5) / sides;
      mesh.vertices.push_back(
          (base_centre + Eigen::Vector3d(stretch_x * radius * std::cos(a), radius * std::sin(a), z)).cast<float>());
    }
  }
  mesh.vertices.push_back(base_centre.cast<float>());
  mesh.vertices.push_back((base_centre + Eigen::Vector3d(0, 0, height)).cast<float>());
  const int bottom = 2 * sides, top = bottom + 1;
  for (int j = 0; j < sides; ++j) {
    const int k = (j + 1) % sides;
    mesh.triangles.emplace_back(j, k, sides + k);
    mesh.triangles.emplace_back(j, sides + k, sides + j);
    mesh.triangles.emplace_back(bottom, k, j);
    mesh.triangles.emplace_back(top, sides + j, sides + k);
  }
  return mesh;
}

TriangleMesh AxisBox(const Eigen::Vector3f& lo, const Eigen::Vector3f& hi) {
  TriangleMesh mesh;
  for (int i = 0; i < 8; ++i) {
    mesh.vertices.emplace_back(i & 1 ? hi.x() : lo.x(), i & 2 ? hi.y() : lo.y(), i & 4 ? hi.z() : lo.z());
  }
  const int faces[12][3] = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
                            {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  for (const auto& f : faces) mesh.triangles.emplace_back(f[0], f[1], f[2]);
  return mesh;
}

TriangleMesh UvSphere(const Eigen::Vector3d& centre, double radius, int slices, int stacks) {
  TriangleMesh sphere;
  sphere.vertices.push_back((centre + Eigen::Vector3d(0, 0, radius)).cast<float>());
  for (int i = 1; i < stacks; ++i) {
    const double polar = M_PI * i / stacks;
    for (int j = 0; j < slices; ++j) {
      const double azimuth = 2 * M_PI * j / slices;
      sphere.vertices.push_back((centre + radius * Eigen::Vector3d(std::sin(polar) * std::cos(azimuth),
                                                                   std::sin(polar) * std::sin(azimuth), std::cos(polar)))
                                    .cast<float>());
    }
  }
  const int south = static_cast<int>(sphere.vertices.size());
  sphere.vertices.push_back((centre - Eigen::Vector3d(0, 0, radius)).cast<float>());
  auto ring = [slices](int i, int j) { return 1 + (i - 1) * slices + (j % slices); };
  for (int j = 0; j < slices; ++j) {
    sphere.triangles.emplace_back(0, ring(1, j), ring(1, j + 1));
    sphere.triangles.emplace_back(south, ring(stacks - 1, j + 1), ring(stacks - 1, j));
    for (int i = 1; i + 1 < stacks; ++i) {
      sphere.triangles.emplace_back(ring(i, j), ring(i + 1, j), ring(i + 1, j + 1));
      sphere.triangles.emplace_back(ring(i, j), ring(i + 1, j + 1), ring(i, j + 1));
    }
  }
  return sphere;
}

}  // namespace keyshape::test
