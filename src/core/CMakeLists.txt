# ground::core: pure C++ (no Asio, no clock). Public headers in include/ground/.
ground_library(ground_core ALIAS ground::core
  SOURCES
    analysis.cpp
    config.cpp
    derived_trajectory.cpp
    gains.cpp
    jsonconf.cpp
    metrics.cpp
    path.cpp
    path_trajectory.cpp
    plant.cpp
    runlog.cpp
    sensors.cpp
    session.cpp
    stats.cpp
    svg.cpp
    trajectory_checks.cpp
    trajectory_spec.cpp
    wire.cpp
  DEPS ground::version ground::robotlink Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json
       Boost::headers)
