#include "ground/live_feed.hpp"

#include <cmath>
#include <utility>

#include <fmt/core.h>

#include "robotlink/messages.h"

namespace ground {
namespace {

// Numbers rounded to what the page can show (1 µm, 1 µs): shorter messages, same picture.
double r6(double v) {
  return std::round(v * 1e6) / 1e6;
}
double r3(double v) {
  return std::round(v * 1e3) / 1e3;
}

const char* state_name(std::uint8_t s) {
  switch (s) {
    case RL_ST_IDLE:
      return "idle";
    case RL_ST_READY:
      return "ready";
    case RL_ST_ARMED:
      return "armed";
    case RL_ST_RUNNING:
      return "running";
    case RL_ST_STOPPING:
      return "stopping";
    case RL_ST_STOPPED:
      return "stopped";
    case RL_ST_ESTOP:
      return "estop";
    default:
      return "?";
  }
}

nlohmann::json flag_names(std::uint16_t f) {
  static constexpr std::pair<std::uint16_t, const char*> kFlags[] = {
      {RL_TF_PARAMS_OK, "params_ok"},    {RL_TF_GAINS_OK, "gains_ok"},
      {RL_TF_SATURATED, "saturated"},    {RL_TF_UNDERRUN, "underrun"},
      {RL_TF_WATCHDOG, "watchdog"},      {RL_TF_TRAJ_DONE, "traj_done"},
      {RL_TF_CTRL_KANAYAMA, "kanayama"}, {RL_TF_INS_OK, "ins_ok"},
      {RL_TF_SESSION, "session"}};
  nlohmann::json out = nlohmann::json::array();
  for (const auto& [bit, name] : kFlags)
    if (f & bit) out.push_back(name);
  return out;
}

}  // namespace

LiveFeed::LiveFeed(Options options) : opt_(options) {}

void LiveFeed::set_info(nlohmann::json info) {
  info_ = std::move(info);
  ++generation_;  // info goes only in full updates
  changed();
}

void LiveFeed::set_reference(std::vector<std::array<double, 2>> path) {
  for (auto& p : path) p = {r6(p[0]), r6(p[1])};
  if (path == reference_) return;
  reference_ = std::move(path);
  ++reference_version_;
  changed();
}

void LiveFeed::on_point(const TelemetryPoint& p) {
  const wire::Telemetry& tm = p.tm;
  now_ = {{"t", r6(p.t_s)},
          {"traj_t", r3(tm.traj_time_s)},
          {"x", r6(tm.x)},
          {"y", r6(tm.y)},
          {"theta", r6(tm.theta)},
          {"v", r6(tm.v)},
          {"omega", r6(tm.omega)},
          {"wheel_left", r6(tm.wheel_rate_left)},
          {"wheel_right", r6(tm.wheel_rate_right)},
          {"volts_left", r6(tm.volts_left)},
          {"volts_right", r6(tm.volts_right)},
          {"err", p.has_ref ? nlohmann::json(r6(p.err_m)) : nlohmann::json()},
          {"robot_err", r6(std::hypot(tm.err_x, tm.err_y))},
          {"state", state_name(tm.state)},
          {"flags", flag_names(tm.flags)}};
  changed();
  // (1 µs of slack: 50 Hz telemetry 20 ms apart is kept at a 20 ms interval, rounding or not.)
  if (!points_.empty() && p.t_s - points_.back().t < opt_.min_point_interval_s - 1e-6 &&
      p.t_s >= points_.back().t)
    return;
  points_.push_back({r6(p.t_s), r6(p.cx), r6(p.cy), r6(p.ref_x), r6(p.ref_y), r6(p.err_m), r6(tm.v),
                     r6(tm.omega), r6(tm.volts_left), r6(tm.volts_right), p.has_ref});
  if (points_.size() > opt_.max_points) {
    // Every other point goes (a run of hours): clients start over from the thinned history.
    std::size_t j = 0;
    for (std::size_t i = 0; i < points_.size(); i += 2) points_[j++] = points_[i];
    points_.resize(j);
    ++generation_;
  }
}

void LiveFeed::on_event(const RunEvent& e) {
  if (opt_.robot_events_in_notes && e.kind == "robot_event") return;
  events_.push_back({r6(e.t_s), e.kind, e.text});
  ++events_added_;
  if (events_.size() > opt_.max_events) events_.erase(events_.begin());
  changed();
}

void LiveFeed::note(double t_s, std::string_view level, std::string_view text) {
  events_.push_back({r6(t_s), fmt::format("note_{}", level), std::string(text)});
  ++events_added_;
  if (events_.size() > opt_.max_events) events_.erase(events_.begin());
  changed();
}

void LiveFeed::set_phase(std::string_view phase) {
  if (phase == phase_) return;
  phase_ = phase;
  changed();
}

void LiveFeed::set_link(const LiveLink& l) {
  nlohmann::json j = {{"rtt_ms", l.rtt_ms ? nlohmann::json(r3(*l.rtt_ms)) : nlohmann::json()},
                      {"buffer_fill", l.buffer_fill},
                      {"buffer_capacity", l.buffer_capacity},
                      {"crc_errors", l.crc_errors},
                      {"framing_errors", l.framing_errors},
                      {"lost_frames", l.lost_frames},
                      {"resent_samples", l.resent_samples},
                      {"rx_bytes", l.rx_bytes},
                      {"tx_bytes", l.tx_bytes}};
  if (j == link_) return;
  link_ = std::move(j);
  changed();
}

void LiveFeed::set_outcome(std::string_view outcome, std::string_view text, int exit_code) {
  outcome_ = {{"outcome", outcome}, {"text", text}, {"exit_code", exit_code}};
  changed();
}

void LiveFeed::set_playback(nlohmann::json playback) {
  if (playback == playback_) return;
  playback_ = std::move(playback);
  changed();
}

void LiveFeed::reset() {
  points_.clear();
  events_.clear();
  events_added_ = 0;
  now_ = nullptr;
  link_ = nlohmann::json::object();
  outcome_ = nullptr;
  ++generation_;
  changed();
}

std::string LiveFeed::update(Cursor& c) {
  const bool full = c.generation != generation_;
  if (!full && c.version == version_) return {};
  if (full) c = Cursor{generation_, 0, 0, 0, 0};
  nlohmann::json m = {{"type", "update"}, {"full", full}};
  if (full) m["info"] = info_;
  if (full || c.reference_version != reference_version_) {
    nlohmann::json ref = nlohmann::json::array();
    for (const auto& p : reference_) ref.push_back({p[0], p[1]});
    m["reference"] = std::move(ref);
  }
  nlohmann::json pts = nlohmann::json::array();
  for (std::size_t i = c.points; i < points_.size(); ++i) {
    const Point& p = points_[i];
    if (p.has_ref)
      pts.push_back({p.t, p.cx, p.cy, p.rx, p.ry, p.err, p.v, p.omega, p.vl, p.vr});
    else
      pts.push_back({p.t, p.cx, p.cy, nullptr, nullptr, nullptr, p.v, p.omega, p.vl, p.vr});
  }
  m["points"] = std::move(pts);
  nlohmann::json evs = nlohmann::json::array();
  // The events the client lacks that are still kept (older ones dropped beyond max_events).
  const std::uint64_t missing = events_added_ - c.events;
  const std::size_t from =
      missing >= events_.size() ? 0 : events_.size() - static_cast<std::size_t>(missing);
  for (std::size_t i = from; i < events_.size(); ++i)
    evs.push_back({{"t", events_[i].t}, {"kind", events_[i].kind}, {"text", events_[i].text}});
  m["events"] = std::move(evs);
  m["now"] = now_;
  m["link"] = link_;
  m["phase"] = phase_;
  m["outcome"] = outcome_;
  m["playback"] = playback_;
  c.version = version_;
  c.reference_version = reference_version_;
  c.points = points_.size();
  c.events = events_added_;
  return m.dump(-1, ' ', false, nlohmann::json::error_handler_t::replace);
}

std::optional<ViewCommand> parse_view_command(std::string_view text, std::string_view token,
                                              std::string& why) {
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) {
    why = "not a JSON object";
    return std::nullopt;
  }
  const auto tok = j.find("token");
  if (tok == j.end() || !tok->is_string() || !token_equal(tok->get<std::string>(), token)) {
    why = "bad token";
    return std::nullopt;
  }
  const auto cmd = j.find("cmd");
  if (cmd == j.end() || !cmd->is_string()) {
    why = "no \"cmd\"";
    return std::nullopt;
  }
  const std::string name = cmd->get<std::string>();
  auto number = [&](const char* key) -> std::optional<double> {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_number()) return std::nullopt;
    const double v = it->get<double>();
    if (!std::isfinite(v)) return std::nullopt;
    return v;
  };
  if (name == "stop") return ViewCommand{ViewCommand::Kind::kStop};
  if (name == "estop") return ViewCommand{ViewCommand::Kind::kEstop};
  if (name == "play") return ViewCommand{ViewCommand::Kind::kPlay};
  if (name == "pause") return ViewCommand{ViewCommand::Kind::kPause};
  if (name == "seek") {
    const auto t = number("t");
    if (!t || *t < 0) {
      why = "seek needs \"t\", a time >= 0 [s]";
      return std::nullopt;
    }
    return ViewCommand{ViewCommand::Kind::kSeek, *t};
  }
  if (name == "speed") {
    const auto x = number("x");
    if (!x || *x < kMinReplaySpeed || *x > kMaxReplaySpeed) {
      why = fmt::format("speed needs \"x\" in [{}, {}]", kMinReplaySpeed, kMaxReplaySpeed);
      return std::nullopt;
    }
    return ViewCommand{ViewCommand::Kind::kSpeed, *x};
  }
  why = fmt::format("unknown command \"{}\"", name);
  return std::nullopt;
}

bool token_equal(std::string_view presented, std::string_view token) {
  if (token.empty() || presented.size() != token.size()) return false;
  unsigned char diff = 0;
  for (std::size_t i = 0; i < token.size(); ++i)
    diff |= static_cast<unsigned char>(presented[i] ^ token[i]);
  return diff == 0;
}

std::optional<std::string> query_value(std::string_view target, std::string_view key) {
  const std::size_t q = target.find('?');
  if (q == std::string_view::npos) return std::nullopt;
  std::string_view rest = target.substr(q + 1);
  const std::size_t hash = rest.find('#');
  if (hash != std::string_view::npos) rest = rest.substr(0, hash);
  while (!rest.empty()) {
    const std::size_t amp = rest.find('&');
    const std::string_view pair = rest.substr(0, amp);
    const std::size_t eq = pair.find('=');
    if (pair.substr(0, eq) == key)
      return std::string(eq == std::string_view::npos ? std::string_view() : pair.substr(eq + 1));
    if (amp == std::string_view::npos) break;
    rest = rest.substr(amp + 1);
  }
  return std::nullopt;
}

ViewRoute route_view_request(const ViewRequest& r, std::string_view token,
                             const std::vector<std::string>& hosts) {
  bool host_ok = false, origin_ok = r.origin.empty();
  for (const std::string& h : hosts) {
    if (r.host == h) host_ok = true;
    if (r.origin == "http://" + h) origin_ok = true;
  }
  if (!host_ok || !origin_ok) return ViewRoute::kForbidden;
  const std::optional<std::string> presented = query_value(r.target, "token");
  if (!presented || !token_equal(*presented, token)) return ViewRoute::kForbidden;
  if (r.method != "GET") return ViewRoute::kBadMethod;
  const std::string_view path = r.target.substr(0, r.target.find('?'));
  if (path == "/" || path == "/index.html")
    return r.websocket_upgrade ? ViewRoute::kNotFound : ViewRoute::kPage;
  if (path == "/ws") return r.websocket_upgrade ? ViewRoute::kSocket : ViewRoute::kNotFound;
  return ViewRoute::kNotFound;
}

}  // namespace ground
