find_package(benchmark REQUIRED)
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT srcs)
  return()
endif()
add_executable(glove_bench ${srcs})
target_link_libraries(glove_bench PRIVATE glove_calibrate glove_energy glove_render glove_model
                                          benchmark::benchmark_main)
