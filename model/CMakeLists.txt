glove_layer(model DEPS Eigen3::Eigen TinyGLTF::TinyGLTF OpenMP::OpenMP_CXX)
set_source_files_properties(build_info.cpp PROPERTIES COMPILE_DEFINITIONS
                            "GLOVE_INSTRUCTION_SET=\"${GLOVE_INSTRUCTION_SET}\"")
# The template glb is compiled into the library, so `glove demo` needs no files at run time.
set(embedded ${CMAKE_CURRENT_BINARY_DIR}/embedded_template.cpp)
add_custom_command(
  OUTPUT ${embedded}
  COMMAND ${CMAKE_COMMAND} -DIN=${GLOVE_HAND_GLB} -DOUT=${embedded}
          -P ${CMAKE_SOURCE_DIR}/cmake/EmbedFile.cmake
  DEPENDS ${GLOVE_HAND_GLB} ${CMAKE_SOURCE_DIR}/cmake/EmbedFile.cmake
  COMMENT "Embedding the hand template ${GLOVE_HAND_GLB}")
target_sources(glove_model PRIVATE ${embedded})
