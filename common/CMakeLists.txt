add_library(glove_common INTERFACE)
target_include_directories(glove_common INTERFACE ${CMAKE_SOURCE_DIR})
