# glove_layer(<name> DEPS <targets...>): the library glove_<name> built from every .cpp in the
# calling folder. Layers list only the layers below them in DEPS. Each layer is installed with
# its headers (include/glove/<name>/) and exported as Glove::<name> (cmake/GlovePackage.cmake).
function(glove_layer name)
  cmake_parse_arguments(ARG "" "" "DEPS" ${ARGN})
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
  if(srcs)
    add_library(glove_${name} STATIC ${srcs})
    target_link_libraries(glove_${name} PUBLIC glove_common ${ARG_DEPS})
  else()
    add_library(glove_${name} INTERFACE)
    target_link_libraries(glove_${name} INTERFACE glove_common ${ARG_DEPS})
  endif()
  glove_export(glove_${name} ${name})
  install(DIRECTORY ${CMAKE_CURRENT_SOURCE_DIR}/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/glove/${name}
          FILES_MATCHING PATTERN "*.h")
endfunction()

# glove_export(<target> <name>): <target> is installed, exported as Glove::<name>, and has that
# name as an alias in the build tree too.
function(glove_export target name)
  set_target_properties(${target} PROPERTIES EXPORT_NAME ${name})
  add_library(Glove::${name} ALIAS ${target})
  install(TARGETS ${target} EXPORT GloveTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
endfunction()
