#pragma once
// Whole-file reads and atomic writes, shared by every io format: a failed write leaves any
// previous file untouched and no half-written output behind.
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace glove {

// The file's bytes. Throws glove::Error(path, ...) if it is missing or unreadable.
std::string read_file(const std::string& path);

// Writes `bytes` to "<path>.tmp", then renames it over `path`. Throws glove::WriteError(path, ...)
// (and removes the temporary) if the write or the rename fails; glove::Error(path, ...) if the
// temporary cannot be created (no such folder) or a folder, a device or a FIFO is where the file
// or its temporary goes. While an OutputBatch is open on this thread the rename waits
// for its commit().
void write_file_atomic(const std::string& path, std::string_view bytes);

// Removes a previous run's output file (or, with `may_fail`, a folder that may not be empty): now,
// or at the commit of the OutputBatch open on this thread. Throws glove::WriteError naming the
// file when it cannot be removed (and may_fail is false).
void remove_output(const std::string& path, bool may_fail = false);

// Creates folder `dir` and its missing parents. While an OutputBatch is open on this thread, the
// folders it created are removed again (those left empty) when the batch ends without commit(),
// so a failed run leaves no empty folder of its own behind. Throws glove::WriteError(dir, ...)
// when it cannot create one (exit code 3, as for any write that fails).
void create_output_directories(const std::string& dir);
// A command's outputs as one change: files written while it is open on this thread are staged
// (written completely as "<path>.tmp") and renamed into place only by commit(), after the removals
// asked for with remove_at_commit. A run that fails before commit (a full disk, an error in a
// later step) leaves every file of a previous run as it was and no temporary behind. The renames
// cannot fail for lack of space; they happen in the order the files were written, so a file
// written last (a command's marker) appears last.
class OutputBatch {
 public:
  OutputBatch();
  ~OutputBatch();  // without commit(): removes the staged temporaries
  OutputBatch(const OutputBatch&) = delete;
  OutputBatch& operator=(const OutputBatch&) = delete;

  // The batch open on this thread, or nullptr.
  static OutputBatch* current();
  // Removes `path` (if it is there) at commit(), before the staged files are renamed; a failure
  // is an error unless `may_fail` (a folder removed only when empty).
  void remove_at_commit(const std::string& path, bool may_fail = false);
  // Renames every staged file into place. Throws glove::WriteError naming a file it cannot
  // rename or remove.
  void commit();

 private:
  friend void write_file_atomic(const std::string& path, std::string_view bytes);
  friend void create_output_directories(const std::string& dir);
  void stage(const std::string& tmp, const std::string& path);

  std::vector<std::pair<std::string, std::string>> staged_;  // (temporary, destination)
  std::vector<std::pair<std::string, bool>> removals_;       // (path, may fail)
  std::vector<std::string> created_dirs_;                    // in the order created
  OutputBatch* outer_ = nullptr;
  bool done_ = false;
};

}  // namespace glove
