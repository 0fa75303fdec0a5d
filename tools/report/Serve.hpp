#pragma once
/// `keyshape inspect DS --serve PORT`: a small web viewer of a dataset and its scans. One thread, loopback by
/// default, GET only. The page (web/index.html) draws with three.js, vendored at build time by npm (no CDN).
///
///   /                          the page;  /three/...  three.js's build, its PLY loader and orbit controls
///   /api/dataset               dataset.json's summary and, per sample file, whether its scan folder was found
///   /api/sample?file=F&index=I a sample: occupied voxels of the partial and complete grids, keypoints, grid size
///   /api/mesh?file=F&kind=K    the scan's fused scene (K = scene) or label object mesh (K = object), as PLY
///   /api/frame?file=F&frame=N  the frame's colour with the label's mask outline and keypoints, as PNG
///
/// F is a sample file's position in dataset.json: names never reach the file system from a request.

#include <atomic>
#include <filesystem>
#include <functional>
#include <string>

namespace keyshape::report {

struct ServeConfig {
  std::filesystem::path dataset;
  std::filesystem::path scans;          ///< the scan folders; empty: DS/../scans
  int port = 8080;                      ///< 0: any free port
  std::string address = "127.0.0.1";    ///< loopback unless asked otherwise
};

/// The folder holding index.html and three.js: $KEYSHAPE_WEB_DIR, else share/keyshape/web beside the binary's
/// prefix, else the build tree's. Throws InputError when none holds three.js (npm did not run at build time).
std::filesystem::path WebRoot();

/// Serves until `stop` becomes true (checked every 200 ms) or forever. `listening(port)` is called once the socket
/// is bound. Throws std::runtime_error when the port cannot be bound.
void Serve(const ServeConfig& config, const std::function<void(int port)>& listening = {},
           const std::atomic<bool>* stop = nullptr);

}  // namespace keyshape::report
