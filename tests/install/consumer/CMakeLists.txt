# A program outside the project that links the installed codec and core through
# find_package(ground), as fmt's test/find-package-test does: built and run by
# tests/install (install_find_package) against the staged install.
cmake_minimum_required(VERSION 3.25)
project(ground_consumer LANGUAGES C CXX)
find_package(ground 0.1 REQUIRED)
add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE ground::core ground::robotlink)
