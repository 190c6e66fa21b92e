#pragma once
// PNG reading and writing through libpng. Reads are strict about the pixel format, so a depth
// map saved as 8-bit (a common export mistake) is an error rather than silently wrong depth.
// Every failure is a glove::Error naming the file; writes are atomic (io/file.h).
#include <cstdint>
#include <string>
#include <vector>

namespace glove {

// Row-major, channels interleaved (grey: 1, RGB: 3, RGBA: 4).
template <typename T>
struct PngImage {
  int width = 0;
  int height = 0;
  int channels = 1;
  std::vector<T> pixels;  // width * height * channels
};
using Png8 = PngImage<std::uint8_t>;
using Png16 = PngImage<std::uint16_t>;

// 16-bit greyscale (colour type 0, bit depth 16), e.g. depth in millimetres.
Png16 read_png_grey16(const std::string& path);
// 8-bit greyscale; 1-, 2- and 4-bit greyscale are expanded to 0..255 (masks are often 1-bit).
Png8 read_png_grey8(const std::string& path);
// 8-bit RGB (colour type 2), e.g. NYU hand depth frames.
Png8 read_png_rgb8(const std::string& path);

// Writers: `pixels` holds width * height * channels values, row-major.
void write_png_grey16(const std::string& path, int width, int height, const std::uint16_t* pixels);
void write_png_grey8(const std::string& path, int width, int height, const std::uint8_t* pixels);
void write_png_rgb8(const std::string& path, int width, int height, const std::uint8_t* pixels);
void write_png_rgba8(const std::string& path, int width, int height, const std::uint8_t* pixels);

// "16-bit greyscale", "8-bit RGB", ... for a libpng bit depth and colour type (for messages).
std::string png_format_name(int bit_depth, int color_type);

}  // namespace glove
