#include "io/file.h"

#include <fcntl.h>
#include <unistd.h>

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
  namespace fs = std::filesystem;
  const std::string tmp = path + ".tmp";
  std::error_code ec;
  // The rename would put a regular file in place of a device or a FIFO (as root, of /dev/null
  // itself). A symbolic link is replaced as a link, its target left alone.
  const fs::file_status at = fs::symlink_status(path, ec);
  if (!ec && fs::exists(at) && !fs::is_regular_file(at) && !fs::is_symlink(at))
    throw Error(path, "is in the way of an output file (not a regular file); nothing written");
  // The temporary is created afresh (O_EXCL: never through a link, never into a FIFO, where the
  // open would block, or a device); a regular one a crashed run left is replaced.
  const fs::file_status tmp_at = fs::symlink_status(tmp, ec);
  if (!ec && fs::exists(tmp_at)) {
    if (!fs::is_regular_file(tmp_at))
      throw Error(path, "cannot create " + tmp + ": it exists and is not a regular file");
    fs::remove(tmp, ec);
  }
  const int fd = ::open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0) throw Error(path, "cannot create " + tmp + ": " + errno_text());
  std::FILE* f = ::fdopen(fd, "wb");
  if (!f) {
    const std::string why = errno_text();
    ::close(fd);
    fs::remove(tmp, ec);
    throw Error(path, "cannot create " + tmp + ": " + why);
  }
  bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  std::string problem = ok ? "" : "write failed: " + errno_text();
  // fclose flushes, so a full disk may only show up here.
  if (std::fclose(f) != 0 && ok) {
    ok = false;
    problem = "write failed: " + errno_text();
  }
  if (ok && OutputBatch::current()) {
    OutputBatch::current()->stage(tmp, path);
    return;
  }
  if (ok) {
    std::filesystem::rename(tmp, path, ec);
    if (ec) {
      ok = false;
      problem = "cannot rename " + tmp + " to it: " + ec.message();
    }
  }
  if (!ok) {
    std::filesystem::remove(tmp, ec);
    throw WriteError(path, problem);
  }
}

namespace {
thread_local OutputBatch* open_batch = nullptr;
}  // namespace

OutputBatch::OutputBatch() : outer_(open_batch) { open_batch = this; }

OutputBatch::~OutputBatch() {
  open_batch = outer_;
  if (done_) return;
  std::error_code ec;
  for (const auto& [tmp, path] : staged_) std::filesystem::remove(tmp, ec);
  // Deepest first; a folder that holds anything (a user's file) stays.
  for (auto it = created_dirs_.rbegin(); it != created_dirs_.rend(); ++it)
    std::filesystem::remove(*it, ec);
}

void create_output_directories(const std::string& dir) {
  namespace fs = std::filesystem;
  std::error_code ec;
  // One folder at a time, along the path as given ("a/b/../c" makes a, a/b and a/c, as mkdir -p
  // does; a link among them is followed), each registered as soon as it exists, so a failure
  // halfway (a full disk) leaves none of them behind.
  OutputBatch* batch = OutputBatch::current();
  fs::path p;
  for (const fs::path& part : fs::path(dir)) {
    p /= part;
    if (part.empty() || part == "." || part == ".." || p == p.root_path()) continue;
    if (fs::exists(fs::symlink_status(p, ec))) continue;
    if (!fs::create_directory(p, ec) && ec)
      throw WriteError(dir, "cannot create the folder " + p.string() + ": " + ec.message());
    if (batch) batch->created_dirs_.push_back(p.string());
  }
  if (!fs::is_directory(dir, ec)) throw WriteError(dir, "cannot create the folder: not a folder");
}

OutputBatch* OutputBatch::current() { return open_batch; }

void OutputBatch::stage(const std::string& tmp, const std::string& path) {
  // Written twice: the second write replaced the temporary; it is renamed once.
  for (const auto& s : staged_)
    if (s.first == tmp) return;
  staged_.emplace_back(tmp, path);
}

void OutputBatch::remove_at_commit(const std::string& path, bool may_fail) {
  removals_.emplace_back(path, may_fail);
}

void remove_output(const std::string& path, bool may_fail) {
  if (OutputBatch* b = OutputBatch::current()) {
    b->remove_at_commit(path, may_fail);
    return;
  }
  std::error_code ec;
  std::filesystem::remove(path, ec);
  if (ec && !may_fail)
    throw WriteError(path, "cannot remove the previous run's file: " + ec.message());
}

void OutputBatch::commit() {
  namespace fs = std::filesystem;
  std::error_code ec;
  for (const auto& [p, may_fail] : removals_) {
    fs::remove(p, ec);
    if (ec && !may_fail)
      throw WriteError(p, "cannot remove the previous run's file: " + ec.message());
  }
  for (size_t i = 0; i < staged_.size(); ++i) {
    fs::rename(staged_[i].first, staged_[i].second, ec);
    if (ec) {
      // What is renamed stays; the rest is removed with its temporaries by the destructor.
      staged_.erase(staged_.begin(), staged_.begin() + static_cast<std::ptrdiff_t>(i));
      throw WriteError(staged_.front().second,
                       "cannot rename " + staged_.front().first + " to it: " + ec.message());
    }
  }
  done_ = true;
}

}  // namespace glove
