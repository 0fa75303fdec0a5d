#include "tests/common/SurfaceDistance.hpp"

#include <cmath>

#include "tools/sim/Random.hpp"

namespace keyshape::test {

std::vector<Eigen::Vector3f> SampleSurface(const TriangleMesh& mesh, int count) {
  double area = 0;
  for (const auto& t : mesh.triangles) {
    area += 0.5 * (mesh.vertices[t[1]] - mesh.vertices[t[0]]).cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]).norm();
  }
  std::vector<Eigen::Vector3f> points;
  sim::Rng rng(1);
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f a = mesh.vertices[t[0]], b = mesh.vertices[t[1]], c = mesh.vertices[t[2]];
    const double expected = 0.5 * (b - a).cross(c - a).norm() / area * count;
    for (int k = 0; k < static_cast<int>(expected) + (rng.Uniform() < expected - std::floor(expected)); ++k) {
      float u = static_cast<float>(rng.Uniform()), v = static_cast<float>(rng.Uniform());
      if (u + v > 1) u = 1 - u, v = 1 - v;
      points.push_back(a + u * (b - a) + v * (c - a));
    }
  }
  return points;
}

double MeanSurfaceDistance(const TriangleMesh& from, const TriangleMesh& to, float cap_m) {
  const PointGrid surface(SampleSurface(to, 400000), cap_m);
  const std::vector<Eigen::Vector3f> samples = SampleSurface(from, 100000);
  double sum = 0;
  for (const auto& p : samples) sum += surface.Distance(p);
  return samples.empty() ? 0.0 : sum / static_cast<double>(samples.size());
}

}  // namespace keyshape::test
