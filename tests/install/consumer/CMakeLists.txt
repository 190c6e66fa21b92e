# A program outside Glove's tree that uses the installed package, as a user's project would
# (tests/install/check_install.cmake builds and runs it).
cmake_minimum_required(VERSION 3.25)
project(glove_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
find_package(Glove 0.1 REQUIRED)
add_executable(glove_consumer main.cpp)
target_link_libraries(glove_consumer PRIVATE Glove::glove)
