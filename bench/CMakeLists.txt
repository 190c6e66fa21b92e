find_package(benchmark REQUIRED)
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT srcs)
  return()
endif()
add_executable(glove_bench ${srcs})
target_link_libraries(glove_bench PRIVATE glove_calibrate glove_energy glove_render glove_model
                                          benchmark::benchmark_main)

# The benchmarks run once as a test, so a benchmark that breaks (an error, an exception, a
# crash) fails CI rather than waiting for the next manual run. It measures nothing: the figures
# at 0.01 s a benchmark are noise, and speed targets are read from `glove bench` (docs/benchmarks.md).
if(GLOVE_BUILD_TESTS)
  add_test(NAME bench.runs_every_benchmark COMMAND glove_bench --benchmark_min_time=0.01)
  set_tests_properties(bench.runs_every_benchmark PROPERTIES
    TIMEOUT ${GLOVE_TEST_TIMEOUT}
    # Google Benchmark 1.7 exits 0 when a benchmark calls SkipWithError; its console line says so.
    FAIL_REGULAR_EXPRESSION "ERROR OCCURRED")
endif()
