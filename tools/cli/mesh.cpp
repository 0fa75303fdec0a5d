// `keyshape mesh info`: flags -> ReadMesh (+ WeldVertices) -> ComputeMeshStats -> text or JSON.
#include <cstdio>
#include <iostream>
#include <memory>

#include <nlohmann/json.hpp>

#include "datasets/Mesh.hpp"
#include "tools/cli/Cli.hpp"

namespace keyshape::cli {
namespace {

struct MeshInfoFlags {
  std::string path;
  double scale = 1.0;
  double weld_m = 0;
  bool json = false;
};

void RunMeshInfo(const MeshInfoFlags& flags) {
  TriangleMesh mesh = ReadMesh(flags.path, {.scale = flags.scale});
  if (flags.weld_m > 0) mesh = WeldVertices(mesh, static_cast<float>(flags.weld_m));
  const MeshStats stats = ComputeMeshStats(mesh);
  const Eigen::Vector3f size = mesh.Bounds().sizes(), low = mesh.Bounds().min();
  if (flags.json) {
    const nlohmann::json json = {{"vertices", mesh.vertices.size()},      {"triangles", mesh.triangles.size()},
                                 {"size_m", {size.x(), size.y(), size.z()}}, {"min_m", {low.x(), low.y(), low.z()}},
                                 {"boundary_edges", stats.boundary_edges},  {"non_manifold_edges", stats.non_manifold_edges},
                                 {"misoriented_edges", stats.misoriented_edges},
                                 {"components", stats.components},          {"closed", stats.Closed()},
                                 {"signed_volume_m3", stats.signed_volume_m3}, {"has_colors", !mesh.vertex_colors.empty()}};
    std::cout << json.dump(2) << "\n";
    return;
  }
  std::printf("vertices      %zu\ntriangles     %zu\n", mesh.vertices.size(), mesh.triangles.size());
  std::printf("size          %.4f x %.4f x %.4f m (min corner %.4f %.4f %.4f)\n", size.x(), size.y(), size.z(), low.x(),
              low.y(), low.z());
  std::printf("components    %d\nboundary      %d edges\nnon-manifold  %d edges\nmisoriented   %d edges\n",
              stats.components, stats.boundary_edges, stats.non_manifold_edges, stats.misoriented_edges);
  std::printf("closed        %s\nvolume        %.3f cm^3 (signed%s)\n", stats.Closed() ? "yes" : "no",
              stats.signed_volume_m3 * 1e6, stats.signed_volume_m3 < 0 ? ": triangles face inward" : "");
}

}  // namespace

void AddMeshCommands(CLI::App& app) {
  CLI::App* mesh = app.add_subcommand("mesh", "Inspect mesh files");
  mesh->require_subcommand(1);
  auto flags = std::make_shared<MeshInfoFlags>();
  CLI::App* info = mesh->add_subcommand("info", "Size, topology (closed? components) and volume of a mesh file");
  info->add_option("MESH", flags->path, "PLY, OBJ, STL or any mesh assimp reads")->required();
  info->add_option("--scale", flags->scale, "Multiply positions (0.01 for a mesh in centimetres)")->check(kPositive);
  info->add_option("--weld", flags->weld_m, "Merge vertices closer than this (metres, after --scale) first")
      ->check(kPositive);
  info->add_flag("--json", flags->json, "Print JSON instead of text");
  info->callback([flags] { RunMeshInfo(*flags); });
}

}  // namespace keyshape::cli
