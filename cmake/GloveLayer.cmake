# glove_layer(<name> DEPS <targets...>): the library glove_<name> built from every .cpp in the
# calling folder. Layers list only the layers below them in DEPS.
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
endfunction()
