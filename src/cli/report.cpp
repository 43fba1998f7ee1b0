#include "report.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/core.h>

namespace ground::cli {

std::string format_length(double m) {
  const double a = std::abs(m);
  if (a < 1.0) return fmt::format("{:.2f} mm", m * 1000.0);
  return fmt::format("{:.3f} m", m);
}

std::string Report::str() const {
  std::size_t w = 0;
  for (const auto& [label, value] : rows) w = std::max(w, label.size());
  std::string out = title.empty() ? "" : title + "\n";
  for (const auto& [label, value] : rows) out += fmt::format("  {:<{}}  {}\n", label, w, value);
  return out;
}

void add_summary_rows(Report& r, const RunSummary& s, double settle_s) {
  r.add("duration", fmt::format("{:.2f} s on the link, reference {:.2f} s, {} telemetry frames",
                                s.duration_s, s.traj_duration_s, s.telemetry));
  if (s.err_samples > 0) {
    r.add(fmt::format("tracking error (t >= {:g} s)", settle_s),
          fmt::format("rms {}, max {} (robot-reported rms {}, max {})", format_length(s.rms_err_m),
                      format_length(s.max_err_m), format_length(s.rms_err_robot_m),
                      format_length(s.max_err_robot_m)));
  } else {
    r.add(fmt::format("tracking error (t >= {:g} s)", settle_s), "no telemetry while running");
  }
  r.add("converged",
        s.converge_s ? fmt::format("at t = {:.2f} s", *s.converge_s) : std::string("no"));
  if (s.h2_cost) r.add("H2 cost J (eq. 3.1)", fmt::format("{:.6g}", *s.h2_cost));
  r.add("link", fmt::format("crc errors {}, cobs errors {}, lost frames {}, resent samples {}",
                            s.rx_decoder.crc_errors, s.rx_decoder.cobs_errors, s.rx_seq_gaps,
                            s.retransmitted_samples));
  r.add("round trip", s.rtt_ms.empty()
                          ? std::string("no PING/PONG")
                          : fmt::format("p50 {:.1f} ms, p95 {:.1f} ms, max {:.1f} ms ({} pings)",
                                        s.rtt_p50_ms, s.rtt_p95_ms, s.rtt_max_ms, s.rtt_ms.size()));
  r.add("traffic", fmt::format("tx {} B in {} frames, rx {} B in {} frames", s.tx_bytes,
                               s.tx_frames, s.rx_bytes, s.rx_frames));
  r.add("robot",
        fmt::format("saturated {:.1f} % of the time, peak {:.2f} V, events {} (watchdog stops {}, "
                    "underruns {}, estops {})",
                    s.saturated_pct, s.peak_volts, s.events, s.watchdog_stops, s.underruns,
                    s.estops));
}

std::string status_line(const Session& s, const RunAnalyzer& a) {
  const TrackStats& t = s.track();
  const LinkStats& l = s.link();
  const double rtt = l.rtt_ms.empty() ? 0.0 : l.rtt_ms.back();
  return fmt::format(
      "{:<9} t {:6.2f}/{:.2f} s  err {} (rms {})  rtt {:4.1f} ms  buf {:2}/{}  crc {}  lost {}",
      phase_name(s.phase()), t.progress_s, t.duration_s, format_length(a.last_error_m()),
      format_length(a.error_so_far().rms()), rtt, t.buffer_fill, t.buffer_capacity,
      l.decoder.crc_errors, l.rx_seq_gaps);
}

}  // namespace ground::cli
