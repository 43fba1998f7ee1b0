# The ground executable: main.cpp plus one cmd_*.cpp per subcommand (each registers itself
# with GROUND_COMMAND, see command.hpp).
file(GLOB CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(ground ${CLI_SOURCES})
target_link_libraries(ground PRIVATE ground_io ground_emu ground_core ground_version
                      CLI11::CLI11 spdlog::spdlog fmt::fmt)
ground_cxx_target(ground)
set_target_properties(ground PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# Config files named by their default relative path (config/robot.json) are found in the
# source tree when the tool runs from elsewhere.
target_compile_definitions(ground PRIVATE GROUND_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
