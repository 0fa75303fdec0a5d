// Fuses a scan at its poses.txt with keyshape's TSDF and prints the cost as JSON: integration ms per frame, mesh
// extraction ms, voxels, bytes per voxel. tools/bench/tsdf_vs_open3d.py runs it beside Open3D on the same frames.
//   bench_tsdf SCAN VOXEL_M TRUNCATION_M MAX_DEPTH_M [MESH.ply]
#include <malloc.h>

#include <chrono>
#include <cstdio>
#include <string>

#include "datasets/Scan.hpp"
#include "reconstruct/MarchingCubes.hpp"
#include "reconstruct/TsdfVolume.hpp"

int main(int argc, char** argv) {
  using namespace keyshape;
  if (argc < 5) {
    std::fprintf(stderr, "usage: bench_tsdf SCAN VOXEL_M TRUNCATION_M MAX_DEPTH_M [MESH.ply]\n");
    return 2;
  }
  mallopt(M_MMAP_THRESHOLD, 64 << 20);  // as the keyshape binary does (tools/main.cpp)
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  const ScanReader scan(argv[1]);
  reconstruct::TsdfConfig config;
  config.voxel_size_m = std::stof(argv[2]);
  config.truncation_m = std::stof(argv[3]);
  config.max_depth_m = std::stof(argv[4]);
  reconstruct::TsdfVolume volume(config);
  double integrate_s = 0;
  for (int i = 0; i < scan.size(); ++i) {
    RgbdFrame frame = scan.ReadFrame(i);  // decoding is not timed: Open3D's side reads its images untimed too
    const auto start = std::chrono::steady_clock::now();
    volume.Integrate(frame, scan.info().camera, scan.poses()[i]);
    integrate_s += std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  const auto start = std::chrono::steady_clock::now();
  const TriangleMesh mesh = reconstruct::ExtractMesh(volume);
  const double mesh_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  if (argc > 5) WriteMesh(argv[5], mesh);
  const reconstruct::IntegrationTimings& t = volume.timings();
  std::printf("{\"frames\": %d, \"integrate_ms_per_frame\": %.3f, \"prepare_ms_per_frame\": %.3f, "
              "\"allocate_ms_per_frame\": %.3f, \"fuse_ms_per_frame\": %.3f, \"mesh_ms\": %.3f, \"voxels\": %zu, "
              "\"bytes_per_voxel\": %.2f, \"triangles\": %zu}\n",
              scan.size(), 1e3 * integrate_s / scan.size(), 1e3 * t.prepare_s / t.frames, 1e3 * t.allocate_s / t.frames,
              1e3 * t.fuse_s / t.frames, 1e3 * mesh_s, volume.VoxelCount(), volume.BytesPerVoxel(),
              mesh.triangles.size());
}
