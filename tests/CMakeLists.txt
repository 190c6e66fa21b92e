find_package(GTest REQUIRED)
include(GoogleTest)
# One executable per tests/<layer>_<topic>_test.cpp, linked against that layer and those below it,
# so a layer's tests build and run even while an upper layer is being worked on.
set(deps_model glove_model)
set(deps_render glove_render glove_model)
set(deps_io glove_io glove_render glove_model)
set(deps_energy glove_energy glove_render glove_model)
set(deps_prior glove_energy glove_render glove_model)
set(deps_solve glove_solve)
set(deps_calibrate glove_calibrate glove_energy glove_solve glove_io glove_render glove_model)
set(deps_track glove_track glove_calibrate glove_energy glove_solve glove_io glove_render glove_model)
set(deps_report glove_report glove_track glove_calibrate glove_energy glove_solve glove_io glove_render glove_model)
set(deps_cli glove_track glove_calibrate glove_energy glove_solve glove_io glove_render glove_model)
file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cpp)
foreach(src ${srcs})
  get_filename_component(name ${src} NAME_WE)
  string(REGEX MATCH "^[a-z]+" layer ${name})
  if(NOT DEFINED deps_${layer})
    message(FATAL_ERROR "tests/${name}.cpp: name must start with a layer (model_, render_, ...)")
  endif()
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE ${deps_${layer}} GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE GLOVE_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                                             GLOVE_TEST_VERSION="${PROJECT_VERSION}"
                                             GLOVE_TEST_TEMPLATE="${GLOVE_TEMPLATE_PACKAGE}")
  if(layer STREQUAL "cli" AND TARGET glove)
    target_compile_definitions(${name} PRIVATE GLOVE_CLI="$<TARGET_FILE:glove>")
    add_dependencies(${name} glove)
  endif()
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${GLOVE_TEST_TIMEOUT})
endforeach()

# The installed package, used by a project outside the tree. Not under the sanitizers: their
# runtimes would have to be linked into the consumer as well.
if(NOT GLOVE_SANITIZE AND NOT GLOVE_SANITIZE_THREAD)
  add_test(NAME Install.ConsumerProjectUsesTheInstalledPackage
           COMMAND ${CMAKE_COMMAND} -DBUILD_DIR=${CMAKE_BINARY_DIR}
                   -DSOURCE_DIR=${CMAKE_CURRENT_SOURCE_DIR}/install/consumer
                   -DGLOVE_SOURCE_ROOT=${CMAKE_SOURCE_DIR}
                   -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/install_check -DGENERATOR=${CMAKE_GENERATOR}
                   -P ${CMAKE_CURRENT_SOURCE_DIR}/install/check_install.cmake)
  set_tests_properties(Install.ConsumerProjectUsesTheInstalledPackage
                       PROPERTIES TIMEOUT ${GLOVE_TEST_TIMEOUT})
endif()
