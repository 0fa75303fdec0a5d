#include "datasets/internal/PlyRead.hpp"

#include <algorithm>
#include <bit>
#include <charconv>
#include <cmath>
#include <cstring>
#include <sstream>
#include <string>
#include <vector>

#include "datasets/Error.hpp"
#include "datasets/Text.hpp"

namespace keyshape::internal {
namespace {

enum class Type { kInt8, kUint8, kInt16, kUint16, kInt32, kUint32, kFloat32, kFloat64 };

int Size(Type type) {
  switch (type) {
    case Type::kInt8: case Type::kUint8: return 1;
    case Type::kInt16: case Type::kUint16: return 2;
    case Type::kInt32: case Type::kUint32: case Type::kFloat32: return 4;
    case Type::kFloat64: return 8;
  }
  return 0;
}

bool ParseType(const std::string& name, Type* type) {
  static const std::pair<const char*, Type> kNames[] = {
      {"char", Type::kInt8},     {"int8", Type::kInt8},     {"uchar", Type::kUint8},   {"uint8", Type::kUint8},
      {"short", Type::kInt16},   {"int16", Type::kInt16},   {"ushort", Type::kUint16}, {"uint16", Type::kUint16},
      {"int", Type::kInt32},     {"int32", Type::kInt32},   {"uint", Type::kUint32},   {"uint32", Type::kUint32},
      {"float", Type::kFloat32}, {"float32", Type::kFloat32}, {"double", Type::kFloat64}, {"float64", Type::kFloat64}};
  for (const auto& [text, value] : kNames) {
    if (name == text) return *type = value, true;
  }
  return false;
}

struct Property {
  std::string name;
  Type type = Type::kFloat32;
  bool list = false;
  Type count_type = Type::kUint8;
};

struct Element {
  std::string name;
  size_t count = 0;
  std::vector<Property> properties;
};

/// Reads values from the body, ASCII or binary, with bounds checks.
class Reader {
 public:
  Reader(const std::filesystem::path& path, std::string_view body, bool ascii, bool big_endian)
      : path_(path), body_(body), ascii_(ascii), swap_(big_endian != (std::endian::native == std::endian::big)) {}

  double Read(Type type) {
    if (ascii_) return ReadText();
    const int size = Size(type);
    if (at_ + size > body_.size()) throw InputError(path_, "truncated: the data ends before the header's counts");
    unsigned char bytes[8];
    std::memcpy(bytes, body_.data() + at_, size);
    at_ += size;
    if (swap_) std::reverse(bytes, bytes + size);
    switch (type) {
      case Type::kInt8: return static_cast<int8_t>(bytes[0]);
      case Type::kUint8: return bytes[0];
      case Type::kInt16: return Load<int16_t>(bytes);
      case Type::kUint16: return Load<uint16_t>(bytes);
      case Type::kInt32: return Load<int32_t>(bytes);
      case Type::kUint32: return Load<uint32_t>(bytes);
      case Type::kFloat32: return Load<float>(bytes);
      case Type::kFloat64: return Load<double>(bytes);
    }
    return 0;
  }

 private:
  template <typename T>
  static double Load(const unsigned char* bytes) {
    T value;
    std::memcpy(&value, bytes, sizeof(T));
    return static_cast<double>(value);
  }

  double ReadText() {
    while (at_ < body_.size() && std::isspace(static_cast<unsigned char>(body_[at_]))) ++at_;
    size_t end = at_;
    while (end < body_.size() && !std::isspace(static_cast<unsigned char>(body_[end]))) ++end;
    if (end == at_) throw InputError(path_, "truncated: the data ends before the header's counts");
    const auto value = ParseDouble(body_.substr(at_, end - at_));
    if (!value) throw InputError(path_, "not a number in the data: \"" + std::string(body_.substr(at_, end - at_)) + "\"");
    at_ = end;
    return *value;
  }

  const std::filesystem::path& path_;
  std::string_view body_;
  bool ascii_, swap_;
  size_t at_ = 0;
};

}  // namespace

TriangleMesh ParsePly(const std::filesystem::path& path, std::string_view bytes, double scale) {
  const size_t header_end = bytes.find("end_header");
  if (!bytes.starts_with("ply") || header_end == std::string_view::npos) throw InputError(path, "not a PLY file");
  size_t body = bytes.find('\n', header_end);
  if (body == std::string_view::npos) throw InputError(path, "truncated: no data after the PLY header");
  ++body;
  std::istringstream header{std::string(bytes.substr(0, header_end))};
  std::string format;
  std::vector<Element> elements;
  for (std::string line; std::getline(header, line);) {
    std::istringstream words(line);
    std::string keyword;
    words >> keyword;
    if (keyword == "format") {
      words >> format;
    } else if (keyword == "element") {
      Element element;
      long long count = -1;
      words >> element.name >> count;
      if (count < 0) throw InputError(path, "bad PLY header line: " + line);
      element.count = static_cast<size_t>(count);
      elements.push_back(element);
    } else if (keyword == "property") {
      if (elements.empty()) throw InputError(path, "PLY property before any element: " + line);
      Property property;
      std::string type;
      words >> type;
      if (type == "list") {
        std::string count_type, item_type;
        words >> count_type >> item_type >> property.name;
        property.list = true;
        if (!ParseType(count_type, &property.count_type) || !ParseType(item_type, &property.type)) {
          throw InputError(path, "unknown PLY type in: " + line);
        }
      } else {
        words >> property.name;
        if (!ParseType(type, &property.type)) throw InputError(path, "unknown PLY type in: " + line);
      }
      elements.back().properties.push_back(property);
    }
  }
  if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian") {
    throw InputError(path, "unknown PLY format \"" + format + "\"");
  }
  Reader reader(path, bytes.substr(body), format == "ascii", format == "binary_big_endian");
  TriangleMesh mesh;
  for (const Element& element : elements) {
    const bool vertex = element.name == "vertex", face = element.name == "face";
    auto find = [&](std::initializer_list<const char*> names) {
      for (size_t p = 0; p < element.properties.size(); ++p) {
        for (const char* name : names) {
          if (element.properties[p].name == name) return static_cast<int>(p);
        }
      }
      return -1;
    };
    const int x = find({"x"}), y = find({"y"}), z = find({"z"}), nx = find({"nx"}), ny = find({"ny"}), nz = find({"nz"});
    const int r = find({"red", "diffuse_red"}), g = find({"green", "diffuse_green"}), b = find({"blue", "diffuse_blue"});
    const int indices = find({"vertex_indices", "vertex_index"});
    if (vertex && (x < 0 || y < 0 || z < 0)) throw InputError(path, "PLY vertices without x, y, z");
    const bool normals = vertex && nx >= 0 && ny >= 0 && nz >= 0, colors = vertex && r >= 0 && g >= 0 && b >= 0;
    std::vector<double> values(element.properties.size());
    std::vector<long long> list;
    for (size_t i = 0; i < element.count; ++i) {
      for (size_t p = 0; p < element.properties.size(); ++p) {
        const Property& property = element.properties[p];
        if (!property.list) {
          values[p] = reader.Read(property.type);
          continue;
        }
        const double count = reader.Read(property.count_type);
        if (!(count >= 0 && count < 1e6)) throw InputError(path, "bad PLY list length in element " + element.name);
        list.clear();
        for (int k = 0; k < static_cast<int>(count); ++k) {
          const double value = reader.Read(property.type);  // a float list may hold anything: no cast beyond range
          if (!(std::abs(value) < 9e15)) throw InputError(path, "bad PLY list value in element " + element.name);
          list.push_back(static_cast<long long>(value));
        }
        if (!face || static_cast<int>(p) != indices) continue;
        for (const long long index : list) {
          if (index < 0 || index >= static_cast<long long>(mesh.vertices.size())) {
            throw InputError(path, "face " + std::to_string(i) + " names vertex " + std::to_string(index) + " of " +
                                       std::to_string(mesh.vertices.size()));
          }
        }
        for (size_t k = 2; k < list.size(); ++k) {
          mesh.triangles.emplace_back(static_cast<int>(list[0]), static_cast<int>(list[k - 1]), static_cast<int>(list[k]));
        }
      }
      if (!vertex) continue;
      mesh.vertices.emplace_back(static_cast<float>(values[x] * scale), static_cast<float>(values[y] * scale),
                                 static_cast<float>(values[z] * scale));
      if (normals) mesh.vertex_normals.emplace_back(values[nx], values[ny], values[nz]);
      if (colors) {
        // Integer colours are 0-255; float colours 0-1.
        const bool unit = element.properties[r].type == Type::kFloat32 || element.properties[r].type == Type::kFloat64;
        auto channel = [&](int p) {
          return static_cast<uint8_t>(std::clamp(std::lround(unit ? 255 * values[p] : values[p]), 0l, 255l));
        };
        mesh.vertex_colors.push_back({channel(r), channel(g), channel(b)});
      }
    }
  }
  for (auto& n : mesh.vertex_normals) {
    if (n.squaredNorm() > 0) n.normalize();
  }
  return mesh;
}

}  // namespace keyshape::internal
