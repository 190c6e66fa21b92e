#pragma once
// How the library was compiled, where a program that links it must agree (docs/architecture.md,
// "Using Glove as a library"). Eigen aligns fixed-size members to what the instruction set wants
// (64 bytes with -march=native on an AVX-512 machine, 32 with x86-64-v3, 16 on plain x86-64), and
// that alignment sets the layout of Glove's structs: a program compiled with other flags reads
// them wrongly.
// The installed package's targets carry the flags, so CMake users agree by construction.
#include <string>

#include <Eigen/Core>

namespace glove {

// EIGEN_MAX_STATIC_ALIGN_BYTES as the library was compiled.
int library_eigen_static_align_bytes();
// The -march the library was compiled with (GLOVE_ARCH: "x86-64-v3" by default), or "compiler
// default". Results are reproducible to the bit between builds that agree on it (and on the
// compiler and standard library), docs/architecture.md.
const char* library_instruction_set();

// Empty when the calling translation unit was compiled with the library's Eigen alignment;
// otherwise what differs and how to mend it.
inline std::string check_build_agrees_with_library() {
  const int library = library_eigen_static_align_bytes();
  if (library == EIGEN_MAX_STATIC_ALIGN_BYTES) return {};
  return "Glove was compiled with Eigen's static alignment at " + std::to_string(library) +
         " bytes, this program at " + std::to_string(EIGEN_MAX_STATIC_ALIGN_BYTES) +
         ": compile it with the library's flags (link the Glove:: targets of its CMake package, "
         "which carry them), or build Glove with -DGLOVE_ARCH=none";
}

}  // namespace glove
