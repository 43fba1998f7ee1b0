# ground::core: pure C++ (no Asio, no clock). Public headers in include/ground/.
ground_library(ground_core ALIAS ground::core
  SOURCES
    analysis.cpp
    config.cpp
    derived_trajectory.cpp
    gains.cpp
    jsonconf.cpp
    metrics.cpp
    plant.cpp
    runlog.cpp
    sensors.cpp
    session.cpp
    stats.cpp
    svg.cpp
    trajectory.cpp
    wire.cpp
  DEPS ground::version ground::robotlink Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json)
