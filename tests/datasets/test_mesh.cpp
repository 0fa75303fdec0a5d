#include <gtest/gtest.h>

#include <cmath>

#include <opencv2/imgcodecs.hpp>

#include "datasets/Error.hpp"
#include "datasets/Mesh.hpp"
#include "tests/common/Fixtures.hpp"

namespace keyshape {
namespace {

/// Closed axis-aligned box centred at the origin with distinct vertex colours, 12 outward-facing triangles.
TriangleMesh Box(const Eigen::Vector3f& size) {
  TriangleMesh mesh = test::AxisBox(-0.5f * size, 0.5f * size);
  for (int i = 0; i < 8; ++i) {
    mesh.vertex_colors.push_back({static_cast<uint8_t>(30 * i), 200, static_cast<uint8_t>(255 - 20 * i)});
  }
  return mesh;
}

double SignedVolume(const TriangleMesh& mesh) { return ComputeMeshStats(mesh).signed_volume_m3; }

/// The same box with every triangle on its own three vertices, as a mesh split at texture seams.
TriangleMesh Unwelded(const TriangleMesh& mesh) {
  TriangleMesh split;
  for (const auto& t : mesh.triangles) {
    const int base = static_cast<int>(split.vertices.size());
    for (int k = 0; k < 3; ++k) split.vertices.push_back(mesh.vertices[t[k]]);
    split.triangles.emplace_back(base, base + 1, base + 2);
  }
  return split;
}

class MeshFormats : public ::testing::TestWithParam<std::string> {};

TEST_P(MeshFormats, WriteReadKeepsGeometryAndOrientation) {
  const auto dir = test::TempDir();
  const TriangleMesh box = Box({0.1f, 0.2f, 0.3f});
  EXPECT_NEAR(SignedVolume(box), 0.006, 1e-9);
  const auto path = dir / ("box" + GetParam());
  WriteMesh(path, box);
  const TriangleMesh read = ReadMesh(path);
  EXPECT_EQ(read.triangles.size(), 12u);
  EXPECT_NEAR(SignedVolume(read), 0.006, 1e-7);
  EXPECT_TRUE(read.Bounds().isApprox(box.Bounds()));
  if (GetParam() == ".ply") {
    ASSERT_EQ(read.vertices, box.vertices);  // binary PLY keeps vertex order and values exactly
    EXPECT_EQ(read.triangles, box.triangles);
    EXPECT_EQ(read.vertex_colors, box.vertex_colors);
  }
  EXPECT_FALSE(std::filesystem::exists(dir / (".box" + GetParam() + ".tmp")));
}

INSTANTIATE_TEST_SUITE_P(Extensions, MeshFormats, ::testing::Values(".ply", ".obj", ".stl"));

TEST(Mesh, ScaleOptionConvertsUnits) {
  const auto dir = test::TempDir();
  WriteMesh(dir / "box_cm.obj", Box({10.f, 20.f, 30.f}));
  const TriangleMesh metres = ReadMesh(dir / "box_cm.obj", {.scale = 0.01});
  EXPECT_TRUE(metres.Bounds().sizes().isApprox(Eigen::Vector3f(0.1f, 0.2f, 0.3f), 1e-6f));
  EXPECT_THROW(ReadMesh(dir / "box_cm.obj", {.scale = -1.0}), std::invalid_argument);
}

TEST(Mesh, ReadsTheRealYcbMugInCentimetres) {
  const auto folder = test::RealData("mesh_ycb_025_mug");
  KS_SKIP_WITHOUT(folder);
  const TriangleMesh mug = ReadMesh(folder / "textured.obj", {.scale = 0.01});
  EXPECT_EQ(mug.triangles.size(), 15443u);  // SOURCE.md: tris=15443
  const Eigen::Vector3f size = mug.Bounds().sizes();
  // SOURCE.md: bbox 11.7 x 9.2 x 8.1 cm, in some axis order.
  std::vector<float> sorted{size.x(), size.y(), size.z()};
  std::sort(sorted.begin(), sorted.end());
  EXPECT_NEAR(sorted[0], 0.081f, 0.001f);
  EXPECT_NEAR(sorted[1], 0.092f, 0.001f);
  EXPECT_NEAR(sorted[2], 0.117f, 0.001f);
}

TEST(Mesh, ReadsTheDirtyMeshWithoutComplaint) {
  const auto folder = test::RealData("mesh_mug_6dofgraspnet");
  KS_SKIP_WITHOUT(folder);
  EXPECT_EQ(ReadMesh(folder / "mug.obj").triangles.size(), 4488u);
}

// keyshape reads PLY itself (assimp 5.2 misreads some valid binary files): ASCII with float colours and a quad as
// Open3D and MeshLab write them, big-endian binary with extra properties and elements, and a large binary round trip.
TEST(Mesh, ReadsPlyVariantsItselfAsOtherToolsWriteThem) {
  const auto dir = test::TempDir();
  test::WriteText(dir / "ascii.ply", "ply\r\nformat ascii 1.0\ncomment made by hand\nelement vertex 4\nproperty double x\n"
                                     "property double y\nproperty double z\nproperty float red\nproperty float green\n"
                                     "property float blue\nelement face 1\nproperty list uchar uint vertex_index\n"
                                     "end_header\n0 0 0 1 0 0\n1 0 0 0 1 0\n1 1 0 0 0 1\n0 1 0 0.5 0.5 0.5\n4 0 1 2 3\n");
  const TriangleMesh quad = ReadMesh(dir / "ascii.ply");
  ASSERT_EQ(quad.vertices.size(), 4u);
  EXPECT_EQ(quad.triangles, (std::vector<Eigen::Vector3i>{{0, 1, 2}, {0, 2, 3}}));
  EXPECT_EQ(quad.vertex_colors[0], (std::array<uint8_t, 3>{255, 0, 0}));
  EXPECT_EQ(quad.vertex_colors[3], (std::array<uint8_t, 3>{128, 128, 128}));

  std::string big = "ply\nformat binary_big_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                    "property float z\nproperty uchar quality\nelement face 1\nproperty list uchar int vertex_indices\n"
                    "property int flags\nelement edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n";
  auto put = [&](const void* value, int size) {
    const char* bytes = static_cast<const char*>(value);
    for (int k = size - 1; k >= 0; --k) big.push_back(bytes[k]);
  };
  const float xyz[3][3] = {{0, 0, 0}, {2, 0, 0}, {0, 3, 0}};
  for (const auto& v : xyz) {
    for (const float c : v) put(&c, 4);
    big.push_back('\x07');
  }
  big.push_back('\x03');
  for (const int32_t i : {0, 1, 2, -1, 0, 1}) put(&i, 4);
  test::WriteText(dir / "big.ply", big);
  const TriangleMesh triangle = ReadMesh(dir / "big.ply", {.scale = 0.5});
  ASSERT_EQ(triangle.triangles.size(), 1u);
  EXPECT_EQ(triangle.vertices[2], Eigen::Vector3f(0, 1.5f, 0));

  TriangleMesh large;
  for (int i = 0; i < 300000; ++i) {
    large.vertices.emplace_back(std::sin(i * 0.37f), std::cos(i * 0.11f), 1e-3f * static_cast<float>(i % 977));
    large.vertex_colors.push_back({static_cast<uint8_t>(i), static_cast<uint8_t>(i >> 8), 10});
  }
  for (int i = 0; i + 2 < 300000; ++i) large.triangles.emplace_back(i, (i * 7 + 1) % 300000, (i * 13 + 2) % 300000);
  WriteMesh(dir / "large.ply", large);
  const TriangleMesh read = ReadMesh(dir / "large.ply");
  EXPECT_EQ(read.vertices, large.vertices);
  EXPECT_EQ(read.triangles, large.triangles);
  EXPECT_EQ(read.vertex_colors, large.vertex_colors);
}

TEST(Mesh, BadFilesThrowInputErrorNamingTheFile) {
  const auto dir = test::TempDir();
  test::WriteText(dir / "notes.obj", "this is not a mesh\n");
  test::WriteText(dir / "points.ply", "ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\n"
                                      "property float z\nend_header\n0 0 0\n1 1 1\n");
  test::WriteText(dir / "garbage.stl", std::string(40, '\x7f'));
  const std::string header = "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                             "property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
  test::WriteText(dir / "truncated.ply", header + std::string(20, '\0'));
  test::WriteText(dir / "bad_index.ply", "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n"
                                         "property float z\nelement face 1\nproperty list uchar int vertex_indices\n"
                                         "end_header\n0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n");
  for (const char* name : {"notes.obj", "points.ply", "garbage.stl", "missing.ply", "truncated.ply", "bad_index.ply"}) {
    try {
      ReadMesh(dir / name);
      ADD_FAILURE() << name << " was read as a mesh";
    } catch (const InputError& error) {
      EXPECT_NE(std::string(error.what()).find(name), std::string::npos) << error.what();
    }
  }
}

TEST(Mesh, ValidateRejectsBadIndicesAndAttributes) {
  TriangleMesh mesh = Box({1, 1, 1});
  EXPECT_NO_THROW(mesh.Validate());
  mesh.triangles[3][1] = 8;
  EXPECT_THROW(mesh.Validate(), std::invalid_argument);
  mesh = Box({1, 1, 1});
  mesh.triangles[0][0] = -1;
  EXPECT_THROW(mesh.Validate(), std::invalid_argument);
  mesh = Box({1, 1, 1});
  mesh.vertex_colors.pop_back();
  EXPECT_THROW(mesh.Validate(), std::invalid_argument);
  mesh = Box({1, 1, 1});
  mesh.vertices[2].x() = NAN;
  EXPECT_THROW(mesh.Validate(), std::invalid_argument);
  mesh = Box({1, 1, 1});
  mesh.vertex_normals.resize(3);
  EXPECT_THROW(mesh.Validate(), std::invalid_argument);
}

TEST(Mesh, StatsOfClosedOpenAndNonManifoldBoxes) {
  TriangleMesh box = Box({1, 1, 1});
  MeshStats stats = ComputeMeshStats(box);
  EXPECT_TRUE(stats.Closed());
  EXPECT_EQ(stats.components, 1);
  EXPECT_NEAR(stats.signed_volume_m3, 1.0, 1e-6);
  box.triangles.pop_back();
  stats = ComputeMeshStats(box);
  EXPECT_EQ(stats.boundary_edges, 3);
  EXPECT_FALSE(stats.Closed());
  box = Box({1, 1, 1});
  box.triangles.push_back(box.triangles.front());  // a duplicated face, as in the dirty graspnet mug
  EXPECT_EQ(ComputeMeshStats(box).non_manifold_edges, 3);
  TriangleMesh two = Box({1, 1, 1});
  TriangleMesh other = Box({1, 1, 1});
  other.Transform(Eigen::Isometry3f(Eigen::Translation3f(5, 0, 0)));
  for (auto t : other.triangles) two.triangles.push_back(t + Eigen::Vector3i::Constant(8));
  two.vertices.insert(two.vertices.end(), other.vertices.begin(), other.vertices.end());
  two.vertex_colors.clear();
  EXPECT_EQ(ComputeMeshStats(two).components, 2);
}

TEST(Mesh, WeldingClosesASeamSplitMesh) {
  const TriangleMesh split = Unwelded(Box({0.1f, 0.1f, 0.1f}));
  EXPECT_EQ(ComputeMeshStats(split).boundary_edges, 36);
  EXPECT_EQ(ComputeMeshStats(split).components, 12);
  const TriangleMesh welded = WeldVertices(split, 1e-5f);
  EXPECT_EQ(welded.vertices.size(), 8u);
  EXPECT_TRUE(ComputeMeshStats(welded).Closed());
  EXPECT_NEAR(ComputeMeshStats(welded).signed_volume_m3, 0.001, 1e-9);
  EXPECT_THROW(WeldVertices(split, 0.f), std::invalid_argument);
}

TEST(Mesh, MisorientedTrianglesAreCounted) {
  TriangleMesh tetra;
  tetra.vertices = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
  tetra.triangles = {{0, 2, 1}, {0, 1, 3}, {0, 3, 2}, {1, 2, 3}};
  EXPECT_TRUE(ComputeMeshStats(tetra).ClosedOutward());
  std::swap(tetra.triangles[3][0], tetra.triangles[3][1]);  // one face wound the other way
  const MeshStats stats = ComputeMeshStats(tetra);
  EXPECT_TRUE(stats.Closed());
  EXPECT_EQ(stats.misoriented_edges, 3);
  EXPECT_FALSE(stats.ClosedOutward());
}

TEST(Mesh, ReadsObjTexturesAndBakesThemIntoColours) {
  const auto dir = test::TempDir();
  cv::Mat texture(4, 4, CV_8UC3, cv::Scalar(0, 0, 255));       // red ...
  texture(cv::Rect(0, 2, 4, 2)).setTo(cv::Scalar(255, 0, 0));  // ... over blue (v = 0 is the image's bottom row)
  cv::imwrite((dir / "tex.png").string(), texture);
  test::WriteText(dir / "quad.mtl", "newmtl m\nKd 1 1 1\nmap_Kd tex.png\n");
  test::WriteText(dir / "quad.obj", "mtllib quad.mtl\nusemtl m\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\n"
                                    "vt 0.5 0.125\nvt 0.5 0.125\nvt 0.5 0.875\nvt 0.5 0.875\n"
                                    "f 1/1 2/2 3/3\nf 1/1 3/3 4/4\n");
  const TriangleMesh mesh = ReadMesh(dir / "quad.obj");
  ASSERT_EQ(mesh.texture.size(), cv::Size(4, 4));
  ASSERT_EQ(mesh.texcoords.size(), mesh.vertices.size());
  const TriangleMesh baked = BakeTextureColors(mesh);
  for (size_t i = 0; i < baked.vertices.size(); ++i) {
    const bool top = baked.vertices[i].y() > 0.5f;  // v = 0.875 samples the red rows
    EXPECT_EQ(baked.vertex_colors[i], (top ? std::array<uint8_t, 3>{255, 0, 0} : std::array<uint8_t, 3>{0, 0, 255}));
  }
  test::WriteText(dir / "quad.mtl", "newmtl m\nmap_Kd missing.png\n");  // a missing texture: the mesh still reads
  EXPECT_TRUE(ReadMesh(dir / "quad.obj").texture.empty());
}

TEST(Mesh, WriteRejectsUnknownExtension) {
  const auto dir = test::TempDir();
  EXPECT_THROW(WriteMesh(dir / "box.xyz", Box({1, 1, 1})), InputError);
  EXPECT_FALSE(std::filesystem::exists(dir / "box.xyz"));
}

}  // namespace
}  // namespace keyshape
