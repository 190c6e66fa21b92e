cmake_minimum_required(VERSION 3.25)
project(glove VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)

include(cmake/GloveArch.cmake)
option(GLOVE_SANITIZE "Build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(GLOVE_SANITIZE_THREAD "Build with ThreadSanitizer (not with GLOVE_SANITIZE)" OFF)
option(GLOVE_BUILD_TESTS "Build the GoogleTest suite" ON)
option(GLOVE_BUILD_BENCH "Build the Google Benchmark programs" ON)
# Per test, in seconds; the sanitizer preset raises it (its tests run several times slower).
set(GLOVE_TEST_TIMEOUT 300 CACHE STRING "CTest timeout of each test, seconds")
# The npm package the hand template comes from (scripts/setup installs exactly this version).
set(GLOVE_TEMPLATE_PACKAGE "@webxr-input-profiles/assets@1.0.20")
set(GLOVE_HAND_GLB "${CMAKE_SOURCE_DIR}/.deps/webxr-generic-hand/right.glb"
    CACHE FILEPATH "right.glb of ${GLOVE_TEMPLATE_PACKAGE} (installed by scripts/setup)")

find_package(Eigen3 3.4 REQUIRED NO_MODULE)
find_package(TinyGLTF REQUIRED)
find_package(PNG REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(OpenMP REQUIRED)

add_compile_options(-Wall -Wextra -Wpedantic)
# GCC 12 reports false positives inside Eigen's AVX-512 paths.
if(CMAKE_CXX_COMPILER_ID STREQUAL "GNU")
  add_compile_options(-Wno-maybe-uninitialized)
endif()
if(GLOVE_SANITIZE)
  # GCC's "undefined" leaves out float-cast-overflow (a NaN or 1e30 cast to int).
  add_compile_options(-fsanitize=address,undefined,float-cast-overflow -fno-omit-frame-pointer
                      -fno-sanitize-recover=undefined,float-cast-overflow)
  add_link_options(-fsanitize=address,undefined,float-cast-overflow)
endif()
if(GLOVE_SANITIZE_THREAD)
  if(GLOVE_SANITIZE)
    message(FATAL_ERROR "GLOVE_SANITIZE_THREAD and GLOVE_SANITIZE cannot be combined")
  endif()
  add_compile_options(-fsanitize=thread)
  add_link_options(-fsanitize=thread)
endif()

if(NOT EXISTS "${GLOVE_HAND_GLB}")
  message(FATAL_ERROR "Hand template not found at ${GLOVE_HAND_GLB}. Run scripts/setup first "
                      "(it installs ${GLOVE_TEMPLATE_PACKAGE}), or set GLOVE_HAND_GLB.")
endif()

# One library per layer; each layer links only the layers below it:
#   common <- model <- render <- {io, energy} <- calibrate <- track <- report <- apps, with solve (generic,
#   Eigen only) below calibrate. See docs/architecture.md.
include(GNUInstallDirs)
include(cmake/GloveLayer.cmake)
include_directories(${CMAKE_SOURCE_DIR})
add_subdirectory(common)
add_subdirectory(model)
add_subdirectory(render)
add_subdirectory(io)
add_subdirectory(energy)
add_subdirectory(solve)
add_subdirectory(calibrate)
add_subdirectory(track)
add_subdirectory(report)
add_subdirectory(apps)
# `cmake --install` and find_package(Glove): docs/architecture.md, "Using Glove as a library".
include(cmake/GlovePackage.cmake)

if(GLOVE_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(GLOVE_BUILD_BENCH)
  add_subdirectory(bench)
endif()
