#include "model/build_info.h"

namespace glove {

int library_eigen_static_align_bytes() { return EIGEN_MAX_STATIC_ALIGN_BYTES; }

const char* library_instruction_set() {
#ifdef GLOVE_INSTRUCTION_SET
  return GLOVE_INSTRUCTION_SET;  // set by model/CMakeLists.txt
#else
  return "unknown";
#endif
}

}  // namespace glove
