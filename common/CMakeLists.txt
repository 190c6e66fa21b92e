add_library(glove_common INTERFACE)
# Includes are rooted at the source directory ("model/pose.h"); installed, at include/glove.
target_include_directories(glove_common INTERFACE $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}>
                                                  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}/glove>)
# -march (GLOVE_ARCH, cmake/GloveArch.cmake) sets Eigen's alignment of fixed-size members and with
# it the layout of Glove's structs, so every program that links Glove must be compiled with it too
# (model/build_info.h): an interface option, exported with the package.
if(GLOVE_MARCH)
  target_compile_options(glove_common INTERFACE -march=${GLOVE_MARCH})
endif()
glove_export(glove_common common)
install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/glove/common
        FILES_MATCHING PATTERN "*.h")
