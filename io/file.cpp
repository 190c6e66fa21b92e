#include "io/file.h"

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <memory>

#include "common/error.h"
#include "common/limits.h"

namespace glove {
namespace {

struct FileCloser {
  void operator()(std::FILE* f) const { std::fclose(f); }
};
using FilePtr = std::unique_ptr<std::FILE, FileCloser>;

std::string errno_text() { return std::strerror(errno); }

}  // namespace

std::string read_file(const std::string& path) {
  if (path.empty()) throw Error("(empty path)", "no file named: an option was given \"\"");
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec)) throw Error(path, "is a directory, not a file");
  const std::filesystem::file_status st = std::filesystem::status(path, ec);
  // A device or FIFO (/dev/zero, a pipe) would be read without end, or block.
  if (!ec && std::filesystem::exists(st) && !std::filesystem::is_regular_file(st))
    throw Error(path, "is not a regular file");
  if (!ec && std::filesystem::is_regular_file(st)) {
    const auto size = std::filesystem::file_size(path, ec);
    if (!ec && size > static_cast<std::uintmax_t>(kMaxInputFileBytes))
      throw Error(path, "is " + std::to_string(size) + " bytes, more than the " +
                            std::to_string(kMaxInputFileBytes) + " an input file may have");
  }
  FilePtr f(std::fopen(path.c_str(), "rb"));
  if (!f) throw Error(path, "cannot open for reading: " + errno_text());
  std::string bytes;
  char buf[1 << 16];
  size_t got;
  while ((got = std::fread(buf, 1, sizeof buf, f.get())) > 0) {
    bytes.append(buf, got);
    if (bytes.size() > static_cast<size_t>(kMaxInputFileBytes))  // grew while being read
      throw Error(path, "is more than the " + std::to_string(kMaxInputFileBytes) +
                            " bytes an input file may have");
  }
  if (std::ferror(f.get())) throw Error(path, "read failed: " + errno_text());
  return bytes;
}

void write_file_atomic(const std::string& path, std::string_view bytes) {
  const std::string tmp = path + ".tmp";
  std::FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw Error(path, "cannot create " + tmp + ": " + errno_text());
  bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  std::string problem = ok ? "" : "write failed: " + errno_text();
  // fclose flushes, so a full disk may only show up here.
  if (std::fclose(f) != 0 && ok) {
    ok = false;
    problem = "write failed: " + errno_text();
  }
  std::error_code ec;
  if (ok) {
    std::filesystem::rename(tmp, path, ec);
    if (ec) {
      ok = false;
      problem = "cannot rename " + tmp + " to it: " + ec.message();
    }
  }
  if (!ok) {
    std::filesystem::remove(tmp, ec);
    throw Error(path, problem);
  }
}

}  // namespace glove
