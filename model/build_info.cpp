#include "model/build_info.h"

namespace glove {

int library_eigen_static_align_bytes() { return EIGEN_MAX_STATIC_ALIGN_BYTES; }

}  // namespace glove
