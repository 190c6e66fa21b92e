# The installed package: every layer's library and headers, the glove program, and a CMake
# package so that another project's find_package(Glove) gets the Glove:: targets with their
# dependencies and the compile options they must agree on (docs/architecture.md).
include(CMakePackageConfigHelpers)

# Glove::glove, every layer at once.
add_library(glove_library INTERFACE)
target_link_libraries(glove_library INTERFACE glove_report glove_track glove_calibrate glove_io
                                              glove_energy glove_solve glove_render glove_model)
glove_export(glove_library glove)

install(TARGETS glove RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
set(glove_cmake_dir ${CMAKE_INSTALL_LIBDIR}/cmake/Glove)
install(EXPORT GloveTargets NAMESPACE Glove:: DESTINATION ${glove_cmake_dir})
configure_package_config_file(${CMAKE_SOURCE_DIR}/cmake/GloveConfig.cmake.in
                              ${CMAKE_BINARY_DIR}/GloveConfig.cmake
                              INSTALL_DESTINATION ${glove_cmake_dir})
# 0.x: a minor version may change the interface.
write_basic_package_version_file(${CMAKE_BINARY_DIR}/GloveConfigVersion.cmake
                                 COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/GloveConfig.cmake ${CMAKE_BINARY_DIR}/GloveConfigVersion.cmake
        DESTINATION ${glove_cmake_dir})
# The template is compiled into glove_model: its MIT licence travels with the library.
get_filename_component(glove_template_dir ${GLOVE_HAND_GLB} DIRECTORY)
if(EXISTS ${glove_template_dir}/LICENSE.md)
  install(FILES ${glove_template_dir}/LICENSE.md DESTINATION ${CMAKE_INSTALL_DOCDIR}
          RENAME LICENSE-webxr-generic-hand.md)
endif()
