#include "datasets/Npz.hpp"

#include <bit>
#include <charconv>
#include <cstdio>
#include <cstring>
#include <regex>
#include <stdexcept>

#include <Eigen/Core>
#include <zlib.h>

#include "datasets/AtomicFile.hpp"
#include "datasets/Error.hpp"

namespace keyshape {
namespace {

void Put16(std::string& out, uint32_t value) { out.push_back(char(value & 0xff)), out.push_back(char((value >> 8) & 0xff)); }
void Put32(std::string& out, uint32_t value) { Put16(out, value & 0xffff), Put16(out, value >> 16); }
uint32_t Get16(const std::string& in, size_t at) { return uint8_t(in[at]) | uint32_t(uint8_t(in[at + 1])) << 8; }
uint32_t Get32(const std::string& in, size_t at) { return Get16(in, at) | Get16(in, at + 2) << 16; }

std::string EncodeNpy(const NpyArray& array) {
  std::string shape = "(";
  for (size_t i = 0; i < array.shape.size(); ++i) shape += std::to_string(array.shape[i]) + (array.shape.size() == 1 ? "," : i + 1 < array.shape.size() ? ", " : "");
  shape += ")";
  std::string header = "{'descr': '" + array.dtype + "', 'fortran_order': False, 'shape': " + shape + ", }";
  // Magic, version 1.0, header length; the header padded with spaces to a multiple of 64 bytes and ended by '\n'.
  const size_t unpadded = 10 + header.size() + 1;
  header.append((64 - unpadded % 64) % 64, ' ');
  header.push_back('\n');
  std::string out("\x93NUMPY\x01\x00", 8);
  Put16(out, static_cast<uint32_t>(header.size()));
  return out + header + array.bytes;
}

std::string Deflate(const std::string& data) {
  z_stream stream{};
  if (deflateInit2(&stream, 6, Z_DEFLATED, -15, 8, Z_DEFAULT_STRATEGY) != Z_OK) throw std::runtime_error("deflateInit2");
  std::string out(deflateBound(&stream, data.size()), '\0');
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  stream.avail_in = static_cast<uInt>(data.size());
  stream.next_out = reinterpret_cast<Bytef*>(out.data());
  stream.avail_out = static_cast<uInt>(out.size());
  const int result = deflate(&stream, Z_FINISH);
  deflateEnd(&stream);
  if (result != Z_STREAM_END) throw std::runtime_error("deflate failed");
  out.resize(stream.total_out);
  return out;
}

bool Inflate(const std::string& data, size_t size, std::string* out) {
  z_stream stream{};
  if (inflateInit2(&stream, -15) != Z_OK) return false;
  out->assign(size, '\0');
  stream.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(data.data()));
  stream.avail_in = static_cast<uInt>(data.size());
  stream.next_out = reinterpret_cast<Bytef*>(out->data());
  stream.avail_out = static_cast<uInt>(size);
  const int result = inflate(&stream, Z_FINISH);
  const bool ok = result == Z_STREAM_END && stream.total_out == size;
  inflateEnd(&stream);
  return ok;
}

uint32_t Crc(const std::string& data) {
  return static_cast<uint32_t>(crc32(0, reinterpret_cast<const Bytef*>(data.data()), static_cast<uInt>(data.size())));
}

NpyArray DecodeNpy(const std::filesystem::path& path, const std::string& name, const std::string& npy) {
  auto bad = [&](const std::string& what) { return InputError(path, name + ": " + what); };
  if (npy.size() < 10 || npy.compare(0, 6, "\x93NUMPY") != 0) throw bad("not a .npy array");
  const int major = uint8_t(npy[6]);
  size_t header_size = 0, start = 0;
  if (major == 1) {
    header_size = Get16(npy, 8), start = 10;
  } else if (major == 2 || major == 3) {
    if (npy.size() < 12) throw bad("truncated .npy header");
    header_size = Get32(npy, 8), start = 12;
  } else {
    throw bad("unknown .npy version " + std::to_string(major));
  }
  if (start + header_size > npy.size()) throw bad("truncated .npy header");
  const std::string header = npy.substr(start, header_size);
  std::smatch match;
  NpyArray array;
  if (!std::regex_search(header, match, std::regex("'descr':\\s*'([^']+)'"))) throw bad("no dtype in the .npy header");
  array.dtype = match[1];
  if (std::regex_search(header, match, std::regex("'fortran_order':\\s*True"))) throw bad("Fortran order is not read");
  if (!std::regex_search(header, match, std::regex("'shape':\\s*\\(([^)]*)\\)"))) throw bad("no shape in the .npy header");
  const std::string dims = match[1];
  const std::regex number("\\d+");
  int64_t count = 1;
  for (std::sregex_iterator it(dims.begin(), dims.end(), number), end; it != end; ++it) {
    int64_t dim = 0;
    const std::string digits = it->str();
    if (std::from_chars(digits.data(), digits.data() + digits.size(), dim).ec != std::errc() ||
        __builtin_mul_overflow(count, dim, &count) || count > int64_t(npy.size())) {
      throw bad("shape (" + dims + ") holds more elements than the file");
    }
    array.shape.push_back(dim);
  }
  int item = 0;
  if (array.dtype == "|u1" || array.dtype == "<u1" || array.dtype == "|b1") item = 1;
  if (array.dtype == "<f2") item = 2;
  if (array.dtype == "<f4" || array.dtype == "<i4" || array.dtype == "<u4") item = 4;
  if (array.dtype == "<f8" || array.dtype == "<i8") item = 8;
  if (item == 0) throw bad("dtype " + array.dtype + " is not read");
  const size_t bytes = static_cast<size_t>(array.Count()) * item;
  if (npy.size() - start - header_size != bytes) {
    throw bad("holds " + std::to_string(npy.size() - start - header_size) + " data bytes, its shape needs " +
              std::to_string(bytes));
  }
  array.bytes = npy.substr(start + header_size);
  return array;
}

}  // namespace

std::string Crc32Hex(std::string_view bytes) {
  char text[16];
  std::snprintf(text, sizeof(text), "%08x",
                static_cast<unsigned>(crc32(0, reinterpret_cast<const Bytef*>(bytes.data()), static_cast<uInt>(bytes.size()))));
  return text;
}

int64_t NpyArray::Count() const {
  int64_t count = 1;
  for (const int64_t n : shape) count *= n;
  return count;
}

NpyArray NpyArray::Uint8(std::vector<int64_t> shape, const uint8_t* data) {
  NpyArray a{"|u1", std::move(shape), {}};
  a.bytes.assign(reinterpret_cast<const char*>(data), static_cast<size_t>(a.Count()));
  return a;
}

NpyArray NpyArray::Float32(std::vector<int64_t> shape, const float* data) {
  static_assert(std::endian::native == std::endian::little);
  NpyArray a{"<f4", std::move(shape), {}};
  a.bytes.assign(reinterpret_cast<const char*>(data), static_cast<size_t>(a.Count()) * 4);
  return a;
}

NpyArray NpyArray::Float16(std::vector<int64_t> shape, const float* data) {
  static_assert(std::endian::native == std::endian::little);
  NpyArray a{"<f2", std::move(shape), {}};
  a.bytes.resize(static_cast<size_t>(a.Count()) * 2);
  for (int64_t i = 0; i < a.Count(); ++i) {
    const uint16_t bits = Eigen::numext::bit_cast<uint16_t>(Eigen::half(data[i]));
    std::memcpy(&a.bytes[2 * i], &bits, 2);
  }
  return a;
}

std::vector<float> NpyArray::Float16Values() const {
  std::vector<float> out(bytes.size() / 2);
  for (size_t i = 0; i < out.size(); ++i) {
    uint16_t bits;
    std::memcpy(&bits, &bytes[2 * i], 2);
    out[i] = static_cast<float>(Eigen::numext::bit_cast<Eigen::half>(bits));
  }
  return out;
}

NpyArray NpyArray::Int32(std::vector<int64_t> shape, const int32_t* data) {
  NpyArray a{"<i4", std::move(shape), {}};
  a.bytes.assign(reinterpret_cast<const char*>(data), static_cast<size_t>(a.Count()) * 4);
  return a;
}

std::string EncodeNpz(const std::map<std::string, NpyArray>& arrays) {
  std::string out, directory;
  int count = 0;
  for (const auto& [name, array] : arrays) {
    const std::string file = name + ".npy", data = EncodeNpy(array), packed = Deflate(data);
    KS_THROW_UNLESS(data.size() < 0xffffffffull && out.size() < 0xffffffffull, "npz members and files stay under 4 GiB");
    const uint32_t crc = Crc(data), offset = static_cast<uint32_t>(out.size());
    // Local file header: version 2.0, no flags, deflate, a fixed DOS time (same input, same bytes).
    Put32(out, 0x04034b50), Put16(out, 20), Put16(out, 0), Put16(out, 8), Put16(out, 0), Put16(out, 0x21);
    Put32(out, crc), Put32(out, uint32_t(packed.size())), Put32(out, uint32_t(data.size()));
    Put16(out, uint32_t(file.size())), Put16(out, 0);
    out += file + packed;
    Put32(directory, 0x02014b50), Put16(directory, 20), Put16(directory, 20), Put16(directory, 0), Put16(directory, 8);
    Put16(directory, 0), Put16(directory, 0x21), Put32(directory, crc), Put32(directory, uint32_t(packed.size()));
    Put32(directory, uint32_t(data.size())), Put16(directory, uint32_t(file.size())), Put16(directory, 0);
    Put16(directory, 0), Put16(directory, 0), Put16(directory, 0), Put32(directory, 0), Put32(directory, offset);
    directory += file;
    ++count;
  }
  const uint32_t directory_offset = static_cast<uint32_t>(out.size());
  out += directory;
  Put32(out, 0x06054b50), Put16(out, 0), Put16(out, 0), Put16(out, count), Put16(out, count);
  Put32(out, uint32_t(directory.size())), Put32(out, directory_offset), Put16(out, 0);
  return out;
}

std::map<std::string, NpyArray> ReadNpz(const std::filesystem::path& path) {
  const std::string zip = ReadFileBytes(path);
  const size_t end = zip.size() >= 22 ? zip.rfind(std::string("PK\x05\x06", 4)) : std::string::npos;
  if (end == std::string::npos || end + 22 > zip.size()) throw InputError(path, "not an .npz file (no zip directory; truncated?)");
  const uint32_t entries = Get16(zip, end + 10), directory_size = Get32(zip, end + 12), directory = Get32(zip, end + 16);
  if (size_t(directory) + directory_size > end) throw InputError(path, "corrupt zip directory");
  std::map<std::string, NpyArray> arrays;
  size_t at = directory;
  for (uint32_t e = 0; e < entries; ++e) {
    if (at + 46 > end || Get32(zip, at) != 0x02014b50) throw InputError(path, "corrupt zip directory");
    const uint32_t method = Get16(zip, at + 10), crc = Get32(zip, at + 16), packed = Get32(zip, at + 20);
    const uint32_t size = Get32(zip, at + 24), name_size = Get16(zip, at + 28);
    const uint32_t extra = Get16(zip, at + 30), comment = Get16(zip, at + 32), local = Get32(zip, at + 42);
    if (at + 46 + name_size > end) throw InputError(path, "corrupt zip directory");
    std::string name = zip.substr(at + 46, name_size);
    at += 46 + name_size + extra + comment;
    if (size_t(local) + 30 > zip.size() || Get32(zip, local) != 0x04034b50) throw InputError(path, name + ": corrupt zip entry");
    const size_t data = local + 30 + Get16(zip, local + 26) + Get16(zip, local + 28);
    if (data + packed > zip.size()) throw InputError(path, name + ": truncated");
    std::string npy;
    if (method == 0) {
      npy = zip.substr(data, packed);
    } else if (method == 8 && size / 1032 > packed + 1) {
      // Deflate packs at most 1032 bytes into one: a larger claimed size is a corrupt (or hostile) entry.
      throw InputError(path, name + ": claims " + std::to_string(size) + " bytes from " + std::to_string(packed) +
                                 " compressed, more than deflate can pack");
    } else if (method != 8 || !Inflate(zip.substr(data, packed), size, &npy)) {
      throw InputError(path, name + ": corrupt compressed data");
    }
    if (Crc(npy) != crc) throw InputError(path, name + ": CRC mismatch (damaged file)");
    if (name.size() > 4 && name.ends_with(".npy")) name.resize(name.size() - 4);
    arrays[name] = DecodeNpy(path, name, npy);
  }
  return arrays;
}

}  // namespace keyshape
