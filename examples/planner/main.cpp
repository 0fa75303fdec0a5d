// perceive_object MODEL SCAN FRAME OUT: what a planner does with keyshape's inference library. One RGBD frame of a
// never-seen object -> completed mesh for collision checks, keypoints for the target pose, the planner bundle.
#include <cstdio>
#include <exception>
#include <string>

#include "infer/Bundle.hpp"
#include "infer/Perceive.hpp"

int main(int argc, char** argv) {
  if (argc != 5) {
    std::fprintf(stderr, "usage: perceive_object MODEL SCAN FRAME OUT\n");
    return 2;
  }
  try {
    const keyshape::infer::Perceiver perceiver(argv[1]);
    // No mask: the object on the table nearest the optical axis is segmented automatically. A planner with its own
    // frames calls perceiver.Perceive(depth_m, mask, camera, T_world_camera).
    const keyshape::infer::Perception p = keyshape::infer::PerceiveScanFrame(perceiver, argv[2], std::stoi(argv[3]));
    for (const auto& k : p.keypoints) {
      std::printf("%s %.4f %.4f %.4f (valid %.2f)\n", k.name.c_str(), k.world.x(), k.world.y(), k.world.z(),
                  k.valid_probability);
    }
    std::printf("mesh %zu triangles, %zu occupied voxels, %.1f ms\n", p.mesh_world.triangles.size(),
                p.occupied_world.size(), p.timings.total_ms);
    keyshape::infer::WriteBundle(argv[4], p, perceiver.info(), std::string(argv[2]) + " frame " + argv[3]);
    // The planner's side of the bundle: read back, checked, in the world frame.
    const keyshape::infer::Bundle bundle = keyshape::infer::ReadBundle(argv[4]);
    std::printf("bundle %s: %s, %zu triangles, %zu points, %zu keypoints, SDFormat model %s\n", argv[4],
                bundle.category.c_str(), bundle.mesh_world.triangles.size(), bundle.points_world.size(),
                bundle.keypoints.size(), bundle.Sdf().c_str());
  } catch (const std::exception& error) {
    std::fprintf(stderr, "perceive_object: %s\n", error.what());
    return 1;
  }
  return 0;
}
