#include "replay_stream.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdlib>

#include <fmt/core.h>

#include "ground/error.hpp"
#include "ground/jsonconf.hpp"
#include "ground/runlog.hpp"

namespace ground::cli::replay {

RecordedCommands recorded_commands(std::span<const std::uint8_t> data, const std::string& name) {
  runlog::Parser parser(data, name);
  return recorded_commands(parser);
}

RecordedCommands recorded_commands(runlog::Parser& parser) {
  RecordedCommands rec;
  wire::Decoder dec;
  std::vector<bool> sent;  // first segment: which indices were sent
  bool end_seen = false;
  std::size_t end_index = 0;
  bool started = false;  // a START was sent in the current segment
  unsigned segment = 0;  // 0: the first segment
  auto on_frame = [&](const wire::Frame& f) {
    if (const auto* sp = std::get_if<wire::Setpoints>(&f.msg)) {
      // After a START, index 0 again is a new segment (a resume re-anchors and starts over),
      // as RunAnalyzer counts them; only the first segment's reference is kept.
      if (sp->first_index == 0 && started) {
        ++segment;
        started = false;
      }
      if (segment > 0 || sp->samples.empty()) return;
      rec.period_ms = sp->period_ms;
      const std::size_t end = sp->first_index + sp->samples.size();
      if (rec.samples.size() < end) {
        rec.samples.resize(end);
        sent.resize(end, false);
      }
      for (std::size_t i = 0; i < sp->samples.size(); ++i) {
        rec.samples[sp->first_index + i] = sp->samples[i];
        sent[sp->first_index + i] = true;
      }
      if (sp->end) {
        end_seen = true;
        end_index = end - 1;
      }
    } else if (const auto* st = std::get_if<wire::Start>(&f.msg)) {
      if (!started) {
        ++rec.segments;
        if (!rec.start_delay_ms) rec.start_delay_ms = st->delay_ms;
      }
      started = true;
    } else if (const auto* p = std::get_if<wire::SetParams>(&f.msg)) {
      rec.params = *p;
    } else if (const auto* g = std::get_if<wire::SetGains>(&f.msg)) {
      rec.gains = *g;
    } else if (const auto* stop = std::get_if<wire::Stop>(&f.msg)) {
      if (!rec.stop_decel_mps2) rec.stop_decel_mps2 = stop->decel_mps2;
    }
  };
  while (const std::optional<runlog::Record> r = parser.next()) {
    if (r->kind == runlog::RecordKind::kTx) dec.feed(r->payload, on_frame);
  }
  for (bool s : sent) rec.missing += !s;
  rec.complete = end_seen && end_index + 1 == rec.samples.size() && rec.missing == 0;
  return rec;
}

std::string restream_problem(const RecordedCommands& rec) {
  if (!rec.params) return "no SET_PARAMS was sent in the recorded run";
  if (!rec.gains) return "no SET_GAINS was sent in the recorded run";
  if (rec.samples.size() < 2)
    return "the recorded run streamed no reference (fewer than 2 setpoints)";
  if (!rec.complete) {
    if (rec.missing > 0) {
      return fmt::format(
          "the recorded reference has holes: {} of its first {} setpoints were never sent",
          rec.missing, rec.samples.size());
    }
    return fmt::format(
        "the recorded reference was not streamed to its end (the run stopped after {} setpoints, "
        "{:.2f} s of reference{})",
        rec.samples.size(), static_cast<double>(rec.samples.size() - 1) * rec.period_ms / 1000.0,
        rec.segments > 1 ? ", then resumed with a new reference" : "");
  }
  return {};
}

void check_restream_limits(const Trajectory& traj, double speed_factor, const RobotConfig& robot,
                           const std::string& source) {
  const RobotLimits& l = robot.limits;
  const double moving = 0.01 * speed_factor;  // [m/s]
  double v_max = 0, v_t = 0, a_max = 0, a_t = 0, w_max = 0, w_t = 0;
  const double end = traj.duration();
  const auto n = static_cast<long>(std::ceil(end / 1e-3 - 1e-9));
  for (long i = 0; i <= n; ++i) {
    const double t = std::min(end, static_cast<double>(i) * 1e-3);
    const RefSample r = traj.sample(t);
    const double v = r.v.norm(), acc = r.a.norm();
    if (v > v_max) {
      v_max = v;
      v_t = t;
    }
    if (acc > a_max) {
      a_max = acc;
      a_t = t;
    }
    if (v >= moving && std::fabs(r.omega) > w_max) {
      w_max = std::fabs(r.omega);
      w_t = t;
    }
  }
  auto over = [](double value, double limit) { return value > limit * (1.0 + 1e-9); };
  const std::string hint =
      speed_factor != 1.0 ? fmt::format(" at --speed {:g}", speed_factor) : std::string();
  if (over(v_max, l.max_speed_mps)) {
    throw ConfigError(fmt::format(
        "re-streamed reference{} exceeds limits.max_speed_mps: peak speed {:.4g} m/s at t = "
        "{:.3f} s (limit {} m/s in {})",
        hint, v_max, v_t, l.max_speed_mps, source));
  }
  if (over(a_max, l.max_accel_mps2)) {
    throw ConfigError(fmt::format(
        "re-streamed reference{} exceeds limits.max_accel_mps2: peak acceleration {:.4g} "
        "m/s^2 at t = {:.3f} s (limit {} m/s^2 in {})",
        hint, a_max, a_t, l.max_accel_mps2, source));
  }
  if (over(w_max, l.max_yaw_rate_radps)) {
    throw ConfigError(fmt::format(
        "re-streamed reference{} exceeds limits.max_yaw_rate_radps: peak yaw rate {:.4g} "
        "rad/s at t = {:.3f} s (limit {} rad/s in {})",
        hint, w_max, w_t, l.max_yaw_rate_radps, source));
  }
}

std::optional<double> parse_speed(const std::string& text) {
  if (text == "max") return std::nullopt;
  const std::optional<double> parsed = jsonconf::parse_decimal(text);
  if (!parsed) {
    throw ConfigError(fmt::format(
        "--speed: '{}' is not a speed: give a factor in (0, 100] (1 = as recorded) or 'max'",
        text));
  }
  const double v = *parsed;
  if (!(v > 0 && v <= 100)) {
    throw ConfigError(fmt::format(
        "--speed: {} is out of range: the factor must be in (0, 100] (1 = as recorded)", text));
  }
  return v;
}

}  // namespace ground::cli::replay
