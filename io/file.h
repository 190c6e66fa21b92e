#pragma once
// Whole-file reads and atomic writes, shared by every io format: a failed write leaves any
// previous file untouched and no half-written output behind.
#include <string>
#include <string_view>

namespace glove {

// The file's bytes. Throws glove::Error(path, ...) if it is missing or unreadable.
std::string read_file(const std::string& path);

// Writes `bytes` to "<path>.tmp", then renames it over `path`. Throws glove::Error(path, ...)
// (and removes the temporary) if any step fails.
void write_file_atomic(const std::string& path, std::string_view bytes);

}  // namespace glove
