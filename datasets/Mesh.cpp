#include "datasets/Mesh.hpp"

#include <algorithm>
#include <bit>
#include <map>
#include <numeric>
#include <cmath>
#include <memory>
#include <string>

#include <assimp/Exporter.hpp>
#include <assimp/Importer.hpp>
#include <assimp/postprocess.h>
#include <assimp/scene.h>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"
#include "datasets/Image.hpp"
#include "datasets/internal/PlyRead.hpp"

namespace keyshape {
namespace {

std::string LowerExtension(const std::filesystem::path& path) {
  std::string extension = path.extension().string();
  std::transform(extension.begin(), extension.end(), extension.begin(), [](unsigned char c) { return std::tolower(c); });
  return extension;
}

void AppendMesh(const aiMesh& in, const aiMatrix4x4& transform, double scale, TriangleMesh& out) {
  const int base = static_cast<int>(out.vertices.size());
  const aiMatrix3x3 rotation(transform);
  for (unsigned i = 0; i < in.mNumVertices; ++i) {
    const aiVector3D p = transform * in.mVertices[i];
    out.vertices.emplace_back(Eigen::Vector3d(p.x, p.y, p.z).cast<float>() * static_cast<float>(scale));
    if (in.HasNormals()) {
      aiVector3D n = rotation * in.mNormals[i];
      n.NormalizeSafe();
      out.vertex_normals.emplace_back(n.x, n.y, n.z);
    }
    if (in.HasTextureCoords(0)) out.texcoords.emplace_back(in.mTextureCoords[0][i].x, in.mTextureCoords[0][i].y);
    if (in.HasVertexColors(0)) {
      const aiColor4D& c = in.mColors[0][i];
      auto byte = [](float v) { return static_cast<uint8_t>(std::clamp(std::lround(v * 255.f), 0l, 255l)); };
      out.vertex_colors.push_back({byte(c.r), byte(c.g), byte(c.b)});
    }
  }
  for (unsigned f = 0; f < in.mNumFaces; ++f) {
    const aiFace& face = in.mFaces[f];
    if (face.mNumIndices != 3) continue;  // points and lines left by a point-cloud file
    out.triangles.emplace_back(base + static_cast<int>(face.mIndices[0]), base + static_cast<int>(face.mIndices[1]),
                               base + static_cast<int>(face.mIndices[2]));
  }
}

void AppendNode(const aiScene& scene, const aiNode& node, const aiMatrix4x4& parent, double scale, TriangleMesh& out) {
  const aiMatrix4x4 transform = parent * node.mTransformation;
  for (unsigned m = 0; m < node.mNumMeshes; ++m) AppendMesh(*scene.mMeshes[node.mMeshes[m]], transform, scale, out);
  for (unsigned c = 0; c < node.mNumChildren; ++c) AppendNode(scene, *node.mChildren[c], transform, scale, out);
}

/// Drops attributes that only some sub-meshes carried, so every attribute is per vertex or absent.
void DropPartialAttributes(TriangleMesh& mesh) {
  if (mesh.vertex_normals.size() != mesh.vertices.size()) mesh.vertex_normals.clear();
  if (mesh.vertex_colors.size() != mesh.vertices.size()) mesh.vertex_colors.clear();
  if (mesh.texcoords.size() != mesh.vertices.size() || mesh.texture.empty()) {
    mesh.texcoords.clear();
    mesh.texture.release();
  }
}

/// The diffuse texture image of the scene's first material that names one (relative to the mesh file), or empty.
/// A texture that is embedded, missing or unreadable is left out: the mesh is still usable without it.
cv::Mat ReadDiffuseTexture(const aiScene& scene, const std::filesystem::path& mesh_path) {
  for (unsigned m = 0; m < scene.mNumMaterials; ++m) {
    aiString name;
    if (scene.mMaterials[m]->GetTexture(aiTextureType_DIFFUSE, 0, &name) != AI_SUCCESS) continue;
    if (name.length == 0 || name.data[0] == '*') return {};
    try {
      return ReadColorImage(mesh_path.parent_path() / name.C_Str());
    } catch (const InputError&) {
      return {};
    }
  }
  return {};
}

std::unique_ptr<aiScene> ToScene(const TriangleMesh& mesh) {
  auto scene = std::make_unique<aiScene>();
  scene->mRootNode = new aiNode();
  scene->mNumMaterials = 1;
  scene->mMaterials = new aiMaterial*[1]{new aiMaterial()};
  scene->mNumMeshes = 1;
  scene->mMeshes = new aiMesh*[1]{new aiMesh()};
  scene->mRootNode->mNumMeshes = 1;
  scene->mRootNode->mMeshes = new unsigned[1]{0};
  aiMesh& out = *scene->mMeshes[0];
  out.mMaterialIndex = 0;
  out.mPrimitiveTypes = aiPrimitiveType_TRIANGLE;
  out.mNumVertices = static_cast<unsigned>(mesh.vertices.size());
  out.mVertices = new aiVector3D[out.mNumVertices];
  for (unsigned i = 0; i < out.mNumVertices; ++i) {
    out.mVertices[i] = aiVector3D(mesh.vertices[i].x(), mesh.vertices[i].y(), mesh.vertices[i].z());
  }
  if (!mesh.vertex_normals.empty()) {
    out.mNormals = new aiVector3D[out.mNumVertices];
    for (unsigned i = 0; i < out.mNumVertices; ++i) {
      out.mNormals[i] = aiVector3D(mesh.vertex_normals[i].x(), mesh.vertex_normals[i].y(), mesh.vertex_normals[i].z());
    }
  }
  if (!mesh.vertex_colors.empty()) {
    out.mColors[0] = new aiColor4D[out.mNumVertices];
    for (unsigned i = 0; i < out.mNumVertices; ++i) {
      const auto& c = mesh.vertex_colors[i];
      out.mColors[0][i] = aiColor4D(c[0] / 255.f, c[1] / 255.f, c[2] / 255.f, 1.f);
    }
  }
  out.mNumFaces = static_cast<unsigned>(mesh.triangles.size());
  out.mFaces = new aiFace[out.mNumFaces];
  for (unsigned f = 0; f < out.mNumFaces; ++f) {
    out.mFaces[f].mNumIndices = 3;
    out.mFaces[f].mIndices = new unsigned[3];
    for (int k = 0; k < 3; ++k) out.mFaces[f].mIndices[k] = static_cast<unsigned>(mesh.triangles[f][k]);
  }
  return scene;
}

/// Binary little-endian PLY, written here because assimp 5.2's PLY exporter declares colours as uchar but
/// writes them as floats, giving files no reader parses.
std::string EncodePly(const TriangleMesh& mesh) {
  static_assert(std::endian::native == std::endian::little, "EncodePly writes the host's byte order");
  const bool normals = !mesh.vertex_normals.empty(), colors = !mesh.vertex_colors.empty();
  std::string out = "ply\nformat binary_little_endian 1.0\ncomment keyshape\nelement vertex " +
                    std::to_string(mesh.vertices.size()) + "\nproperty float x\nproperty float y\nproperty float z\n";
  if (normals) out += "property float nx\nproperty float ny\nproperty float nz\n";
  if (colors) out += "property uchar red\nproperty uchar green\nproperty uchar blue\n";
  out += "element face " + std::to_string(mesh.triangles.size()) + "\nproperty list uchar int vertex_indices\nend_header\n";
  auto append = [&out](const auto& value) { out.append(reinterpret_cast<const char*>(&value), sizeof(value)); };
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    for (int k = 0; k < 3; ++k) append(mesh.vertices[i][k]);
    if (normals) for (int k = 0; k < 3; ++k) append(mesh.vertex_normals[i][k]);
    if (colors) out.append(reinterpret_cast<const char*>(mesh.vertex_colors[i].data()), 3);
  }
  for (const auto& t : mesh.triangles) {
    append(uint8_t{3});
    for (int k = 0; k < 3; ++k) append(int32_t{t[k]});
  }
  return out;
}

/// Union-find root with path halving.
int Root(std::vector<int>& parent, int i) {
  while (parent[i] != i) i = parent[i] = parent[parent[i]];
  return i;
}

/// Drops attributes that do not cover every vertex, then validates.
TriangleMesh Checked(const std::filesystem::path& path, TriangleMesh mesh) {
  DropPartialAttributes(mesh);
  try {
    mesh.Validate();
  } catch (const std::invalid_argument& invalid) {
    throw InputError(path, std::string("invalid mesh: ") + invalid.what());
  }
  return mesh;
}

}  // namespace

MeshStats ComputeMeshStats(const TriangleMesh& mesh) {
  mesh.Validate();
  MeshStats stats;
  std::map<std::pair<int, int>, int> edge_uses;
  std::map<std::pair<int, int>, int> directed_uses;
  std::vector<int> parent(mesh.vertices.size());
  std::iota(parent.begin(), parent.end(), 0);
  for (const auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      const int a = t[k], b = t[(k + 1) % 3];
      ++edge_uses[std::minmax(a, b)];
      ++directed_uses[{a, b}];
      parent[Root(parent, a)] = Root(parent, b);
    }
    stats.signed_volume_m3 += mesh.vertices[t[0]].cast<double>().dot(
                                  mesh.vertices[t[1]].cast<double>().cross(mesh.vertices[t[2]].cast<double>())) / 6.0;
  }
  for (const auto& [edge, uses] : edge_uses) {
    if (uses == 1) ++stats.boundary_edges;
    if (uses > 2) ++stats.non_manifold_edges;
  }
  for (const auto& [edge, uses] : directed_uses) {
    if (uses > 1) ++stats.misoriented_edges;
  }
  std::vector<bool> used(mesh.vertices.size(), false);
  for (const auto& t : mesh.triangles) used[t[0]] = used[t[1]] = used[t[2]] = true;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    if (used[i] && Root(parent, static_cast<int>(i)) == static_cast<int>(i)) ++stats.components;
  }
  return stats;
}

TriangleMesh WeldVertices(const TriangleMesh& mesh, float tolerance_m) {
  KS_THROW_UNLESS(tolerance_m > 0, tolerance_m);
  // Vertices are keyed by their cell on a grid of the tolerance: positions that round to the same cell merge.
  std::map<std::array<int64_t, 3>, int> cell_to_vertex;
  std::vector<int> remap(mesh.vertices.size());
  TriangleMesh welded;
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3f& v = mesh.vertices[i];
    const std::array<int64_t, 3> cell{std::llround(v.x() / tolerance_m), std::llround(v.y() / tolerance_m),
                                      std::llround(v.z() / tolerance_m)};
    const auto [it, inserted] = cell_to_vertex.try_emplace(cell, static_cast<int>(welded.vertices.size()));
    if (inserted) {
      welded.vertices.push_back(v);
      if (!mesh.vertex_colors.empty()) welded.vertex_colors.push_back(mesh.vertex_colors[i]);
    }
    remap[i] = it->second;
  }
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3i w(remap[t[0]], remap[t[1]], remap[t[2]]);
    if (w[0] != w[1] && w[1] != w[2] && w[0] != w[2]) welded.triangles.push_back(w);  // drop collapsed triangles
  }
  return welded;
}

void TriangleMesh::Validate() const {
  const int n = static_cast<int>(vertices.size());
  for (const auto& v : vertices) KS_THROW_UNLESS(v.allFinite(), v.transpose());
  for (const auto& t : triangles) KS_THROW_UNLESS(t.minCoeff() >= 0 && t.maxCoeff() < n, t.transpose(), n);
  KS_THROW_UNLESS(vertex_colors.empty() || vertex_colors.size() == vertices.size(), vertex_colors.size(), n);
  KS_THROW_UNLESS(vertex_normals.empty() || vertex_normals.size() == vertices.size(), vertex_normals.size(), n);
  KS_THROW_UNLESS(texcoords.empty() || texcoords.size() == vertices.size(), texcoords.size(), n);
  KS_THROW_UNLESS(texture.empty() || texture.type() == CV_8UC3, texture.type());
}

std::vector<Eigen::Vector3f> ComputeVertexNormals(const TriangleMesh& mesh) {
  std::vector<Eigen::Vector3f> normals(mesh.vertices.size(), Eigen::Vector3f::Zero());
  for (const auto& t : mesh.triangles) {
    // The cross product's length is twice the area: larger triangles weigh more.
    const Eigen::Vector3f n = (mesh.vertices[t[1]] - mesh.vertices[t[0]]).cross(mesh.vertices[t[2]] - mesh.vertices[t[0]]);
    for (int k = 0; k < 3; ++k) normals[t[k]] += n;
  }
  for (auto& n : normals) n = n.norm() > 0 ? Eigen::Vector3f(n.normalized()) : Eigen::Vector3f::UnitZ();
  return normals;
}

std::vector<std::vector<int>> VertexNeighbours(const TriangleMesh& mesh) {
  std::vector<std::vector<int>> neighbours(mesh.vertices.size());
  for (const auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) neighbours[t[k]].push_back(t[(k + 1) % 3]), neighbours[t[(k + 1) % 3]].push_back(t[k]);
  }
  return neighbours;
}

Eigen::Vector3f SampleTexture(const cv::Mat& texture, float u, float v) {
  const int w = texture.cols, h = texture.rows;
  // Texel centres sit at half-integer texture coordinates; v runs up, image rows down.
  const float x = (u - std::floor(u)) * w - 0.5f, y = (1.f - (v - std::floor(v))) * h - 0.5f;
  const float fx0 = std::floor(x), fy0 = std::floor(y), fx = x - fx0, fy = y - fy0;
  int x0 = static_cast<int>(fx0), y0 = static_cast<int>(fy0);
  if (x0 < 0) x0 += w;  // x in [-0.5, w - 0.5): one wrap at most
  if (y0 < 0) y0 += h;
  const int x1 = x0 + 1 == w ? 0 : x0 + 1, y1 = y0 + 1 == h ? 0 : y0 + 1;
  const uint8_t *r0 = texture.ptr<uint8_t>(y0), *r1 = texture.ptr<uint8_t>(y1);
  const uint8_t *a = r0 + 3 * x0, *b = r0 + 3 * x1, *c = r1 + 3 * x0, *d = r1 + 3 * x1;
  const float wa = (1 - fx) * (1 - fy) / 255.f, wb = fx * (1 - fy) / 255.f, wc = (1 - fx) * fy / 255.f,
              wd = fx * fy / 255.f;
  return {wa * a[2] + wb * b[2] + wc * c[2] + wd * d[2], wa * a[1] + wb * b[1] + wc * c[1] + wd * d[1],
          wa * a[0] + wb * b[0] + wc * c[0] + wd * d[0]};
}

TriangleMesh BakeTextureColors(const TriangleMesh& mesh) {
  TriangleMesh baked = mesh;
  if (mesh.texture.empty() || mesh.texcoords.empty()) return baked;
  baked.vertex_colors.resize(mesh.vertices.size());
  for (size_t i = 0; i < mesh.vertices.size(); ++i) {
    const Eigen::Vector3f rgb = SampleTexture(mesh.texture, mesh.texcoords[i].x(), mesh.texcoords[i].y());
    for (int k = 0; k < 3; ++k) baked.vertex_colors[i][k] = static_cast<uint8_t>(std::clamp(rgb[k], 0.f, 1.f) * 255.f + 0.5f);
  }
  return baked;
}

Eigen::AlignedBox3f TriangleMesh::Bounds() const {
  Eigen::AlignedBox3f box;
  for (const auto& v : vertices) box.extend(v);
  return box;
}

void TriangleMesh::Transform(const Eigen::Isometry3f& T) {
  for (auto& v : vertices) v = T * v;
  for (auto& n : vertex_normals) n = T.linear() * n;
}

std::vector<Eigen::Vector3f> ReadPlyPoints(const std::filesystem::path& path) {
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) throw InputError(path, "point cloud file not found");
  try {
    return internal::ParsePly(path, ReadFileBytes(path), 1.0).vertices;
  } catch (const InputError& bad) {
    throw InputError(path, "not a readable PLY: " + bad.reason());
  }
}

TriangleMesh ReadMesh(const std::filesystem::path& path, const MeshReadOptions& options) {
  KS_THROW_UNLESS(std::isfinite(options.scale) && options.scale > 0, options.scale);
  std::error_code error;
  if (!std::filesystem::is_regular_file(path, error)) throw InputError(path, "mesh file not found");
  TriangleMesh mesh;
  if (LowerExtension(path) == ".ply") {
    try {
      mesh = internal::ParsePly(path, ReadFileBytes(path), options.scale);
    } catch (const InputError& bad) {
      throw InputError(path, "not a readable mesh: " + bad.reason());
    }
    if (mesh.triangles.empty()) throw InputError(path, "not a mesh: the file holds no triangles");
    return Checked(path, std::move(mesh));
  }
  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = importer.ReadFile(
      path.string(), aiProcess_ValidateDataStructure | aiProcess_Triangulate | aiProcess_JoinIdenticalVertices |
                         aiProcess_SortByPType);
  if (scene == nullptr || scene->mRootNode == nullptr) {
    throw InputError(path, std::string("not a readable mesh: ") + importer.GetErrorString());
  }
  AppendNode(*scene, *scene->mRootNode, aiMatrix4x4(), options.scale, mesh);
  if (mesh.triangles.empty()) throw InputError(path, "not a mesh: the file holds no triangles");
  if (!mesh.texcoords.empty()) mesh.texture = ReadDiffuseTexture(*scene, path);
  return Checked(path, std::move(mesh));
}

void WriteMesh(const std::filesystem::path& path, const TriangleMesh& mesh) {
  mesh.Validate();
  const std::string extension = LowerExtension(path);
  if (extension == ".ply") return WriteFileAtomic(path, EncodePly(mesh));
  const char* format = extension == ".obj" ? "objnomtl" : extension == ".stl" ? "stlb" : nullptr;
  if (format == nullptr) throw InputError(path, "unknown mesh extension '" + extension + "' (use .ply, .obj or .stl)");
  const auto scene = ToScene(mesh);
  Assimp::Exporter exporter;
  const aiExportDataBlob* blob = exporter.ExportToBlob(scene.get(), format);
  if (blob == nullptr) throw InputError(path, std::string("mesh export failed: ") + exporter.GetErrorString());
  WriteFileAtomic(path, std::string_view(static_cast<const char*>(blob->data), blob->size));
}

}  // namespace keyshape
