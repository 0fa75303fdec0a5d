#include "datasets/internal/ImageDecode.hpp"

#include <png.h>
#include <zlib.h>
// jpeglib.h needs size_t and FILE declared first.
#include <cstdio>
#include <jpeglib.h>

#include <csetjmp>
#include <cstring>
#include <stdexcept>
#include <memory>
#include <vector>

namespace keyshape::internal {
namespace {

constexpr png_uint_32 kMaxSide = 16384;  // refuse absurd headers before allocating for them

struct ReadState {
  const char* data = nullptr;
  size_t size = 0;
  size_t offset = 0;
  std::string error;
  cv::Mat image;
  std::vector<png_bytep> rows;
};

void OnError(png_structp png, png_const_charp message) {
  static_cast<ReadState*>(png_get_error_ptr(png))->error = message;
  png_longjmp(png, 1);
}

void OnWarning(png_structp, png_const_charp) {}  // ancillary problems (bad iCCP, ...) do not affect pixels

void ReadBytes(png_structp png, png_bytep out, png_size_t count) {
  auto* state = static_cast<ReadState*>(png_get_io_ptr(png));
  if (state->offset + count > state->size) png_error(png, "file is truncated");
  std::memcpy(out, state->data + state->offset, count);
  state->offset += count;
}

/// Everything between png_read_info and png_read_end. Called under the setjmp in DecodePng.
void ReadImage(png_structp png, png_infop info, ReadState& state) {
  png_read_info(png, info);
  const int color_type = png_get_color_type(png, info);
  const int bit_depth = png_get_bit_depth(png, info);
  if (color_type == PNG_COLOR_TYPE_PALETTE) png_set_palette_to_rgb(png);
  if (color_type == PNG_COLOR_TYPE_GRAY && bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (png_get_valid(png, info, PNG_INFO_tRNS)) png_set_tRNS_to_alpha(png);
  if (bit_depth == 16) png_set_swap(png);  // PNG stores 16-bit samples big-endian
  if (color_type & PNG_COLOR_MASK_COLOR || color_type == PNG_COLOR_TYPE_PALETTE) png_set_bgr(png);
  png_read_update_info(png, info);
  const int channels = png_get_channels(png, info);
  const int depth = png_get_bit_depth(png, info) == 16 ? CV_16U : CV_8U;
  const int height = static_cast<int>(png_get_image_height(png, info));
  state.image.create(height, static_cast<int>(png_get_image_width(png, info)), CV_MAKETYPE(depth, channels));
  state.rows.resize(height);
  for (int y = 0; y < height; ++y) state.rows[y] = state.image.ptr(y);
  png_read_image(png, state.rows.data());
  png_read_end(png, nullptr);
}

struct JpegErrors {
  jpeg_error_mgr manager;  // first member: libjpeg hands back a pointer to it
  std::jmp_buf jump;
  std::string message;
  int warnings = 0;
};

void OnJpegError(j_common_ptr info) {
  auto* errors = reinterpret_cast<JpegErrors*>(info->err);
  char text[JMSG_LENGTH_MAX];
  (*info->err->format_message)(info, text);
  errors->message = text;
  std::longjmp(errors->jump, 1);
}

void OnJpegMessage(j_common_ptr info, int level) {
  auto* errors = reinterpret_cast<JpegErrors*>(info->err);
  if (level >= 0 || errors->warnings++ > 0) return;  // trace messages; keep the first warning's text
  char text[JMSG_LENGTH_MAX];
  (*info->err->format_message)(info, text);
  errors->message = text;
}

struct JpegState {
  jpeg_decompress_struct info;
  JpegErrors errors;
  cv::Mat image;
};

/// Everything after jpeg_create_decompress. Called under the setjmp in DecodeJpeg.
void ReadJpeg(std::string_view bytes, JpegState& state) {
  jpeg_mem_src(&state.info, reinterpret_cast<const unsigned char*>(bytes.data()), static_cast<unsigned long>(bytes.size()));
  jpeg_read_header(&state.info, TRUE);
  const bool grey = state.info.jpeg_color_space == JCS_GRAYSCALE;
  state.info.out_color_space = grey ? JCS_GRAYSCALE : JCS_EXT_BGR;
  if (state.info.image_width > kMaxSide || state.info.image_height > kMaxSide) {
    state.errors.message = "image is larger than 16384 pixels";
    std::longjmp(state.errors.jump, 1);
  }
  jpeg_start_decompress(&state.info);
  state.image.create(static_cast<int>(state.info.output_height), static_cast<int>(state.info.output_width),
                     grey ? CV_8UC1 : CV_8UC3);
  while (state.info.output_scanline < state.info.output_height) {
    JSAMPROW row = state.image.ptr(static_cast<int>(state.info.output_scanline));
    jpeg_read_scanlines(&state.info, &row, 1);
  }
  jpeg_finish_decompress(&state.info);
}

}  // namespace

bool IsJpeg(std::string_view bytes) {
  return bytes.size() >= 3 && static_cast<uint8_t>(bytes[0]) == 0xFF && static_cast<uint8_t>(bytes[1]) == 0xD8 &&
         static_cast<uint8_t>(bytes[2]) == 0xFF;
}

std::optional<cv::Mat> DecodeJpeg(std::string_view bytes, std::string& error) {
  const auto state = std::make_unique<JpegState>();  // on the heap, for the same setjmp reason as DecodePng
  state->info.err = jpeg_std_error(&state->errors.manager);
  state->errors.manager.error_exit = OnJpegError;
  state->errors.manager.emit_message = OnJpegMessage;
  if (setjmp(state->errors.jump)) {
    jpeg_destroy_decompress(&state->info);
    error = state->errors.message;
    return std::nullopt;
  }
  jpeg_create_decompress(&state->info);
  ReadJpeg(bytes, *state);
  jpeg_destroy_decompress(&state->info);
  if (state->errors.warnings > 0) {
    error = state->errors.message;
    return std::nullopt;
  }
  return state->image;
}

namespace {

struct WriteState {
  std::string bytes;
  std::string error;
};

void OnWriteError(png_structp png, png_const_charp message) {
  static_cast<WriteState*>(png_get_error_ptr(png))->error = message;
  png_longjmp(png, 1);
}

void WriteBytes(png_structp png, png_bytep data, png_size_t count) {
  static_cast<WriteState*>(png_get_io_ptr(png))->bytes.append(reinterpret_cast<const char*>(data), count);
}

void FlushBytes(png_structp) {}

}  // namespace

std::string EncodePng(const cv::Mat& image) {
  const int type = image.type();
  if (type != CV_8UC1 && type != CV_8UC3 && type != CV_16UC1) throw std::invalid_argument("EncodePng: unsupported type");
  const auto state = std::make_unique<WriteState>();  // on the heap: nothing on the stack may change across setjmp
  png_structp png = png_create_write_struct(PNG_LIBPNG_VER_STRING, state.get(), OnWriteError, OnWarning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (info == nullptr) throw std::runtime_error("PNG encoder: out of memory");
  std::vector<png_bytep> rows(image.rows);
  for (int y = 0; y < image.rows; ++y) rows[y] = const_cast<png_bytep>(image.ptr<uint8_t>(y));
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    throw std::runtime_error("PNG encoding failed: " + state->error);
  }
  png_set_write_fn(png, state.get(), WriteBytes, FlushBytes);
  png_set_IHDR(png, info, image.cols, image.rows, type == CV_16UC1 ? 16 : 8,
               type == CV_8UC3 ? PNG_COLOR_TYPE_RGB : PNG_COLOR_TYPE_GRAY, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_set_filter(png, 0, PNG_FILTER_SUB);
  png_set_compression_level(png, 1);
  png_set_compression_strategy(png, Z_RLE);
  png_write_info(png, info);
  if (type == CV_8UC3) png_set_bgr(png);
  if (type == CV_16UC1) png_set_swap(png);  // PNG stores 16-bit samples big-endian
  png_write_image(png, rows.data());
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return std::move(state->bytes);
}

bool IsPng(std::string_view bytes) {
  return bytes.size() >= 8 && png_sig_cmp(reinterpret_cast<png_const_bytep>(bytes.data()), 0, 8) == 0;
}

std::optional<cv::Mat> DecodePng(std::string_view bytes, std::string& error) {
  if (!IsPng(bytes)) {
    error = "not a PNG file";
    return std::nullopt;
  }
  // State lives on the heap: automatic variables changed after setjmp are indeterminate after longjmp.
  const auto state = std::make_unique<ReadState>();
  state->data = bytes.data();
  state->size = bytes.size();
  png_structp png = png_create_read_struct(PNG_LIBPNG_VER_STRING, state.get(), OnError, OnWarning);
  png_infop info = png ? png_create_info_struct(png) : nullptr;
  if (png == nullptr || info == nullptr) {
    png_destroy_read_struct(&png, &info, nullptr);
    error = "out of memory";
    return std::nullopt;
  }
  png_set_user_limits(png, kMaxSide, kMaxSide);
  png_set_read_fn(png, state.get(), ReadBytes);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &info, nullptr);
    error = state->error;
    return std::nullopt;
  }
  ReadImage(png, info, *state);
  png_destroy_read_struct(&png, &info, nullptr);
  return state->image;
}

}  // namespace keyshape::internal
