# ground_core: pure C++ (no Asio, no clock). Public headers in include/ground/.
file(GLOB CORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
ground_library(ground_core SOURCES ${CORE_SOURCES}
  DEPS ground_version robotlink Eigen3::Eigen fmt::fmt nlohmann_json::nlohmann_json Boost::headers)
