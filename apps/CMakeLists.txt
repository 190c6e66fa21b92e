file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
if(NOT srcs)
  return()
endif()
add_executable(glove ${srcs})
target_link_libraries(glove PRIVATE glove_report glove_track glove_calibrate glove_io glove_energy
                                    glove_render glove_model CLI11::CLI11)
target_compile_definitions(glove PRIVATE GLOVE_VERSION="${PROJECT_VERSION}"
                                         GLOVE_TEMPLATE_PACKAGE="${GLOVE_TEMPLATE_PACKAGE}")
