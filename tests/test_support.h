#pragma once
// Shared test fixtures: a fresh temporary folder per test, and a check that a call throws a
// glove::Error about the right subject with the right words.
#include <unistd.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <string>
#include <utility>
#include <vector>

#include <gtest/gtest.h>

#include "common/error.h"
#include "io/frame_manifest.h"

namespace glove::testing_support {

// TEMP/<prefix><pid>_<test name>, created empty before each test and removed after it.
class TempDirTest : public ::testing::Test {
 protected:
  explicit TempDirTest(std::string prefix) : prefix_(std::move(prefix)) {}
  void SetUp() override {
    dir_ = std::filesystem::temp_directory_path() /
           (prefix_ + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  void TearDown() override { std::filesystem::remove_all(dir_); }
  std::string path(const std::string& name) const { return (dir_ / name).string(); }
  // Writes `text` to dir/name as bytes; returns the path.
  std::string write_text(const std::string& name, const std::string& text) const {
    std::ofstream(path(name), std::ios::binary) << text;
    return path(name);
  }
  std::filesystem::path dir_;

 private:
  std::string prefix_;
};

// The first and last column that hold a non-zero label ({width, -1} for an empty image).
inline std::pair<int, int> mask_columns(const LabelImage& m) {
  int first = m.width, last = -1;
  for (size_t p = 0; p < m.label.size(); ++p)
    if (m.label[p]) {
      first = std::min(first, int(p % m.width));
      last = std::max(last, int(p % m.width));
    }
  return {first, last};
}

// The frame's depth and mask moved `shift` pixels to the right; the columns it frees show the
// wall at `wall_m` and no hand.
inline void shift_frame_right(LoadedFrame& f, int shift, float wall_m) {
  const int W = f.depth.width, H = f.depth.height;
  for (int v = 0; v < H; ++v)
    for (int u = W - 1; u >= 0; --u) {
      const int s = u - shift;
      f.depth.at(u, v) = s >= 0 ? f.depth.at(s, v) : wall_m;
      f.mask->label[size_t(v) * W + u] = s >= 0 ? f.mask->label[size_t(v) * W + s] : 0;
    }
}

// The real frames of ../shared/data/hadjust-user1 (third-party data, never in the repository).
inline const std::string kHadjustDir = GLOVE_SOURCE_DIR "/../shared/data/hadjust-user1";
// Why a test of them must skip ("" when they are there): the folder and the file looked for.
inline std::string hadjust_absent() {
  if (std::filesystem::exists(kHadjustDir + "/intrinsics.json")) return "";
  return kHadjustDir +
         "/intrinsics.json is absent (third-party real frames, see README.md): " + "skipped";
}

// f() must throw a glove::Error whose subject is `subject` and whose message has every part.
template <typename F>
void expect_error(F&& f, const std::string& subject, const std::vector<std::string>& parts) {
  try {
    f();
    ADD_FAILURE() << "no glove::Error thrown; expected one about " << subject;
  } catch (const Error& e) {
    EXPECT_EQ(e.subject(), subject) << e.what();
    for (const auto& part : parts)
      EXPECT_NE(std::string(e.what()).find(part), std::string::npos)
          << "message \"" << e.what() << "\" lacks \"" << part << "\"";
  }
}

}  // namespace glove::testing_support
