#include "ground/analysis.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>

#include <fmt/core.h>

#include "ground/derived_trajectory.hpp"
#include "ground/error.hpp"
#include "ground/gains.hpp"
#include "ground/jsonconf.hpp"
#include "ground/metrics.hpp"

namespace ground {
namespace {

std::string event_text(std::uint8_t code) {
  switch (code) {
#define GROUND_EVENT_CASE(NAME, CODE, text) \
  case CODE:                                \
    return text;
    RL_EVENT_CODES(GROUND_EVENT_CASE)
#undef GROUND_EVENT_CASE
    default:
      return fmt::format("event {}", code);
  }
}

}  // namespace

RunAnalyzer::RunAnalyzer(AnalyzerOptions options) : opt_(options) {}

void RunAnalyzer::WindowPeak::add(std::int64_t t_us, std::size_t bytes) {
  // The window ending at each record is every window that can hold the most: a 1 s window
  // holding the most bytes can be slid forward until it ends at a record without losing any.
  constexpr std::int64_t kWindowUs = 1'000'000;
  recent.emplace_back(t_us, bytes);
  sum += bytes;
  while (recent.front().first <= t_us - kWindowUs) {
    sum -= recent.front().second;
    recent.pop_front();
  }
  peak = std::max(peak, sum);
}

void RunAnalyzer::tx(std::int64_t t_us, std::span<const std::uint8_t> bytes) {
  if (!t0_us_) t0_us_ = t_us;
  const double t = static_cast<double>(t_us - *t0_us_) / 1e6;
  t_last_s_ = std::max(t_last_s_, t);
  s_.tx_bytes += bytes.size();
  tx_window_.add(t_us, bytes.size());
  tx_dec_.feed(bytes, [&](const wire::Frame& f) { on_tx_frame(f, t); });
}

void RunAnalyzer::rx(std::int64_t t_us, std::span<const std::uint8_t> bytes) {
  if (!t0_us_) t0_us_ = t_us;
  const double t = static_cast<double>(t_us - *t0_us_) / 1e6;
  t_last_s_ = std::max(t_last_s_, t);
  s_.rx_bytes += bytes.size();
  rx_window_.add(t_us, bytes.size());
  rx_dec_.feed(bytes, [&](const wire::Frame& f) { on_rx_frame(f, t); });
}

void RunAnalyzer::on_tx_frame(const wire::Frame& f, double t_s) {
  ++s_.tx_frames;
  if (const auto* sp = std::get_if<wire::Setpoints>(&f.msg)) {
    if (sp->first_index == 0 && started_) {
      // A new run segment (resume or re-stream): its indices start over.
      samples_.clear();
      started_ = false;
    }
    period_ms_ = sp->period_ms;
    const std::size_t end = sp->first_index + sp->samples.size();
    if (samples_.size() < end) samples_.resize(end);
    std::uint64_t resent = 0;
    for (std::size_t i = 0; i < sp->samples.size(); ++i) {
      auto& slot = samples_[sp->first_index + i];
      if (slot) {
        ++s_.retransmitted_samples;
        ++resent;
      } else {
        ++distinct_samples_;
      }
      slot = sp->samples[i];
    }
    if (resent) add_event({t_s, "resend", fmt::format("{} samples resent", resent), resent});
  } else if (std::holds_alternative<wire::Start>(f.msg)) {
    if (!started_) ++s_.segments;
    started_ = true;
  } else if (const auto* p = std::get_if<wire::SetParams>(&f.msg)) {
    params_ = *p;
    s_.lookahead_m = p->raw.lookahead_m;
  } else if (const auto* g = std::get_if<wire::SetGains>(&f.msg)) {
    gains_ = *g;
    s_.controller = g->raw.controller == RL_CTRL_H2I  ? "h2i"
                    : g->raw.controller == RL_CTRL_H2 ? "h2"
                                                      : "kanayama_pi";
  } else if (const auto* ping = std::get_if<wire::Ping>(&f.msg)) {
    pings_.emplace_back(ping->id, t_s);
    if (pings_.size() > 16) pings_.erase(pings_.begin());
  }
}

void RunAnalyzer::on_rx_frame(const wire::Frame& f, double t_s) {
  ++s_.rx_frames;
  if (last_rx_seq_) {
    const auto gap = static_cast<std::uint16_t>(f.seq - *last_rx_seq_ - 1u);
    if (gap != 0 && gap < 1000) {  // a huge jump is a robot reset
      s_.rx_seq_gaps += gap;
      add_event({t_s, "frames_lost", fmt::format("{} frames lost", gap), gap});
    }
  }
  last_rx_seq_ = f.seq;

  if (const auto* ack = std::get_if<wire::HelloAck>(&f.msg)) {
    ++hello_acks_;
    buffer_capacity_ = ack->setpoint_capacity;
    return;
  }
  if (const auto* pong = std::get_if<wire::Pong>(&f.msg)) {
    for (auto it = pings_.begin(); it != pings_.end(); ++it) {
      if (it->first == pong->id) {
        s_.rtt_ms.push_back((t_s - it->second) * 1000.0);
        pings_.erase(pings_.begin(), it + 1);
        break;
      }
    }
    return;
  }
  if (const auto* e = std::get_if<wire::Event>(&f.msg)) {
    ++s_.events;
    if (e->code == RL_EV_WATCHDOG_STOP) ++s_.watchdog_stops;
    if (e->code == RL_EV_UNDERRUN_STOP) ++s_.underruns;
    if (e->code == RL_EV_ESTOP) ++s_.estops;
    if (e->code == RL_EV_RESET) ++s_.resets;
    add_event({t_s, "robot_event", event_text(e->code), 1});
    return;
  }
  const auto* tm = std::get_if<wire::Telemetry>(&f.msg);
  if (!tm) return;
  ++s_.telemetry;
  TelemetryPoint p;
  p.t_s = t_s;
  p.tm = *tm;
  p.session = hello_acks_;
  const double L = s_.lookahead_m;
  const Eigen::Vector2d c = controlled_point(tm->x, tm->y, tm->theta, L);
  const Eigen::Vector2d cv = controlled_point_velocity(tm->theta, tm->v, tm->omega, L);
  p.cx = c.x();
  p.cy = c.y();
  p.cvx = cv.x();
  p.cvy = cv.y();
  if (tm->flags & RL_TF_TRAJ_DONE) s_.traj_done = true;
  s_.stopped = tm->state == RL_ST_STOPPED;
  buffer_fill_ = buffer_capacity_ > tm->free_slots ? buffer_capacity_ - tm->free_slots : 0;

  if (tm->state == RL_ST_RUNNING && tm->traj_time_s >= 0.0 && period_ms_ > 0 && !samples_.empty()) {
    const double h = period_ms_ / 1000.0;
    const double pos = tm->traj_time_s / h;
    const auto k = static_cast<std::size_t>(std::floor(pos));
    std::optional<wire::Setpoint> ref;
    if (k + 1 < samples_.size() && samples_[k] && samples_[k + 1]) {
      ref = interpolate(*samples_[k], *samples_[k + 1], h, pos - static_cast<double>(k));
    } else if (k + 1 >= samples_.size() && samples_.back()) {
      ref = *samples_.back();  // past the end: the robot holds the final point
      ref->vx = ref->vy = ref->ax = ref->ay = 0;
    }
    if (ref) {
      p.has_ref = true;
      p.ref_x = ref->x;
      p.ref_y = ref->y;
      p.ref_vx = ref->vx;
      p.ref_vy = ref->vy;
      p.err_m = std::hypot(p.cx - p.ref_x, p.cy - p.ref_y);
      err_all_.add(p.err_m);
      err_last_m_ = p.err_m;
      ++running_;
      if (tm->flags & RL_TF_SATURATED) ++saturated_;
      s_.peak_volts =
          std::max({s_.peak_volts, std::abs(tm->volts_left), std::abs(tm->volts_right)});
      if (tm->traj_time_s >= opt_.settle_s) err_robot_.add(std::hypot(tm->err_x, tm->err_y));
      TrackSample ts;
      ts.t_s = tm->traj_time_s;
      ts.p = {p.cx, p.cy};
      ts.v = {p.cvx, p.cvy};
      ts.p_ref = {p.ref_x, p.ref_y};
      ts.v_ref = {p.ref_vx, p.ref_vy};
      track_.push_back(ts);
    }
  }
  if (observer_) observer_->on_point(p);
  if (opt_.keep_points) points_.push_back(p);
}

void RunAnalyzer::add_event(RunEvent e) {
  if (observer_) observer_->on_event(e);
  if (opt_.keep_points) events_.push_back(std::move(e));
}

LiveLink RunAnalyzer::live_link() const {
  LiveLink l;
  if (!s_.rtt_ms.empty()) l.rtt_ms = s_.rtt_ms.back();
  l.buffer_fill = buffer_fill_;
  l.buffer_capacity = buffer_capacity_;
  const rl_decoder_stats d = rx_dec_.stats();
  l.crc_errors = d.crc_errors;
  l.framing_errors = std::uint64_t{d.cobs_errors} + d.short_frames + d.oversize + d.bad_version +
                     d.unknown_type + rx_dec_.unpack_errors();
  l.lost_frames = s_.rx_seq_gaps;
  l.resent_samples = s_.retransmitted_samples;
  l.rx_bytes = s_.rx_bytes;
  l.tx_bytes = s_.tx_bytes;
  return l;
}

std::optional<double> RunAnalyzer::cost() const {
  if (!gains_ || track_.empty() || !(gains_->raw.h2_alpha2 > 0)) return std::nullopt;
  // The weights behind the gains SET_GAINS carried (eq. 3.16-3.19): g211 = eta / alpha2,
  // G222 = Phi / alpha2; the cross weight G212 is not on the wire (options). SET_GAINS carries
  // them whichever controller runs, so every controller is scored on the paper's own cost.
  H2Weights w;
  w.alpha2 = gains_->raw.h2_alpha2;
  w.g211 = gains_->raw.h2_eta / w.alpha2;
  w.G222 << gains_->raw.h2_phi11, gains_->raw.h2_phi12, gains_->raw.h2_phi12, gains_->raw.h2_phi22;
  w.G222 /= w.alpha2;
  w.G212 = opt_.g212;
  // One integral per stretch of running telemetry: a resumed segment restarts its trajectory
  // time, and a gap of a second or more is not integrated across.
  double J = 0;
  std::size_t begin = 0;
  for (std::size_t i = 1; i <= track_.size(); ++i) {
    const bool cut = i == track_.size() || track_[i].t_s <= track_[i - 1].t_s ||
                     track_[i].t_s - track_[i - 1].t_s >= 1.0;
    if (!cut) continue;
    J += h2_cost(std::span(track_).subspan(begin, i - begin), w).J;
    begin = i;
  }
  return J;
}

RunSummary RunAnalyzer::summary() const {
  RunSummary s = s_;
  s.duration_s = t_last_s_;
  s.setpoint_samples = distinct_samples_;
  s.tx_peak_1s_bytes = tx_window_.peak;
  s.rx_peak_1s_bytes = rx_window_.peak;
  s.traj_duration_s =
      samples_.empty() || period_ms_ == 0 ? 0.0 : (samples_.size() - 1) * (period_ms_ / 1000.0);
  const TrackingMetrics m = tracking_metrics(track_, opt_.settle_s, opt_.converge_threshold_m);
  s.rms_err_m = m.rms_m;
  s.max_err_m = m.max_m;
  s.err_samples = m.settled_samples;
  s.rms_err_robot_m = err_robot_.rms();
  s.max_err_robot_m = err_robot_.max();
  s.converge_s = m.convergence_s;
  s.h2_cost = cost();
  s.rx_decoder = rx_dec_.stats();
  s.rx_unpack_errors = rx_dec_.unpack_errors();
  s.saturated_pct =
      running_ ? 100.0 * static_cast<double>(saturated_) / static_cast<double>(running_) : 0.0;
  s.rtt_p50_ms = percentile(s.rtt_ms, 50);
  s.rtt_p95_ms = percentile(s.rtt_ms, 95);
  s.rtt_max_ms = s.rtt_ms.empty() ? 0.0 : *std::max_element(s.rtt_ms.begin(), s.rtt_ms.end());
  return s;
}

nlohmann::json RunSummary::to_json() const {
  nlohmann::json j;
  j["duration_s"] = duration_s;
  j["traj_duration_s"] = traj_duration_s;
  j["telemetry_frames"] = telemetry;
  j["setpoint_samples"] = setpoint_samples;
  j["segments"] = segments;
  j["controller"] = controller;
  j["tracking"] = {
      {"rms_err_m", rms_err_m},
      {"max_err_m", max_err_m},
      {"samples", err_samples},
      {"rms_err_robot_m", rms_err_robot_m},
      {"max_err_robot_m", max_err_robot_m},
      {"converge_s", converge_s ? nlohmann::json(*converge_s) : nlohmann::json(nullptr)},
      {"h2_cost", h2_cost ? nlohmann::json(*h2_cost) : nlohmann::json(nullptr)}};
  j["link"] = {{"crc_errors", rx_decoder.crc_errors},
               {"cobs_errors", rx_decoder.cobs_errors},
               {"short_frames", rx_decoder.short_frames},
               {"oversize", rx_decoder.oversize},
               {"bad_version", rx_decoder.bad_version},
               {"unknown_type", rx_decoder.unknown_type},
               {"bytes_dropped", rx_decoder.bytes_dropped},
               {"unpack_errors", rx_unpack_errors},
               {"rx_seq_gaps", rx_seq_gaps},
               {"rx_bytes", rx_bytes},
               {"tx_bytes", tx_bytes},
               {"rx_frames", rx_frames},
               {"tx_frames", tx_frames},
               {"retransmitted_samples", retransmitted_samples},
               {"tx_peak_1s_bytes", tx_peak_1s_bytes},
               {"rx_peak_1s_bytes", rx_peak_1s_bytes},
               {"rtt_p50_ms", rtt_p50_ms},
               {"rtt_p95_ms", rtt_p95_ms},
               {"rtt_max_ms", rtt_max_ms},
               {"rtt_samples", rtt_ms.size()}};
  j["robot"] = {{"events", events},         {"watchdog_stops", watchdog_stops},
                {"underruns", underruns},   {"estops", estops},
                {"resets", resets},         {"saturated_pct", saturated_pct},
                {"peak_volts", peak_volts}, {"traj_done", traj_done},
                {"stopped", stopped}};
  return j;
}

AnalyzerOptions analyzer_options_for(const nlohmann::json& header) {
  AnalyzerOptions o;
  o.keep_points = true;
  if (const auto s = header.find("session"); s != header.end() && s->is_object()) {
    if (const auto v = s->find("settle_s"); v != s->end() && v->is_number())
      o.settle_s = v->get<double>();
  }
  // `ground tx` takes G_212 from the gains file's weights; the header holds that file as loaded.
  if (const auto g = header.find("gains"); g != header.end() && g->is_object()) {
    if (const auto h2 = g->find("h2"); h2 != g->end() && h2->is_object()) {
      if (const auto m = h2->find("G212"); m != h2->end() && m->is_array() && m->size() == 2) {
        Eigen::Matrix2d g212;
        bool ok = true;
        for (int i = 0; i < 2 && ok; ++i) {
          const auto& row = (*m)[static_cast<std::size_t>(i)];
          ok = row.is_array() && row.size() == 2 && row[0].is_number() && row[1].is_number();
          if (ok) {
            g212(i, 0) = row[0].get<double>();
            g212(i, 1) = row[1].get<double>();
          }
        }
        if (ok) o.g212 = g212;
      }
    }
  }
  return o;
}

namespace {

// The NOTE fields a reader shows (LOGFORMAT.md) must be of their type when present (`is`, named
// `type`): a CRC-valid NOTE that another tool wrote otherwise stops the replay with a named
// error, not deep in a report.
void check_note_fields(const nlohmann::json& j, std::initializer_list<const char*> keys,
                       const std::string& name, std::uint64_t offset, const char* prefix,
                       bool (nlohmann::json::*is)() const noexcept = &nlohmann::json::is_string,
                       const char* type = "a string") {
  for (const char* key : keys) {
    if (const auto v = j.find(key); v != j.end() && !((*v).*is)()) {
      throw ConfigError(
          fmt::format("{}: NOTE record at byte {}: {}{} = {} is not {} "
                      "(protocol/LOGFORMAT.md)",
                      name, offset, prefix, key, jsonconf::detail::show(*v), type));
    }
  }
}

}  // namespace

LogAnalysis analyze_log(std::span<const std::uint8_t> data, const std::string& name,
                        const AnalyzerOptions& options) {
  runlog::Parser parser(data, name);
  return analyze_log(parser, name, options);
}

LogAnalysis analyze_log(runlog::Parser& parser, const std::string& name,
                        const AnalyzerOptions& options) {
  LogAnalysis out;
  out.header = parser.header();
  out.format_version = parser.version();
  RunAnalyzer analyzer(options);
  std::optional<std::uint64_t> t0_us;  // first TX/RX record, the analyzer's origin too
  while (const std::optional<runlog::Record> r = parser.next()) {
    // The parser bounds record times (runlog::kMaxRecordTimeUs, 2^53): they fit signed time.
    const auto t_us = static_cast<std::int64_t>(r->t_us);
    switch (r->kind) {
      case runlog::RecordKind::kTx:
        ++out.tx_records;
        if (!t0_us) t0_us = r->t_us;
        analyzer.tx(t_us, r->payload);
        break;
      case runlog::RecordKind::kRx:
        ++out.rx_records;
        if (!t0_us) t0_us = r->t_us;
        analyzer.rx(t_us, r->payload);
        break;
      case runlog::RecordKind::kNote: {
        ++out.note_records;
        const auto* text = reinterpret_cast<const char*>(r->payload.data());
        nlohmann::json j;
        try {
          // Bounded nesting (a NOTE is at most 64 KiB, enough for 32 k brackets).
          j = jsonconf::parse(std::string_view(text, r->payload.size()), name);
        } catch (const ConfigError&) {
          break;  // a valid CRC over bad JSON: ignore it
        }
        if (!j.is_object()) break;
        if (const auto s = j.find("summary"); s != j.end()) {
          if (!s->is_object()) {
            throw ConfigError(fmt::format(
                "{}: NOTE record at byte {}: summary = {} is not an object (a summary NOTE is "
                "{{\"summary\": {{...}}}}, protocol/LOGFORMAT.md)",
                name, r->offset, jsonconf::detail::show(*s)));
          }
          check_note_fields(*s, {"outcome", "outcome_text"}, name, r->offset, "summary.");
          if (const auto t = s->find("tracking"); t != s->end()) {
            if (!t->is_object()) {
              throw ConfigError(
                  fmt::format("{}: NOTE record at byte {}: summary.tracking = {} is "
                              "not an object (protocol/LOGFORMAT.md)",
                              name, r->offset, jsonconf::detail::show(*t)));
            }
            check_note_fields(*t, {"true_rms_err_m", "true_max_err_m"}, name, r->offset,
                              "summary.tracking.", &nlohmann::json::is_number, "a number");
          }
          out.recorded_summary = *s;
        } else {
          check_note_fields(j, {"level", "text"}, name, r->offset, "");
          const double rel =
              t0_us ? (static_cast<double>(r->t_us) - static_cast<double>(*t0_us)) / 1e6 : 0.0;
          j["t_s"] = rel;
          out.notes.push_back(std::move(j));
        }
        break;
      }
      case runlog::RecordKind::kTruth: {
        ++out.truth_records;
        runlog::TruthValues v;
        if (!runlog::decode_truth(r->payload, v) || !std::isfinite(v.t_s)) {
          ++out.truth.malformed;
          break;
        }
        if (!out.truth.first_t_s) out.truth.first_t_s = v.t_s;
        out.truth.last_t_s = v.t_s;
        if (std::isnan(v.ref_x) || std::isnan(v.ref_y)) break;  // no active reference
        const double e = std::hypot(v.cx - v.ref_x, v.cy - v.ref_y);
        if (std::isfinite(e)) {
          out.truth.err.add(e);
        } else {
          ++out.truth.malformed;
        }
        break;
      }
    }
  }
  out.parse = parser.stats();
  out.summary = analyzer.summary();
  out.samples = analyzer.samples();
  out.period_ms = analyzer.period_ms();
  out.events = analyzer.events();
  out.points = analyzer.take_points();
  return out;
}

}  // namespace ground
