# ground::core: pure C++ (no Asio, no clock). Public headers in include/ground/.
ground_library(ground_core ALIAS ground::core
  SOURCES
    analysis.cpp
    config.cpp
    derived_trajectory.cpp
    gains.cpp
    input_file.cpp
    jsonconf.cpp
    live_feed.cpp
    mcap.cpp
    mcap_export.cpp
    metrics.cpp
    motor_driver.cpp
    path.cpp
    path_trajectory.cpp
    plant.cpp
    plant_hybrid.cpp
    plant_hybrid_events.cpp
    plant_reduced.cpp
    runlog.cpp
    sensors.cpp
    session.cpp
    session_config.cpp
    session_budget.cpp
    session_link_meter.cpp
    session_output.cpp
    session_requests.cpp
    session_resume.cpp
    session_setpoint_stream.cpp
    session_stop.cpp
    stats.cpp
    svg.cpp
    trajectory_checks.cpp
    trajectory_spec.cpp
    wire.cpp
  DEPS ground::version ground::robotlink Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json
       Boost::headers)
