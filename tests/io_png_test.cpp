// PNG, depth, mask and colour-map io: round trips and every kind of bad file.
#include <gtest/gtest.h>

#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>
#include "tests/test_support.h"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <string>
#include <vector>

#include "common/error.h"
#include "io/colormap.h"
#include "io/depth_io.h"
#include "io/file.h"
#include "io/png.h"

namespace glove {
namespace {

namespace fs = std::filesystem;

class IoPng : public testing_support::TempDirTest {
 protected:
  IoPng() : TempDirTest("glove_io_png_") {}
  void write_bytes(const std::string& p, const std::string& bytes) const {
    std::ofstream(p, std::ios::binary) << bytes;
  }
};

using testing_support::expect_error;

Intrinsics small_intrinsics(int w, int h) {
  Intrinsics K;
  K.width = w;
  K.height = h;
  K.fx = K.fy = 100;
  K.cx = (w - 1) / 2.0;
  K.cy = (h - 1) / 2.0;
  return K;
}

TEST_F(IoPng, Grey16RoundTrip) {
  const int w = 7, h = 3;  // odd width: no row padding assumptions
  std::vector<std::uint16_t> px(w * h);
  for (int i = 0; i < w * h; ++i) px[i] = static_cast<std::uint16_t>(i * 3001);
  px[0] = 0;
  px[1] = 65535;
  write_png_grey16(path("a.png"), w, h, px.data());
  const Png16 img = read_png_grey16(path("a.png"));
  EXPECT_EQ(img.width, w);
  EXPECT_EQ(img.height, h);
  EXPECT_EQ(img.channels, 1);
  EXPECT_EQ(img.pixels, px);
  EXPECT_FALSE(fs::exists(path("a.png.tmp")));
}

TEST_F(IoPng, Grey8AndRgb8RoundTrip) {
  const int w = 5, h = 4;
  std::vector<std::uint8_t> grey(w * h), rgb(3 * w * h);
  for (int i = 0; i < w * h; ++i) grey[i] = static_cast<std::uint8_t>(i * 13);
  for (int i = 0; i < 3 * w * h; ++i) rgb[i] = static_cast<std::uint8_t>(255 - i * 4);
  write_png_grey8(path("g.png"), w, h, grey.data());
  write_png_rgb8(path("c.png"), w, h, rgb.data());
  EXPECT_EQ(read_png_grey8(path("g.png")).pixels, grey);
  const Png8 c = read_png_rgb8(path("c.png"));
  EXPECT_EQ(c.channels, 3);
  EXPECT_EQ(c.pixels, rgb);
}

TEST_F(IoPng, MissingFile) {
  expect_error([&] { read_png_grey16(path("none.png")); }, path("none.png"),
               {"cannot open", "No such file"});
}

TEST_F(IoPng, TextFileNamedPng) {
  write_bytes(path("text.png"), "this is not an image\n");
  expect_error([&] { read_png_grey16(path("text.png")); }, path("text.png"), {"not a PNG"});
  write_bytes(path("empty.png"), "");
  expect_error([&] { read_png_grey8(path("empty.png")); }, path("empty.png"), {"not a PNG"});
}

TEST_F(IoPng, GarbageAfterSignature) {
  write_bytes(path("garbage.png"), std::string("\x89PNG\r\n\x1a\n", 8) + std::string(200, 'x'));
  expect_error([&] { read_png_grey16(path("garbage.png")); }, path("garbage.png"), {"corrupt PNG"});
}

TEST_F(IoPng, TruncatedAndBitFlipped) {
  std::vector<std::uint16_t> px(64 * 64);
  for (size_t i = 0; i < px.size(); ++i) px[i] = static_cast<std::uint16_t>(i * 7919);
  write_png_grey16(path("good.png"), 64, 64, px.data());
  const std::string good = read_file(path("good.png"));
  for (size_t keep : {size_t(12), size_t(40), good.size() / 2, good.size() - 5}) {
    write_bytes(path("cut.png"), good.substr(0, keep));
    expect_error([&] { read_png_grey16(path("cut.png")); }, path("cut.png"), {"corrupt PNG"});
  }
  write_bytes(path("cut.png"), good.substr(0, good.size() / 2));
  expect_error([&] { read_png_grey16(path("cut.png")); }, path("cut.png"), {"truncated"});
  std::string flipped = good;
  flipped[good.size() / 2] ^= 0x55;  // inside IDAT: the chunk CRC no longer matches
  write_bytes(path("flip.png"), flipped);
  expect_error([&] { read_png_grey16(path("flip.png")); }, path("flip.png"), {"corrupt PNG"});
}

// A header that claims far more pixels than the file could hold is refused before anything of
// that size is allocated; one beyond the largest side Glove reads is refused by libpng's limits.
TEST_F(IoPng, HeaderClaimingAHugeImage) {
  std::vector<std::uint16_t> px(16 * 16, 500);
  write_png_grey16(path("small.png"), 16, 16, px.data());
  const std::string good = read_file(path("small.png"));
  auto with_size = [&](std::uint32_t w, std::uint32_t h) {
    std::string b = good;  // IHDR data starts at byte 16: width, height (big-endian)
    for (int i = 0; i < 4; ++i) {
      b[16 + i] = static_cast<char>((w >> (24 - 8 * i)) & 0xff);
      b[20 + i] = static_cast<char>((h >> (24 - 8 * i)) & 0xff);
    }
    const uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(b.data() + 12), 17);
    for (int i = 0; i < 4; ++i) b[29 + i] = static_cast<char>((crc >> (24 - 8 * i)) & 0xff);
    return b;
  };
  write_bytes(path("claims.png"), with_size(8000, 8000));
  expect_error([&] { read_png_grey16(path("claims.png")); }, path("claims.png"),
               {"corrupt PNG", "claims 8000x8000 pixels"});
  // Beyond the largest side Glove reads, the message says that limit (libpng's own words were
  // "corrupt PNG: Invalid IHDR data").
  write_bytes(path("beyond.png"), with_size(30000, 100));
  expect_error([&] { read_png_grey16(path("beyond.png")); }, path("beyond.png"),
               {"is 30000x100 pixels", "at most 8192 pixels a side"});
  write_bytes(path("beyond.png"), with_size(100000, 100000));
  expect_error([&] { read_png_grey16(path("beyond.png")); }, path("beyond.png"),
               {"is 100000x100000 pixels"});
}

TEST_F(IoPng, WrongFormat) {
  std::vector<std::uint8_t> px(4 * 4 * 3, 9);
  write_png_grey8(path("g8.png"), 4, 4, px.data());
  write_png_rgb8(path("rgb.png"), 4, 4, px.data());
  std::vector<std::uint16_t> px16(16, 1000);
  write_png_grey16(path("g16.png"), 4, 4, px16.data());
  expect_error([&] { read_png_grey16(path("g8.png")); }, path("g8.png"),
               {"expected a 16-bit greyscale PNG", "got 8-bit greyscale"});
  expect_error([&] { read_png_grey16(path("rgb.png")); }, path("rgb.png"), {"got 8-bit RGB"});
  expect_error([&] { read_png_grey8(path("g16.png")); }, path("g16.png"),
               {"expected an 8-bit greyscale PNG", "got 16-bit greyscale"});
  expect_error([&] { read_png_rgb8(path("g8.png")); }, path("g8.png"),
               {"expected an 8-bit RGB PNG", "got 8-bit greyscale"});
  std::vector<std::uint8_t> rgba(4 * 4 * 4, 200);
  write_png_rgba8(path("rgba.png"), 4, 4, rgba.data());
  expect_error([&] { read_png_rgb8(path("rgba.png")); }, path("rgba.png"), {"got 8-bit RGBA"});
}

TEST_F(IoPng, FailedWriteLeavesNothingBehind) {
  std::vector<std::uint8_t> px(4, 1);
  // Directory missing: cannot create the temporary.
  const std::string missing = path("no/such/dir/x.png");
  expect_error([&] { write_png_grey8(missing, 2, 2, px.data()); }, missing, {"cannot create"});
  // Target is a directory, or a FIFO (as a device would be, a rename would replace it): refused
  // before anything is written.
  fs::create_directories(path("taken.png"));
  fs::create_directories(path("taken.png/inside"));
  expect_error([&] { write_png_grey8(path("taken.png"), 2, 2, px.data()); }, path("taken.png"),
               {"not a regular file"});
  EXPECT_FALSE(fs::exists(path("taken.png.tmp")));
  ASSERT_EQ(::mkfifo(path("fifo.png").c_str(), 0600), 0);
  expect_error([&] { write_png_grey8(path("fifo.png"), 2, 2, px.data()); }, path("fifo.png"),
               {"not a regular file"});
  EXPECT_TRUE(fs::is_fifo(path("fifo.png")));
  EXPECT_FALSE(fs::exists(path("fifo.png.tmp")));
  // A FIFO where the temporary goes: refused, not opened (that would block).
  ASSERT_EQ(::mkfifo(path("t.png.tmp").c_str(), 0600), 0);
  expect_error([&] { write_png_grey8(path("t.png"), 2, 2, px.data()); }, path("t.png"),
               {"not a regular file"});
  EXPECT_FALSE(fs::exists(path("t.png")));
  // A regular temporary a killed run left is replaced.
  write_bytes(path("u.png.tmp"), "stale");
  write_png_grey8(path("u.png"), 2, 2, px.data());
  EXPECT_EQ(read_png_grey8(path("u.png")).pixels, px);
  EXPECT_FALSE(fs::exists(path("u.png.tmp")));
  // An old file survives a failed overwrite.
  write_png_grey8(path("old.png"), 2, 2, px.data());
  expect_error([&] { write_png_grey8(path("old.png"), 0, 2, px.data()); }, path("old.png"),
               {"0x2"});
  EXPECT_EQ(read_png_grey8(path("old.png")).pixels, px);
}

// An OutputBatch stages its files: nothing changes until commit(), and a batch given up leaves
// the previous files as they were and no temporary.
TEST_F(IoPng, AnOutputBatchChangesNothingUntilItCommits) {
  const auto text = [&](const std::string& name) {
    if (!fs::exists(path(name))) return std::string("(none)");
    std::ifstream in(path(name), std::ios::binary);
    return std::string(std::istreambuf_iterator<char>(in), {});
  };
  const auto temporaries = [&] {
    int n = 0;
    for (const auto& e : fs::directory_iterator(dir_)) n += e.path().extension() == ".tmp";
    return n;
  };
  write_file_atomic(path("a.json"), "old");
  write_file_atomic(path("stale.json"), "stale");
  fs::create_directories(path("empty"));
  for (const bool commit : {false, true}) {
    {
      OutputBatch batch;
      ASSERT_EQ(OutputBatch::current(), &batch);
      write_file_atomic(path("a.json"), "new");
      write_file_atomic(path("b.json"), "first");
      write_file_atomic(path("b.json"), "second");  // written twice: the last one counts
      remove_output(path("stale.json"));
      remove_output(path("empty"), /*may_fail=*/true);
      EXPECT_EQ(text("a.json"), "old");
      EXPECT_EQ(text("b.json"), "(none)");
      EXPECT_EQ(text("stale.json"), "stale");
      if (commit) batch.commit();
    }
    EXPECT_EQ(OutputBatch::current(), nullptr);
    EXPECT_EQ(temporaries(), 0);
    EXPECT_EQ(text("a.json"), commit ? "new" : "old");
    EXPECT_EQ(text("b.json"), commit ? "second" : "(none)");
    EXPECT_EQ(text("stale.json"), commit ? "(none)" : "stale");
    EXPECT_EQ(fs::exists(path("empty")), !commit);
  }
  // Without a batch a write is in place at once.
  write_file_atomic(path("c.json"), "now");
  EXPECT_EQ(text("c.json"), "now");
}

// Folders a batch created are outputs too: given up, it removes them (those it made and that
// hold nothing else), so a failed run leaves no empty folder; committed, they stay.
TEST_F(IoPng, AnOutputBatchGivenUpRemovesTheFoldersItMade) {
  fs::create_directories(path("have"));
  for (const bool commit : {false, true}) {
    {
      OutputBatch batch;
      create_output_directories(path("have/new/deeper/"));
      create_output_directories(path("have/new/other"));
      create_output_directories(path("have"));  // was there: never removed
      write_file_atomic(path("have/new/deeper/f.json"), "x");
      create_output_directories(path("kept/sub"));
      std::ofstream(path("kept/user.txt")) << "a user's file";  // not the batch's
      EXPECT_TRUE(fs::is_directory(path("have/new/deeper")));
      if (commit) batch.commit();
    }
    EXPECT_TRUE(fs::is_directory(path("have")));
    EXPECT_EQ(fs::exists(path("have/new")), commit);
    EXPECT_EQ(fs::exists(path("have/new/deeper/f.json")), commit);
    EXPECT_EQ(fs::exists(path("have/new/other")), commit);
    EXPECT_EQ(fs::exists(path("kept/sub")), commit);
    EXPECT_TRUE(fs::exists(path("kept/user.txt")));  // and so its folder
    fs::remove_all(path("have/new"));
    fs::remove_all(path("kept"));
  }
  // A folder that cannot be made: below a plain file.
  std::ofstream(path("plain")) << "x";
  expect_error([&] { create_output_directories(path("plain/sub")); }, path("plain/sub"),
               {"cannot create the folder"});
  // One that fails halfway (as a full disk does): the folders made before the failure are the
  // batch's and go with it; the failure is a write error (exit code 3).
  fs::create_directories(path("half"));
  std::ofstream(path("half/file")) << "x";
  {
    OutputBatch batch;
    EXPECT_THROW(create_output_directories(path("half/a/b/../../file/c")), WriteError);
    EXPECT_TRUE(fs::is_directory(path("half/a/b")));
  }
  EXPECT_FALSE(fs::exists(path("half/a")));
  EXPECT_TRUE(fs::exists(path("half/file")));
  // ".." is followed as mkdir -p follows it: a and a/c are made, and a stays (it holds c).
  {
    OutputBatch batch;
    create_output_directories(path("half/a/../a/c"));
    batch.commit();
  }
  EXPECT_TRUE(fs::is_directory(path("half/a/c")));
}

TEST_F(IoPng, DepthPngToMetres) {
  const Intrinsics K = small_intrinsics(4, 3);
  std::vector<std::uint16_t> mm(12);
  for (int i = 0; i < 12; ++i) mm[i] = static_cast<std::uint16_t>(300 + 25 * i);
  mm[5] = 0;
  write_png_grey16(path("d.png"), 4, 3, mm.data());
  const DepthImage d = read_depth_png(path("d.png"), K);
  ASSERT_EQ(d.width, 4);
  ASSERT_EQ(d.height, 3);
  EXPECT_FLOAT_EQ(d.at(0, 0), 0.300f);
  EXPECT_FLOAT_EQ(d.at(3, 2), 0.575f);
  EXPECT_EQ(d.at(1, 1), 0.0f);  // missing stays missing
  Intrinsics K10 = K;
  K10.depth_unit = 0.0001;  // 0.1 mm units
  EXPECT_FLOAT_EQ(read_depth_png(path("d.png"), K10).at(0, 0), 0.0300f);
}

TEST_F(IoPng, DepthSizeMismatch) {
  std::vector<std::uint16_t> mm(12, 500);
  write_png_grey16(path("d.png"), 4, 3, mm.data());
  expect_error([&] { read_depth_png(path("d.png"), small_intrinsics(320, 240)); }, path("d.png"),
               {"4x3", "320x240"});
}

TEST_F(IoPng, DepthPngWrongBitDepth) {
  std::vector<std::uint8_t> px(12, 50);
  write_png_grey8(path("d8.png"), 4, 3, px.data());
  expect_error([&] { read_depth_png(path("d8.png"), small_intrinsics(4, 3)); }, path("d8.png"),
               {"16-bit", "8-bit"});
}

TEST_F(IoPng, WriteDepthMillimetres) {
  DepthImage d(5, 1);
  d.depth = {0.0f, kBackgroundDepth, 0.4567f, 70.0f, std::numeric_limits<float>::quiet_NaN()};
  write_depth_png_mm(path("out.png"), d);
  const Png16 png = read_png_grey16(path("out.png"));
  EXPECT_EQ(png.pixels, (std::vector<std::uint16_t>{0, 0, 457, 65535, 0}));
  const DepthImage back = read_depth_png(path("out.png"), small_intrinsics(5, 1));
  EXPECT_FLOAT_EQ(back.depth[2], 0.457f);
}

TEST_F(IoPng, NyuDepth) {
  const int w = 3, h = 2;
  std::vector<std::uint8_t> rgb(3 * w * h, 0);
  const int depth_mm[] = {0, 1, 255, 256, 1234, 65535};
  for (int i = 0; i < w * h; ++i) {
    rgb[3 * i] = 77;  // R carries nothing
    rgb[3 * i + 1] = static_cast<std::uint8_t>(depth_mm[i] >> 8);
    rgb[3 * i + 2] = static_cast<std::uint8_t>(depth_mm[i] & 0xff);
  }
  write_png_rgb8(path("nyu.png"), w, h, rgb.data());
  const DepthImage d = read_depth_nyu_png(path("nyu.png"), small_intrinsics(w, h));
  for (int i = 0; i < w * h; ++i) EXPECT_FLOAT_EQ(d.depth[i], depth_mm[i] * 0.001f) << i;
  expect_error([&] { read_depth_nyu_png(path("nyu.png"), small_intrinsics(4, 2)); },
               path("nyu.png"), {"3x2", "4x2"});
  // Read as 16-bit depth, the refusal says how to read it as NYU depth.
  expect_error([&] { read_depth_png(path("nyu.png"), small_intrinsics(w, h)); }, path("nyu.png"),
               {"got 8-bit RGB", "set \"depth_format\": \"nyu\""});
}

TEST_F(IoPng, MaskRoundTripAndChecks) {
  LabelImage m(4, 2);
  m.label = {0, 1, 255, 0, 7, 0, 0, 3};
  write_mask_png(path("m.png"), m);
  const LabelImage back = read_mask_png(path("m.png"), 4, 2);
  EXPECT_EQ(back.label, (std::vector<std::uint8_t>{0, 255, 255, 0, 255, 0, 0, 255}));
  expect_error([&] { read_mask_png(path("m.png"), 320, 240); }, path("m.png"), {"4x2", "320x240"});
  std::vector<std::uint16_t> px16(8, 1);
  write_png_grey16(path("m16.png"), 4, 2, px16.data());
  expect_error([&] { read_mask_png(path("m16.png"), 4, 2); }, path("m16.png"), {"16-bit"});
}

// A greyscale PNG of `bit_depth` 1, 2 or 4 bits a pixel (what no writer here makes), from its
// packed rows (filter byte 0 added here).
std::string packed_grey_png(int w, int h, int bit_depth, const std::vector<std::string>& rows) {
  const auto be32 = [](std::uint32_t x) {
    return std::string{static_cast<char>(x >> 24), static_cast<char>(x >> 16),
                       static_cast<char>(x >> 8), static_cast<char>(x)};
  };
  const auto chunk = [&](const std::string& type, const std::string& data) {
    const std::string body = type + data;
    const uLong crc = crc32(0L, reinterpret_cast<const Bytef*>(body.data()), body.size());
    return be32(static_cast<std::uint32_t>(data.size())) + body +
           be32(static_cast<std::uint32_t>(crc));
  };
  std::string raw;
  for (const std::string& r : rows) raw += '\0' + r;
  uLongf size = compressBound(raw.size());
  std::string z(size, '\0');
  compress(reinterpret_cast<Bytef*>(z.data()), &size, reinterpret_cast<const Bytef*>(raw.data()),
           raw.size());
  z.resize(size);
  const std::string ihdr =
      be32(w) + be32(h) + std::string{static_cast<char>(bit_depth), 0, 0, 0, 0};
  return std::string("\x89PNG\r\n\x1a\n", 8) + chunk("IHDR", ihdr) + chunk("IDAT", z) +
         chunk("IEND", "");
}

// Masks may come as 1-, 2- or 4-bit greyscale (image editors write them so): read as 8-bit,
// non-zero = hand.
TEST_F(IoPng, PackedGreyMasksAreRead) {
  // 10 x 2 at 1 bit: 1010000011 and 0000000001, packed MSB first.
  write_bytes(path("m1.png"), packed_grey_png(10, 2, 1, {"\xa0\xc0", std::string("\x00\x40", 2)}));
  EXPECT_EQ(read_mask_png(path("m1.png"), 10, 2).label,
            (std::vector<std::uint8_t>{255, 0, 255, 0, 0, 0, 0, 0, 255, 255,  //
                                       0,   0, 0,   0, 0, 0, 0, 0, 0,   255}));
  // 3 x 1 at 4 bits: 0, 15, 1.
  write_bytes(path("m4.png"), packed_grey_png(3, 1, 4, {std::string("\x0f\x10", 2)}));
  EXPECT_EQ(read_mask_png(path("m4.png"), 3, 1).label, (std::vector<std::uint8_t>{0, 255, 255}));
}

TEST_F(IoPng, Colormaps) {
  EXPECT_EQ(colormap(Colormap::kViridis, 0.0), (Rgb8{68, 1, 84}));
  EXPECT_EQ(colormap(Colormap::kViridis, 1.0), (Rgb8{253, 231, 37}));
  EXPECT_EQ(colormap(Colormap::kViridis, 7.0), colormap(Colormap::kViridis, 1.0));  // clamped
  EXPECT_EQ(colormap(Colormap::kGrey, 0.5), (Rgb8{128, 128, 128}));
  const Rgb8 lo = colormap(Colormap::kTurbo, 0.0), hi = colormap(Colormap::kTurbo, 1.0),
             mid = colormap(Colormap::kTurbo, 0.5);
  EXPECT_LT(lo.r + lo.g + lo.b, 120);  // dark blue-violet
  EXPECT_GT(hi.r, 3 * hi.b);           // dark red
  EXPECT_GT(mid.g, 200);               // bright green-yellow in the middle
  // Diverging: blue, a light grey at the middle, red; symmetric in lightness.
  const Rgb8 dlo = colormap(Colormap::kDiverging, 0.0), dhi = colormap(Colormap::kDiverging, 1.0),
             dmid = colormap(Colormap::kDiverging, 0.5);
  EXPECT_GT(dlo.b, 2 * dlo.r);
  EXPECT_GT(dhi.r, 4 * dhi.b);
  EXPECT_EQ(dmid, (Rgb8{221, 221, 221}));
  const Rgb8 q1 = colormap(Colormap::kDiverging, 0.25), q3 = colormap(Colormap::kDiverging, 0.75);
  EXPECT_GT(q1.b, q1.r);
  EXPECT_GT(q3.r, q3.b);
}

TEST_F(IoPng, ColormappedPng) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float v[4] = {0.0f, 1.0f, nan, 0.5f};
  const std::uint8_t valid[4] = {1, 1, 1, 0};
  write_colormapped_png(path("c.png"), v, 2, 2, 0.0f, 1.0f, Colormap::kViridis, kInvalidGrey,
                        valid);
  const Png8 png = read_png_rgb8(path("c.png"));
  ASSERT_EQ(png.pixels.size(), 12u);
  EXPECT_EQ(png.pixels[0], 68);   // vmin -> viridis(0)
  EXPECT_EQ(png.pixels[3], 253);  // vmax -> viridis(1)
  EXPECT_EQ(png.pixels[6], 128);  // NaN -> grey
  EXPECT_EQ(png.pixels[9], 128);  // masked out -> grey
}

TEST_F(IoPng, DepthVisualization) {
  DepthImage d(3, 1);
  d.depth = {0.0f, kBackgroundDepth, 0.5f};
  const std::vector<std::uint8_t> rgb = depth_to_rgb(d);
  for (int k = 0; k < 6; ++k) EXPECT_EQ(rgb[k], 0) << k;  // missing and background are black
  EXPECT_GT(rgb[6] + rgb[7] + rgb[8], 0);
  write_depth_visualization_png(path("v.png"), d);
  EXPECT_EQ(read_png_rgb8(path("v.png")).pixels, rgb);
}

}  // namespace
}  // namespace glove
