# The ground executable: main.cpp, one cmd_*.cpp per subcommand (each registers itself with
# GROUND_COMMAND, see command.hpp), and what the subcommands share.
add_executable(ground
  main.cpp
  cmd_bench.cpp
  bench_mc.cpp        # ground bench --monte-carlo, --merge
  bench_run.cpp       # one bench run on the emulator's truth
  cmd_emu.cpp
  cmd_gains.cpp
  cmd_ports.cpp
  cmd_replay.cpp
  cmd_traj.cpp
  cmd_tx.cpp
  options.cpp         # the options several subcommands share, one definition each
  resolve.cpp         # config files and scenario names, found from any directory
  replay_plot.cpp
  replay_report.cpp
  replay_stream.cpp
  report.cpp
  run.cpp
  traj_options.cpp)
target_link_libraries(ground PRIVATE ground::io ground::emu_rt ground::emu ground::core
                      ground::version CLI11::CLI11 fmt::fmt)
ground_cxx_target(ground)
set_target_properties(ground PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# Config files named by their default relative path (config/robot.json) are found in the
# source tree when the tool runs from elsewhere (resolve.cpp).
target_compile_definitions(ground PRIVATE GROUND_CONFIG_DIR="${PROJECT_SOURCE_DIR}/config")
