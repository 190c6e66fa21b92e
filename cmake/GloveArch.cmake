# GLOVE_ARCH -> GLOVE_MARCH, the -march value every Glove target is compiled with (empty: none).
#
# Not -march=native by default: the fits on real frames follow rounding (docs/architecture.md,
# "One instruction set, the same bits"), and a native build rounds as its machine's vector width
# has it (Eigen's reductions on AVX-512 against AVX2). A fixed level gives one binary, and so the
# same results, on every machine that runs it.
set(glove_arch_doc "Instruction set (-march): auto = x86-64-v3 where the building CPU runs it, \
else none; x86-64-v3, native, none, or any -march value of the compiler")
set(GLOVE_ARCH "auto" CACHE STRING "${glove_arch_doc}")
set_property(CACHE GLOVE_ARCH PROPERTY STRINGS auto x86-64-v3 native none)

# GLOVE_NATIVE was the option before GLOVE_ARCH (default ON). An explicit OFF, a portable build,
# keeps its meaning; ON, in every older cache, gives way to GLOVE_ARCH. Read once, then dropped.
set(glove_arch_wanted "${GLOVE_ARCH}")
if(DEFINED GLOVE_NATIVE)
  if(NOT GLOVE_NATIVE)
    set(glove_arch_wanted none)
    set(GLOVE_ARCH none CACHE STRING "${glove_arch_doc}" FORCE)
  endif()
  message(WARNING "GLOVE_NATIVE is replaced by GLOVE_ARCH; building with GLOVE_ARCH="
                  "${glove_arch_wanted} (-DGLOVE_ARCH=native for the former default)")
  unset(GLOVE_NATIVE CACHE)
endif()

if(glove_arch_wanted STREQUAL "auto")
  set(GLOVE_MARCH "")
  if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$" AND NOT CMAKE_CROSSCOMPILING)
    # Runs on the building CPU: x86-64-v3 (AVX2, FMA, BMI2, ...) only where this machine has it,
    # so that the tests built here run here.
    set(glove_probe "${CMAKE_BINARY_DIR}/glove_arch_probe.cpp")
    file(WRITE "${glove_probe}"
         "int main() { __builtin_cpu_init(); return __builtin_cpu_supports(\"x86-64-v3\") ? 0 : 1; }\n")
    try_run(glove_probe_run glove_probe_compiled "${CMAKE_BINARY_DIR}/glove_arch_probe"
            "${glove_probe}")
    if(glove_probe_compiled AND glove_probe_run EQUAL 0)
      set(GLOVE_MARCH x86-64-v3)
    endif()
  endif()
  if(NOT GLOVE_MARCH)
    message(STATUS "Glove: this CPU or compiler cannot run x86-64-v3; building for the compiler's "
                   "default instruction set (the rasterizer's scalar path)")
  endif()
elseif(glove_arch_wanted STREQUAL "none")
  set(GLOVE_MARCH "")
else()
  set(GLOVE_MARCH "${glove_arch_wanted}")
endif()
if(GLOVE_MARCH)
  message(STATUS "Glove: -march=${GLOVE_MARCH}")
  set(GLOVE_INSTRUCTION_SET "${GLOVE_MARCH}")
else()
  set(GLOVE_INSTRUCTION_SET "compiler default")
endif()
