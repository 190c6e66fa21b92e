#include "io/png.h"

#include <png.h>
#include <zlib.h>

#include <bit>
#include <csetjmp>
#include <cstdio>
#include <cstring>
#include <limits>

#include "common/error.h"
#include "common/limits.h"
#include "io/file.h"

namespace glove {
namespace {

// libpng reports errors through a callback that must not return. C++ exceptions must not cross
// libpng's C frames, so the callback stores the message and longjmps back to our setjmp; only
// trivially destructible objects live between the two (see decode/encode).
struct PngErrorSink {
  char message[256] = {0};
  char warning[256] = {0};  // the first warning: libpng explains some errors only there
};

[[noreturn]] void on_png_error(png_structp png, png_const_charp msg) {
  auto* sink = static_cast<PngErrorSink*>(png_get_error_ptr(png));
  if (sink) std::snprintf(sink->message, sizeof sink->message, "%s", msg ? msg : "unknown error");
  png_longjmp(png, 1);
}

// Warnings (e.g. a bad ancillary chunk) do not stop the read; the first is kept because an
// error that follows may say only "Invalid IHDR data" where the warning says why.
void on_png_warning(png_structp png, png_const_charp msg) {
  auto* sink = static_cast<PngErrorSink*>(png_get_error_ptr(png));
  if (sink && !sink->warning[0] && msg)
    std::snprintf(sink->warning, sizeof sink->warning, "%s", msg);
}

struct MemoryReader {
  const unsigned char* data;
  size_t size;
  size_t pos;
};

void read_from_memory(png_structp png, png_bytep out, png_size_t n) {
  auto* r = static_cast<MemoryReader*>(png_get_io_ptr(png));
  if (n > r->size - r->pos) png_error(png, "file is truncated");
  std::memcpy(out, r->data + r->pos, n);
  r->pos += n;
}

void write_to_string(png_structp png, png_bytep data, png_size_t n) {
  auto* out = static_cast<std::string*>(png_get_io_ptr(png));
  try {
    out->append(reinterpret_cast<const char*>(data), n);
  } catch (...) {
    png_error(png, "out of memory");
  }
}

void flush_nothing(png_structp) {}

enum class Want { kGrey16, kGrey8, kRgb8 };

const char* want_name(Want w) {
  switch (w) {
    case Want::kGrey16:
      return "16-bit greyscale";
    case Want::kGrey8:
      return "8-bit greyscale";
    case Want::kRgb8:
      return "8-bit RGB";
  }
  return "?";
}

bool format_matches(Want want, int bit_depth, int color_type) {
  switch (want) {
    case Want::kGrey16:
      return color_type == PNG_COLOR_TYPE_GRAY && bit_depth == 16;
    case Want::kGrey8:
      return color_type == PNG_COLOR_TYPE_GRAY && bit_depth <= 8;
    case Want::kRgb8:
      return color_type == PNG_COLOR_TYPE_RGB && bit_depth == 8;
  }
  return false;
}

// Outcome of decode(): success, a libpng error (message in sink), or the wrong pixel format.
enum class DecodeResult { kOk, kCorrupt, kWrongFormat };

struct DecodeInfo {
  png_uint_32 width = 0, height = 0;
  int bit_depth = 0, color_type = 0;
};

// Decodes `file` into `pixels` (raw rows, 16-bit samples in host order). No C++ object with a
// destructor is created inside this function after setjmp, so longjmp is well defined.
DecodeResult decode(const std::string& file, Want want, DecodeInfo& info,
                    std::vector<unsigned char>& pixels, PngErrorSink& sink) {
  png_structp png =
      png_create_read_struct(PNG_LIBPNG_VER_STRING, &sink, on_png_error, on_png_warning);
  if (!png) {
    std::snprintf(sink.message, sizeof sink.message, "libpng could not start");
    return DecodeResult::kCorrupt;
  }
  png_infop pinfo = png_create_info_struct(png);
  if (!pinfo) {
    png_destroy_read_struct(&png, nullptr, nullptr);
    std::snprintf(sink.message, sizeof sink.message, "out of memory");
    return DecodeResult::kCorrupt;
  }
  MemoryReader reader{reinterpret_cast<const unsigned char*>(file.data()), file.size(), 0};
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_read_struct(&png, &pinfo, nullptr);
    return DecodeResult::kCorrupt;
  }
  png_set_read_fn(png, &reader, read_from_memory);
  // A corrupt header must not make us allocate gigabytes.
  png_set_user_limits(png, kMaxImageSide, kMaxImageSide);
  png_read_info(png, pinfo);
  info.width = png_get_image_width(png, pinfo);
  info.height = png_get_image_height(png, pinfo);
  info.bit_depth = png_get_bit_depth(png, pinfo);
  info.color_type = png_get_color_type(png, pinfo);
  if (!format_matches(want, info.bit_depth, info.color_type)) {
    png_destroy_read_struct(&png, &pinfo, nullptr);
    return DecodeResult::kWrongFormat;
  }
  // Deflate compresses at most ~1032:1, so a few bytes cannot hold a large image: refuse before
  // allocating what the header claims.
  const double claimed = double(info.height) * (double(png_get_rowbytes(png, pinfo)) + 1);
  if (claimed > 1100.0 * double(file.size()) + 4096) {
    std::snprintf(sink.message, sizeof sink.message,
                  "the header claims %ux%u pixels, which %zu bytes of file cannot hold",
                  static_cast<unsigned>(info.width), static_cast<unsigned>(info.height),
                  file.size());
    png_destroy_read_struct(&png, &pinfo, nullptr);
    return DecodeResult::kCorrupt;
  }
  if (info.bit_depth < 8) png_set_expand_gray_1_2_4_to_8(png);
  if (info.bit_depth == 16 && std::endian::native == std::endian::little) png_set_swap(png);
  const int passes = png_set_interlace_handling(png);
  png_read_update_info(png, pinfo);
  const size_t row_bytes = png_get_rowbytes(png, pinfo);
  pixels.resize(row_bytes * info.height);
  for (int pass = 0; pass < passes; ++pass)
    for (png_uint_32 y = 0; y < info.height; ++y)
      png_read_row(png, pixels.data() + y * row_bytes, nullptr);
  png_read_end(png, nullptr);  // reads to IEND: catches a truncated tail and bad CRCs
  png_destroy_read_struct(&png, &pinfo, nullptr);
  return DecodeResult::kOk;
}

template <typename T>
PngImage<T> read_png(const std::string& path, Want want, int channels) {
  const std::string file = read_file(path);
  if (file.size() < 8 || png_sig_cmp(reinterpret_cast<png_const_bytep>(file.data()), 0, 8) != 0)
    throw Error(path, "not a PNG file (no PNG signature)");
  // A size in an intact header (the first chunk, IHDR: 13 bytes and a matching CRC) beyond what
  // Glove reads is said as such, not as libpng's "Invalid IHDR data" after png_set_user_limits.
  const auto be32 = [&](size_t at) {
    const auto* b = reinterpret_cast<const unsigned char*>(file.data()) + at;
    return (std::uint32_t(b[0]) << 24) | (std::uint32_t(b[1]) << 16) | (std::uint32_t(b[2]) << 8) |
           std::uint32_t(b[3]);
  };
  if (file.size() >= 33 && be32(8) == 13 && file.compare(12, 4, "IHDR") == 0 &&
      be32(29) == crc32(0L, reinterpret_cast<const Bytef*>(file.data()) + 12, 17)) {
    const std::uint32_t w = be32(16), h = be32(20);
    if (w > std::uint32_t(kMaxImageSide) || h > std::uint32_t(kMaxImageSide))
      throw Error(path, "is " + std::to_string(w) + "x" + std::to_string(h) +
                            " pixels; Glove reads images of at most " +
                            std::to_string(kMaxImageSide) + " pixels a side");
  }
  DecodeInfo info;
  std::vector<unsigned char> raw;
  PngErrorSink sink;
  switch (decode(file, want, info, raw, sink)) {
    case DecodeResult::kCorrupt:
      throw Error(path, std::string("corrupt PNG: ") + sink.message +
                            (sink.warning[0] ? std::string(" (") + sink.warning + ")" : ""));
    case DecodeResult::kWrongFormat:
      throw Error(path, std::string(want == Want::kGrey16 ? "expected a " : "expected an ") +
                            want_name(want) + " PNG, got " +
                            png_format_name(info.bit_depth, info.color_type));
    case DecodeResult::kOk:
      break;
  }
  PngImage<T> img;
  img.width = static_cast<int>(info.width);
  img.height = static_cast<int>(info.height);
  img.channels = channels;
  const size_t n = size_t(img.width) * img.height * channels;
  if (raw.size() != n * sizeof(T))
    throw Error(path, "decoded PNG has an unexpected size");  // cannot happen for valid formats
  img.pixels.resize(n);
  std::memcpy(img.pixels.data(), raw.data(), raw.size());
  return img;
}

// Encodes rows of `pixels` into `out`; false (message in sink) on a libpng error.
bool encode(int width, int height, int bit_depth, int color_type, int channels,
            const unsigned char* pixels, std::string& out, PngErrorSink& sink) {
  png_structp png =
      png_create_write_struct(PNG_LIBPNG_VER_STRING, &sink, on_png_error, on_png_warning);
  if (!png) return false;
  png_infop info = png_create_info_struct(png);
  if (!info) {
    png_destroy_write_struct(&png, nullptr);
    return false;
  }
  const size_t row_bytes = size_t(width) * channels * (bit_depth / 8);
  if (setjmp(png_jmpbuf(png))) {
    png_destroy_write_struct(&png, &info);
    return false;
  }
  png_set_write_fn(png, &out, write_to_string, flush_nothing);
  png_set_IHDR(png, info, width, height, bit_depth, color_type, PNG_INTERLACE_NONE,
               PNG_COMPRESSION_TYPE_DEFAULT, PNG_FILTER_TYPE_DEFAULT);
  png_write_info(png, info);
  if (bit_depth == 16 && std::endian::native == std::endian::little) png_set_swap(png);
  for (int y = 0; y < height; ++y) png_write_row(png, pixels + y * row_bytes);
  png_write_end(png, nullptr);
  png_destroy_write_struct(&png, &info);
  return true;
}

void write_png(const std::string& path, int width, int height, int bit_depth, int color_type,
               int channels, const void* pixels) {
  if (width <= 0 || height <= 0)
    throw Error(path,
                "cannot write a " + std::to_string(width) + "x" + std::to_string(height) + " PNG");
  if (!pixels) throw Error(path, "no pixels to write");
  std::string bytes;
  PngErrorSink sink;
  if (!encode(width, height, bit_depth, color_type, channels,
              static_cast<const unsigned char*>(pixels), bytes, sink))
    throw Error(path, std::string("PNG encoding failed: ") + sink.message);
  write_file_atomic(path, bytes);
}

}  // namespace

std::string png_format_name(int bit_depth, int color_type) {
  const char* type = "unknown colour type";
  switch (color_type) {
    case PNG_COLOR_TYPE_GRAY:
      type = "greyscale";
      break;
    case PNG_COLOR_TYPE_GRAY_ALPHA:
      type = "greyscale+alpha";
      break;
    case PNG_COLOR_TYPE_RGB:
      type = "RGB";
      break;
    case PNG_COLOR_TYPE_RGB_ALPHA:
      type = "RGBA";
      break;
    case PNG_COLOR_TYPE_PALETTE:
      type = "palette";
      break;
  }
  return std::to_string(bit_depth) + "-bit " + type;
}

Png16 read_png_grey16(const std::string& path) {
  return read_png<std::uint16_t>(path, Want::kGrey16, 1);
}
Png8 read_png_grey8(const std::string& path) {
  return read_png<std::uint8_t>(path, Want::kGrey8, 1);
}
Png8 read_png_rgb8(const std::string& path) { return read_png<std::uint8_t>(path, Want::kRgb8, 3); }

void write_png_grey16(const std::string& path, int width, int height, const std::uint16_t* pixels) {
  write_png(path, width, height, 16, PNG_COLOR_TYPE_GRAY, 1, pixels);
}
void write_png_grey8(const std::string& path, int width, int height, const std::uint8_t* pixels) {
  write_png(path, width, height, 8, PNG_COLOR_TYPE_GRAY, 1, pixels);
}
void write_png_rgb8(const std::string& path, int width, int height, const std::uint8_t* pixels) {
  write_png(path, width, height, 8, PNG_COLOR_TYPE_RGB, 3, pixels);
}
void write_png_rgba8(const std::string& path, int width, int height, const std::uint8_t* pixels) {
  write_png(path, width, height, 8, PNG_COLOR_TYPE_RGB_ALPHA, 4, pixels);
}

}  // namespace glove
