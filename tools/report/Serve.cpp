#include "tools/report/Serve.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <map>
#include <optional>
#include <stdexcept>

#include <nlohmann/json.hpp>

#include "datasets/AtomicFile.hpp"
#include "datasets/Dataset.hpp"
#include "datasets/Error.hpp"
#include "datasets/Image.hpp"
#include "datasets/Scan.hpp"
#include "tools/report/Figures.hpp"

namespace keyshape::report {
namespace fs = std::filesystem;

namespace {

struct Response {
  int status = 200;
  std::string type = "application/json", body;
};

Response Error(int status, const std::string& why) { return {status, "text/plain; charset=utf-8", why + "\n"}; }

std::map<std::string, std::string> Query(const std::string& target) {
  std::map<std::string, std::string> out;
  const size_t q = target.find('?');
  if (q == std::string::npos) return out;
  std::string rest = target.substr(q + 1);
  for (size_t start = 0; start <= rest.size();) {
    const size_t end = std::min(rest.find('&', start), rest.size());
    const std::string pair = rest.substr(start, end - start);
    const size_t eq = pair.find('=');
    if (eq != std::string::npos) out[pair.substr(0, eq)] = pair.substr(eq + 1);
    start = end + 1;
  }
  return out;
}

std::optional<int> Number(const std::map<std::string, std::string>& query, const std::string& key) {
  const auto it = query.find(key);
  if (it == query.end() || it->second.empty() || it->second.size() > 9) return std::nullopt;
  for (const char c : it->second)
    if (c < '0' || c > '9') return std::nullopt;
  return std::stoi(it->second);
}

class Viewer {
 public:
  Viewer(const ServeConfig& config)
      : info_(ReadDatasetInfo(config.dataset)),
        scans_(config.scans.empty() ? config.dataset.parent_path() / "scans" : config.scans),
        web_(WebRoot()) {}

  Response Handle(const std::string& target) const {
    const std::string path = target.substr(0, target.find('?'));
    const auto query = Query(target);
    if (path == "/" || path == "/index.html") return File(web_ / "index.html", "text/html; charset=utf-8");
    if (path == "/three/three.module.js" || path == "/three/three.core.js") {
      return File(web_ / "node_modules" / "three" / "build" / fs::path(path).filename(), "text/javascript");
    }
    const fs::path addons = web_ / "node_modules" / "three" / "examples" / "jsm";
    if (path == "/three/PLYLoader.js") return File(addons / "loaders" / "PLYLoader.js", "text/javascript");
    if (path == "/three/OrbitControls.js") return File(addons / "controls" / "OrbitControls.js", "text/javascript");
    if (path == "/api/dataset") return Dataset();
    const auto file = Number(query, "file");
    if (path.rfind("/api/", 0) == 0 && (!file || *file >= static_cast<int>(info_.files.size()))) {
      return Error(400, "file: a sample file's number in dataset.json (0 to " + std::to_string(info_.files.size() - 1) + ")");
    }
    if (path == "/api/sample") return Sample(*file, Number(query, "index").value_or(0));
    if (path == "/api/mesh") {
      const auto kind = query.count("kind") ? query.at("kind") : "";
      const fs::path scan = scans_ / info_.files[*file].scan;
      if (kind == "scene") return File(scan / "recon" / "scene.ply", "application/octet-stream");
      if (kind == "object") return File(scan / "label" / "object.ply", "application/octet-stream");
      return Error(400, "kind: scene or object");
    }
    if (path == "/api/frame") return Frame(*file, Number(query, "frame").value_or(0));
    return Error(404, "not found: " + path);
  }

 private:
  static Response File(const fs::path& path, const std::string& type) {
    if (!fs::is_regular_file(path)) return Error(404, "missing: " + path.filename().string());
    return {200, type, ReadFileBytes(path)};
  }

  Response Dataset() const {
    nlohmann::json files = nlohmann::json::array();
    for (const auto& f : info_.files) {
      const fs::path scan = scans_ / f.scan;
      files.push_back({{"path", f.path},
                       {"scan", f.scan},
                       {"instance", f.instance},
                       {"split", f.split},
                       {"samples", f.samples},
                       {"scene_mesh", fs::exists(scan / "recon" / "scene.ply")},
                       {"object_mesh", fs::exists(scan / "label" / "object.ply")}});
    }
    const nlohmann::json out = {{"dataset", info_.root.filename().string()},
                                {"category", info_.category},
                                {"keypoint_names", info_.keypoint_names},
                                {"resolution", info_.resolution},
                                {"extent_m", info_.extent_m},
                                {"samples", info_.samples},
                                {"files", files}};
    return {200, "application/json", out.dump()};
  }

  Response Sample(int file, int index) const {
    const DatasetFile& f = info_.files[file];
    SampleBlock block;
    try {
      block = ReadSampleFile(info_, f);
    } catch (const std::exception& error) {
      return Error(500, error.what());
    }
    if (index < 0 || index >= block.count) return Error(400, "index: 0 to " + std::to_string(block.count - 1));
    const int R = info_.resolution, K = static_cast<int>(info_.keypoint_names.size());
    const int64_t cells = info_.GridCount(), base = index * cells;
    nlohmann::json observed = nlohmann::json::array(), occupied = nlohmann::json::array();
    for (int64_t c = 0; c < cells; ++c) {
      const int i = static_cast<int>(c / (R * R)), j = static_cast<int>(c / R % R), k = static_cast<int>(c % R);
      if (block.partial[base + c] == 2) observed.push_back({i, j, k});
      if (block.occupancy[base + c] == 1) occupied.push_back({i, j, k});
    }
    nlohmann::json keypoints = nlohmann::json::array();
    for (int q = 0; q < K; ++q) {
      const float* p = &block.keypoints_grid[(int64_t(index) * K + q) * 3];
      keypoints.push_back({{"name", info_.keypoint_names[q]},
                           {"grid", {p[0], p[1], p[2]}},
                           {"valid", block.keypoints_valid[int64_t(index) * K + q] != 0}});
    }
    const nlohmann::json out = {{"file", file},           {"index", index},        {"scan", f.scan},
                                {"frame", block.frames[index]}, {"resolution", R}, {"voxel_m", info_.Voxel()},
                                {"observed", observed},   {"occupied", occupied},  {"keypoints", keypoints}};
    return {200, "application/json", out.dump()};
  }

  Response Frame(int file, int frame) const {
    try {
      const fs::path scan_path = scans_ / info_.files[file].scan;
      if (!fs::exists(scan_path / "scan.json")) return Error(404, "scan folder not found: " + scan_path.string());
      const ScanReader scan(scan_path);
      if (frame < 0 || frame >= scan.size()) return Error(400, "frame: 0 to " + std::to_string(scan.size() - 1));
      const RgbdFrame rgbd = scan.ReadFrame(frame);
      char name[32];
      std::snprintf(name, sizeof name, "%06d.png", frame);
      const fs::path mask_path = scan_path / "label" / "masks" / name;
      const cv::Mat mask = fs::exists(mask_path) ? ReadMaskImage(mask_path, frame) : cv::Mat();
      return {200, "image/png", EncodeColorPng(FrameTile(rgbd.color_bgr, mask, scan.info().camera, {}, 384))};
    } catch (const std::exception& error) {
      return Error(500, error.what());
    }
  }

  DatasetInfo info_;
  fs::path scans_, web_;
};

const char* StatusText(int status) {
  switch (status) {
    case 200: return "OK";
    case 400: return "Bad Request";
    case 404: return "Not Found";
    case 405: return "Method Not Allowed";
    default: return "Internal Server Error";
  }
}

void Answer(int client, const Viewer& viewer) {
  std::string request;
  char buffer[4096];
  while (request.find("\r\n\r\n") == std::string::npos && request.size() < 65536) {
    pollfd p{client, POLLIN, 0};
    if (poll(&p, 1, 2000) <= 0) return;
    const ssize_t n = recv(client, buffer, sizeof buffer, 0);
    if (n <= 0) return;
    request.append(buffer, static_cast<size_t>(n));
  }
  const size_t line_end = request.find("\r\n");
  const std::string line = request.substr(0, line_end);
  const size_t a = line.find(' '), b = line.rfind(' ');
  Response response;
  if (a == std::string::npos || b <= a) {
    response = Error(400, "bad request line");
  } else if (line.substr(0, a) != "GET") {
    response = Error(405, "GET only");
  } else {
    try {
      response = viewer.Handle(line.substr(a + 1, b - a - 1));
    } catch (const std::exception& error) {
      response = Error(500, error.what());
    }
  }
  std::string out = "HTTP/1.1 " + std::to_string(response.status) + " " + StatusText(response.status) +
                    "\r\nContent-Type: " + response.type + "\r\nContent-Length: " + std::to_string(response.body.size()) +
                    "\r\nCache-Control: no-store\r\nConnection: close\r\n\r\n" + response.body;
  for (size_t sent = 0; sent < out.size();) {
    const ssize_t n = send(client, out.data() + sent, out.size() - sent, MSG_NOSIGNAL);
    if (n <= 0) return;
    sent += static_cast<size_t>(n);
  }
}

}  // namespace

fs::path WebRoot() {
  std::vector<fs::path> candidates;
  if (const char* env = std::getenv("KEYSHAPE_WEB_DIR")) candidates.emplace_back(env);
  std::error_code error;
  const fs::path exe = fs::read_symlink("/proc/self/exe", error);
  if (!error) candidates.push_back(exe.parent_path().parent_path() / "share" / "keyshape" / "web");
  candidates.emplace_back(KEYSHAPE_WEB_DIR);
  for (const auto& c : candidates) {
    if (fs::exists(c / "index.html") && fs::exists(c / "node_modules" / "three" / "build" / "three.module.js")) return c;
  }
  throw InputError(candidates.back(), std::nullopt,
                   "the viewer's page or three.js is missing: npm vendors three.js at build time (tools/setup installs "
                   "npm; rebuild with the npm registry reachable)");
}

void Serve(const ServeConfig& config, const std::function<void(int)>& listening, const std::atomic<bool>* stop) {
  const Viewer viewer(config);
  const int server = socket(AF_INET, SOCK_STREAM, 0);
  if (server < 0) throw std::runtime_error("socket() failed");
  const int yes = 1;
  setsockopt(server, SOL_SOCKET, SO_REUSEADDR, &yes, sizeof yes);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<uint16_t>(config.port));
  if (inet_pton(AF_INET, config.address.c_str(), &address.sin_addr) != 1) {
    close(server);
    throw std::invalid_argument("not an IPv4 address: " + config.address);
  }
  if (bind(server, reinterpret_cast<sockaddr*>(&address), sizeof address) != 0 || listen(server, 16) != 0) {
    close(server);
    throw std::runtime_error("cannot listen on " + config.address + ":" + std::to_string(config.port) +
                             " (in use? pick another --serve port)");
  }
  socklen_t length = sizeof address;
  getsockname(server, reinterpret_cast<sockaddr*>(&address), &length);
  if (listening) listening(ntohs(address.sin_port));
  while (!stop || !stop->load()) {
    pollfd p{server, POLLIN, 0};
    if (poll(&p, 1, 200) <= 0) continue;
    const int client = accept(server, nullptr, nullptr);
    if (client < 0) continue;
    Answer(client, viewer);
    close(client);
  }
  close(server);
}

}  // namespace keyshape::report
