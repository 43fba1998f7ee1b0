# The ground executable: main.cpp, one cmd_*.cpp per subcommand (each registers itself with
# GROUND_COMMAND, see command.hpp), and what the subcommands share.
add_executable(ground
  main.cpp
  cmd_bench.cpp
  bench_mc.cpp        # ground bench --monte-carlo, --merge
  bench_run.cpp       # one bench run on the emulator's truth
  loop_check.cpp      # the closed loop in discrete time, identified on the emulator
  mcap_compression.cpp  # --mcap-compression: zstd chunks (libzstd)
  cmd_completion.cpp
  cmd_config.cpp
  cmd_emu.cpp
  cmd_gains.cpp
  cmd_identify.cpp    # ground identify, ground calibrate
  cmd_ports.cpp
  cmd_replay.cpp
  cmd_traj.cpp
  cmd_tune.cpp
  cmd_tx.cpp
  options.cpp         # the options several subcommands share, one definition each
  output_file.cpp     # --csv, --svg, --plot: temporary file and rename
  progress.cpp        # the progress bar of bench --monte-carlo and tune
  resolve.cpp         # config files and scenario names, found from any directory
  replay_plot.cpp
  replay_report.cpp
  replay_stream.cpp
  report.cpp
  run.cpp
  traj_options.cpp
  tune.cpp            # ground tune's search (NLopt)
  view.cpp)           # --view: the live view (page, feed, replay player)
target_link_libraries(ground PRIVATE ground::io ground::emu_rt ground::emu ground::ident ground::core
                      ground::version ground::diag CLI11::CLI11 fmt::fmt PkgConfig::NLOPT_CXX
                      PkgConfig::ZSTD)
ground_cxx_target(ground)
ground_precompile(ground <CLI/CLI.hpp> <nlohmann/json.hpp> <fmt/format.h> <ground/io/asio.hpp>)
set_target_properties(ground PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR})
# The config search's last directory, <prefix>/share/ground, relative to the binary's
# directory (resolve.cpp): no path of the source or build tree is compiled in.
include(GNUInstallDirs)
file(RELATIVE_PATH ground_data_from_bin /opt/x/${CMAKE_INSTALL_BINDIR}
     /opt/x/${CMAKE_INSTALL_DATADIR}/ground)
target_compile_definitions(ground PRIVATE GROUND_DATA_FROM_BIN="${ground_data_from_bin}")

# view_page.cpp: the live view's page (view.html) compiled in.
set(ground_view_page ${CMAKE_CURRENT_BINARY_DIR}/view_page.cpp)
add_custom_command(OUTPUT ${ground_view_page}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${CMAKE_CURRENT_SOURCE_DIR}/view.html
          -DOUTPUT=${ground_view_page} -DSYMBOL=view_page
          -P ${PROJECT_SOURCE_DIR}/scripts/cmake/embed_text.cmake
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/view.html ${PROJECT_SOURCE_DIR}/scripts/cmake/embed_text.cmake
  COMMENT "" VERBATIM)
target_sources(ground PRIVATE ${ground_view_page})

# build_info.cpp: the git commit and build type for `ground --version`, rewritten at every
# build only when they change (scripts/cmake/build_info.cmake).
set(ground_build_info ${CMAKE_CURRENT_BINARY_DIR}/build_info.cpp)
add_custom_target(ground_build_info
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${ground_build_info}
          -DBUILD_TYPE=${CMAKE_BUILD_TYPE} -P ${PROJECT_SOURCE_DIR}/scripts/cmake/build_info.cmake
  BYPRODUCTS ${ground_build_info}
  COMMENT "" VERBATIM)
target_sources(ground PRIVATE ${ground_build_info})
target_include_directories(ground PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
add_dependencies(ground ground_build_info)
