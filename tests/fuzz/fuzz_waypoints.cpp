// libFuzzer target: the waypoint CSV reader (parse_waypoints_csv), then the path through the
// points (make_trajectory of kind waypoints, inline points). Rejections are ConfigError only;
// every point accepted is finite and within +-10 km.
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string_view>

#include "ground/error.hpp"
#include "ground/trajectory_spec.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view text(reinterpret_cast<const char*>(data), size);
  try {
    ground::TrajectorySpec spec;
    spec.kind = ground::TrajectoryKind::kWaypoints;
    spec.points_m = ground::parse_waypoints_csv(text, "fuzz.csv");
    for (const auto& p : spec.points_m) {
      if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || std::fabs(p.x()) > 1e4 ||
          std::fabs(p.y()) > 1e4)
        std::abort();
    }
    if (spec.points_m.size() > 64) spec.points_m.resize(64);
    const auto traj = ground::make_trajectory(spec, nullptr);
    (void)traj->sample(traj->duration() / 2);
  } catch (const ground::ConfigError&) {
  }
  return 0;
}
