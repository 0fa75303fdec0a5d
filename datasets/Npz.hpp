#pragma once
/// NumPy's .npz (a zip of .npy arrays), written and read without Python: dataset samples open with `numpy.load`
/// alone. Arrays are C-order, little-endian; members are deflated (zlib), as `numpy.savez_compressed` writes them.

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <string_view>
#include <vector>

namespace keyshape {

/// One array: its dtype in NumPy's notation ("|u1", "<f2", "<f4", "<i4"), shape and raw bytes.
struct NpyArray {
  std::string dtype;
  std::vector<int64_t> shape;
  std::string bytes;

  int64_t Count() const;
  static NpyArray Uint8(std::vector<int64_t> shape, const uint8_t* data);
  static NpyArray Float32(std::vector<int64_t> shape, const float* data);
  /// float16 ("<f2"), rounded to nearest from `data`.
  static NpyArray Float16(std::vector<int64_t> shape, const float* data);
  /// A "<f2" array's values as float.
  std::vector<float> Float16Values() const;
  static NpyArray Int32(std::vector<int64_t> shape, const int32_t* data);
};

/// The bytes of an .npz holding `arrays` (member "NAME.npy" each), in name order.
std::string EncodeNpz(const std::map<std::string, NpyArray>& arrays);

/// Reads an .npz written by EncodeNpz or by numpy (stored or deflated members, .npy versions 1-3). Throws InputError
/// naming `path` on a truncated or corrupt file, a CRC mismatch, or a dtype or order it does not know.
std::map<std::string, NpyArray> ReadNpz(const std::filesystem::path& path);

/// CRC-32 (zlib's, as Python's zlib.crc32) of `bytes`, 8 hexadecimal digits: dataset files' checksums.
std::string Crc32Hex(std::string_view bytes);

}  // namespace keyshape
