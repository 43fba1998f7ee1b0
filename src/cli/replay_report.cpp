#include "replay_report.hpp"

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include <fmt/core.h>
#include <fmt/format.h>

#include "ground/error.hpp"
#include "ground/runlog.hpp"

namespace ground::cli::replay {
namespace {

std::string header_string(const nlohmann::json& h, const char* key) {
  const auto it = h.find(key);
  return it != h.end() && it->is_string() ? it->get<std::string>() : std::string();
}

// The scenario name and seed of an emulated run ("" for a real port).
std::string scenario_text(const nlohmann::json& h) {
  const auto s = h.find("scenario");
  if (s == h.end() || !s->is_object()) return {};
  std::string name = s->value("name", std::string("?"));
  if (const auto seed = s->find("seed"); seed != s->end() && seed->is_number_integer()) {
    return fmt::format("scenario {}, seed {}", name, seed->get<std::int64_t>());
  }
  return "scenario " + name;
}

std::string kind_text(const nlohmann::json& h) {
  if (const auto t = h.find("trajectory"); t != h.end() && t->is_object()) {
    return t->value("kind", std::string("trajectory"));
  }
  return "trajectory";
}

void diff_into(const nlohmann::json& computed, const nlohmann::json& recorded,
               const std::string& prefix, std::vector<std::string>& out) {
  for (auto it = computed.begin(); it != computed.end(); ++it) {
    const std::string path = prefix.empty() ? it.key() : prefix + "." + it.key();
    const auto r = recorded.find(it.key());
    if (r == recorded.end()) {
      out.push_back(path);
    } else if (it->is_object()) {
      if (r->is_object()) {
        diff_into(*it, *r, path, out);
      } else {
        out.push_back(path);
      }
    } else if (*it != *r) {
      out.push_back(path);
    }
  }
}

std::string integrity_text(const LogAnalysis& a) {
  const runlog::ParseStats& p = a.parse;
  std::string s = fmt::format("{} records (tx {}, rx {}, notes {}{})", p.records, a.tx_records,
                              a.rx_records, a.note_records,
                              a.truth_records ? fmt::format(", truth {}", a.truth_records) : "");
  if (p.corrupt_records == 0 && !p.torn_tail && p.unknown_kinds == 0) return s + ", intact";
  if (p.corrupt_records > 0) {
    s += fmt::format("; {} corrupt record{} skipped ({} bytes)", p.corrupt_records,
                     p.corrupt_records == 1 ? "" : "s", p.skipped_bytes);
  }
  if (p.unknown_kinds > 0)
    s += fmt::format("; {} records of unknown kinds skipped", p.unknown_kinds);
  if (p.torn_tail)
    s += fmt::format("; TORN TAIL: the last {} bytes are an incomplete record, ignored",
                     p.torn_bytes);
  return s;
}

// The truth-log flag of a header ("truth_log": true); any other value is not one.
bool is_truth_log(const nlohmann::json& h) {
  const auto it = h.find("truth_log");
  return it != h.end() && it->is_boolean() && it->get<bool>();
}

std::string truth_text(const LogAnalysis& a) {
  const TruthSummary& t = a.truth;
  std::string s = fmt::format("{} record{}", a.truth_records, a.truth_records == 1 ? "" : "s");
  if (t.first_t_s)
    s += fmt::format(", emulator time {:.3f} .. {:.3f} s", *t.first_t_s, *t.last_t_s);
  if (t.err.count() > 0) {
    s += fmt::format(
        "; |C - reference| over the {} with an active reference (settling "
        "included): rms {}, max {}",
        t.err.count(), format_length(t.err.rms()), format_length(t.err.max()));
  } else {
    s += "; none with an active reference";
  }
  if (t.malformed > 0)
    s += fmt::format("; {} malformed (not 80 bytes of finite values)", t.malformed);
  return s;
}

double ratio(double a, double b) {
  return a != 0 ? b / a : std::nan("");
}

}  // namespace

std::string controller_title(const std::string& controller) {
  if (controller == "h2") return "H2";
  if (controller == "kanayama_pi") return "Kanayama+PI";
  if (controller == "h2i") return "H2i";
  return "?";
}

namespace {

// "-": standard input, read to its end (`ground tx ... --log - | ground replay -`).
std::vector<std::uint8_t> read_stdin() {
  std::vector<std::uint8_t> data;
  std::uint8_t buf[1 << 16];
  std::size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, stdin)) > 0) data.insert(data.end(), buf, buf + n);
  if (std::ferror(stdin)) {
    throw ConfigError(fmt::format("stdin: cannot read: {}", std::strerror(errno)));
  }
  return data;
}

}  // namespace

LoadedLog load_log(const std::string& path, std::optional<double> settle_s, bool keep_points) {
  LoadedLog log;
  log.path = path;
  if (path == "-") {
    // stdin: read whole (a pipe cannot be re-read), then analysed like a file.
    log.stdin_bytes = read_stdin();
    const runlog::Parser peek(log.stdin_bytes, "stdin");
    log.options = analyzer_options_for(peek.header());
    if (settle_s) log.options.settle_s = *settle_s;
    log.options.keep_points = keep_points;
    log.analysis = analyze_log(log.stdin_bytes, "stdin", log.options);
    return log;
  }
  // Streamed: the file is never held whole in memory. The options come from the header.
  runlog::Parser parser(path);
  log.options = analyzer_options_for(parser.header());
  if (settle_s) log.options.settle_s = *settle_s;
  log.options.keep_points = keep_points;
  log.analysis = analyze_log(parser, path, log.options);
  return log;
}

std::string run_title(const LoadedLog& log) {
  const nlohmann::json& h = log.analysis.header;
  const std::string port = header_string(h, "port");
  const std::string sc = scenario_text(h);
  std::string where = port == "emulator" || port.empty()
                          ? (sc.empty() ? std::string("emulator") : "emulator (" + sc + ")")
                          : port;
  std::string controller = log.analysis.summary.controller;
  if (controller.empty() && is_truth_log(h)) {
    // No SET_GAINS in a truth log: the controller the run's header says it used.
    if (const auto g = h.find("gains"); g != h.end() && g->is_object())
      controller = header_string(*g, "controller");
  }
  std::string t = fmt::format("{}, {}, {}", kind_text(h), controller_title(controller), where);
  if (const auto r = h.find("replay_of"); r != h.end() && r->is_object()) {
    const auto speed = r->find("speed");
    t += fmt::format(", replay of {} at speed {}",
                     std::filesystem::path(r->value("log", std::string("?"))).filename().string(),
                     speed == r->end()    ? std::string("?")
                     : speed->is_string() ? speed->get<std::string>()
                                          : speed->dump());
  }
  return t;
}

std::vector<std::string> differences_from_recorded(const LoadedLog& log) {
  std::vector<std::string> out;
  if (!log.analysis.recorded_summary) return out;
  diff_into(log.analysis.summary.to_json(), *log.analysis.recorded_summary, "", out);
  return out;
}

Report summary_report(const LoadedLog& log) {
  const LogAnalysis& a = log.analysis;
  const nlohmann::json& h = a.header;
  Report r;
  r.title = "replay: " + log.path;
  r.add("run", run_title(log));
  std::string when = header_string(h, "wall_clock_start");
  const std::string version = header_string(h, "tool_version");
  r.add("recorded", fmt::format("{}{}, log format {}", when.empty() ? "?" : when,
                                version.empty() ? "" : ", ground " + version, a.format_version));
  const bool truth_log = is_truth_log(h);
  if (truth_log) r.add("note", "an emulator truth log: it holds no link traffic");
  const std::string traj_text = header_string(h, "trajectory_text");
  if (!traj_text.empty()) r.add("trajectory", traj_text);
  if (truth_log) {
    // Its records are the emulator's truth (LOGFORMAT.md): what they say, and none of the
    // link, telemetry and outcome rows, which only the run's own log can fill.
    r.add("outcome (recorded)", "not in a truth log: the run's own log (--log) has it");
    r.add("truth", truth_text(a));
    r.add("log", integrity_text(a));
    return r;
  }
  if (a.recorded_summary && a.recorded_summary->is_object()) {
    const std::string outcome = a.recorded_summary->value("outcome", std::string("?"));
    const std::string why = a.recorded_summary->value("outcome_text", std::string());
    r.add("outcome (recorded)", why.empty() ? outcome : outcome + " (" + why + ")");
  } else {
    r.add("outcome (recorded)",
          "none: the run did not write its summary (killed, or the log is cut short)");
  }
  add_summary_rows(r, a.summary, log.options.settle_s);
  r.add("setpoints",
        a.period_ms
            ? fmt::format("{} samples every {} ms in {} segment{}", a.summary.setpoint_samples,
                          a.period_ms, a.summary.segments, a.summary.segments == 1 ? "" : "s")
            : std::string("none"));
  if (a.recorded_summary) {
    if (const auto* t = &(*a.recorded_summary)["tracking"];
        t->is_object() && t->contains("true_rms_err_m")) {
      r.add("true error (recorded)",
            fmt::format("rms {}, max {} (emulator)", format_length(t->value("true_rms_err_m", 0.0)),
                        format_length(t->value("true_max_err_m", 0.0))));
    }
  }
  r.add("log", integrity_text(a));
  if (a.recorded_summary) {
    const std::vector<std::string> diff = differences_from_recorded(log);
    if (diff.empty()) {
      r.add("recorded summary", "identical to this replay");
    } else {
      std::string list;
      for (std::size_t i = 0; i < diff.size() && i < 6; ++i) list += (i ? ", " : "") + diff[i];
      if (diff.size() > 6) list += fmt::format(", ... ({} fields)", diff.size());
      r.add("recorded summary", "differs in " + list);
    }
  }
  std::size_t warn = 0, err = 0;
  for (const auto& n : a.notes) {
    const std::string level = n.value("level", std::string());
    warn += level == "warn";
    err += level == "error";
  }
  r.add("notes", fmt::format("{} ({} warnings, {} errors)", a.notes.size(), warn, err));
  std::size_t shown = 0;
  for (const auto& n : a.notes) {
    const std::string level = n.value("level", std::string());
    if (level == "info") continue;
    if (++shown > 8) {
      r.add("", fmt::format("... {} more", warn + err - 8));
      break;
    }
    r.add("", fmt::format("[{:7.3f} s] {}: {}", n.value("t_s", 0.0), level,
                          n.value("text", std::string())));
  }
  return r;
}

nlohmann::json summary_json(const LoadedLog& log) {
  const LogAnalysis& a = log.analysis;
  nlohmann::json j = a.summary.to_json();
  j["log"] = log.path;
  j["format_version"] = a.format_version;
  const runlog::ParseStats& p = a.parse;
  j["integrity"] = {{"records", p.records},
                    {"tx_records", a.tx_records},
                    {"rx_records", a.rx_records},
                    {"note_records", a.note_records},
                    {"truth_records", a.truth_records},
                    {"corrupt_records", p.corrupt_records},
                    {"skipped_bytes", p.skipped_bytes},
                    {"unknown_kinds", p.unknown_kinds},
                    {"torn_tail", p.torn_tail},
                    {"torn_bytes", p.torn_bytes}};
  const nlohmann::json& h = a.header;
  j["run"] = {
      {"title", run_title(log)},
      {"trajectory", h.value("trajectory", nlohmann::json(nullptr))},
      {"trajectory_text", h.value("trajectory_text", nlohmann::json(nullptr))},
      {"port", h.value("port", nlohmann::json(nullptr))},
      {"scenario", h.contains("scenario") ? h["scenario"].value("name", nlohmann::json(nullptr))
                                          : nlohmann::json(nullptr)},
      {"wall_clock_start", h.value("wall_clock_start", nlohmann::json(nullptr))},
      {"tool_version", h.value("tool_version", nlohmann::json(nullptr))},
      {"period_ms", a.period_ms}};
  if (h.contains("replay_of")) j["run"]["replay_of"] = h["replay_of"];
  j["settle_s"] = log.options.settle_s;
  j["truth_log"] = is_truth_log(h);
  if (a.truth_records > 0) {
    const TruthSummary& t = a.truth;
    const auto opt = [](const std::optional<double>& v) {
      return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
    };
    j["truth"] = {{"records", a.truth_records},
                  {"malformed", t.malformed},
                  {"first_t_s", opt(t.first_t_s)},
                  {"last_t_s", opt(t.last_t_s)},
                  {"with_reference", t.err.count()},
                  {"rms_err_m", t.err.count() ? nlohmann::json(t.err.rms()) : nlohmann::json()},
                  {"max_err_m", t.err.count() ? nlohmann::json(t.err.max()) : nlohmann::json()}};
  } else {
    j["truth"] = nullptr;
  }
  if (a.recorded_summary && a.recorded_summary->is_object()) {
    j["outcome"] = a.recorded_summary->value("outcome", nlohmann::json(nullptr));
    j["recorded"] = *a.recorded_summary;
    const std::vector<std::string> diff = differences_from_recorded(log);
    j["matches_recorded"] = diff.empty();
    j["differences"] = diff;
  } else {
    j["outcome"] = nullptr;
    j["recorded"] = nullptr;
    j["matches_recorded"] = nullptr;
    j["differences"] = nlohmann::json::array();
  }
  j["notes"] = a.notes;
  return j;
}

namespace {

struct Row {
  std::string label, a, b, ratio;
};

Row num_row(std::string label, double a, double b, int decimals, bool with_ratio) {
  Row r{std::move(label), fmt::format("{:.{}f}", a, decimals), fmt::format("{:.{}f}", b, decimals),
        ""};
  if (with_ratio) {
    const double q = ratio(a, b);
    r.ratio = std::isfinite(q) ? fmt::format("{:.3g}", q) : "-";
  }
  return r;
}

Row int_row(std::string label, std::uint64_t a, std::uint64_t b) {
  return {std::move(label), fmt::format("{}", a), fmt::format("{}", b), ""};
}

}  // namespace

std::optional<std::pair<double, double>> recorded_true_error(const LoadedLog& log) {
  if (!log.analysis.recorded_summary || !log.analysis.recorded_summary->is_object())
    return std::nullopt;
  const auto t = log.analysis.recorded_summary->find("tracking");
  if (t == log.analysis.recorded_summary->end() || !t->is_object()) return std::nullopt;
  const auto rms = t->find("true_rms_err_m"), mx = t->find("true_max_err_m");
  if (rms == t->end() || !rms->is_number() || mx == t->end() || !mx->is_number())
    return std::nullopt;
  return std::make_pair(rms->get<double>(), mx->get<double>());
}

namespace {

std::vector<Row> compare_rows(const LoadedLog& la, const LoadedLog& lb) {
  const RunSummary& a = la.analysis.summary;
  const RunSummary& b = lb.analysis.summary;
  std::vector<Row> rows;
  rows.push_back(
      {"controller", controller_title(a.controller), controller_title(b.controller), ""});
  rows.push_back(num_row("duration on the link [s]", a.duration_s, b.duration_s, 2, false));
  rows.push_back(num_row("reference duration [s]", a.traj_duration_s, b.traj_duration_s, 2, false));
  rows.push_back(int_row("telemetry frames", a.telemetry, b.telemetry));
  const std::string settle = la.options.settle_s == lb.options.settle_s
                                 ? fmt::format("{:g} s", la.options.settle_s)
                                 : "settling";
  rows.push_back(num_row(fmt::format("rms error after {} [mm] (estimated)", settle),
                         a.rms_err_m * 1e3, b.rms_err_m * 1e3, 3, true));
  rows.push_back(num_row(fmt::format("max error after {} [mm] (estimated)", settle),
                         a.max_err_m * 1e3, b.max_err_m * 1e3, 3, true));
  // The emulator's truth, when the runs recorded it (the summary NOTE): the pose estimate's
  // error is not in the estimated rows, and it can rank two controllers the other way.
  const auto ta = recorded_true_error(la), tb = recorded_true_error(lb);
  if (ta || tb) {
    auto cell = [](const std::optional<std::pair<double, double>>& t, bool max) {
      return t ? fmt::format("{:.3f}", (max ? t->second : t->first) * 1e3) : std::string("-");
    };
    for (const bool max : {false, true}) {
      Row r{fmt::format("{} error after {} [mm] (true, emulator)", max ? "max" : "rms", settle),
            cell(ta, max), cell(tb, max), ""};
      if (ta && tb) {
        const double q = ratio(max ? ta->second : ta->first, max ? tb->second : tb->first);
        r.ratio = std::isfinite(q) ? fmt::format("{:.3g}", q) : "-";
      }
      rows.push_back(r);
    }
  }
  rows.push_back(num_row("robot-reported rms [mm]", a.rms_err_robot_m * 1e3,
                         b.rms_err_robot_m * 1e3, 3, true));
  rows.push_back({"converged at [s]", a.converge_s ? fmt::format("{:.2f}", *a.converge_s) : "no",
                  b.converge_s ? fmt::format("{:.2f}", *b.converge_s) : "no", ""});
  Row j{"H2 cost J (eq. 3.1)", a.h2_cost ? fmt::format("{:.6g}", *a.h2_cost) : "-",
        b.h2_cost ? fmt::format("{:.6g}", *b.h2_cost) : "-", ""};
  if (a.h2_cost && b.h2_cost && *a.h2_cost != 0)
    j.ratio = fmt::format("{:.3g}", *b.h2_cost / *a.h2_cost);
  rows.push_back(j);
  rows.push_back(num_row("saturated [%]", a.saturated_pct, b.saturated_pct, 1, false));
  rows.push_back(num_row("peak motor command [V]", a.peak_volts, b.peak_volts, 2, false));
  rows.push_back(int_row("events", a.events, b.events));
  rows.push_back(int_row("watchdog stops", a.watchdog_stops, b.watchdog_stops));
  rows.push_back(int_row("underruns", a.underruns, b.underruns));
  rows.push_back(int_row("crc errors", a.rx_decoder.crc_errors, b.rx_decoder.crc_errors));
  rows.push_back(int_row("lost frames", a.rx_seq_gaps, b.rx_seq_gaps));
  rows.push_back(int_row("resent samples", a.retransmitted_samples, b.retransmitted_samples));
  rows.push_back(num_row("round trip p50 [ms]", a.rtt_p50_ms, b.rtt_p50_ms, 1, false));
  rows.push_back(num_row("round trip p95 [ms]", a.rtt_p95_ms, b.rtt_p95_ms, 1, false));
  rows.push_back(num_row("round trip max [ms]", a.rtt_max_ms, b.rtt_max_ms, 1, false));
  const auto& pa = la.analysis.parse;
  const auto& pb = lb.analysis.parse;
  rows.push_back(int_row("corrupt log records", pa.corrupt_records, pb.corrupt_records));
  rows.push_back({"torn tail", pa.torn_tail ? "yes" : "no", pb.torn_tail ? "yes" : "no", ""});
  return rows;
}

}  // namespace

std::string compare_table(const LoadedLog& a, const LoadedLog& b) {
  std::string out = "compare\n";
  out += fmt::format("  A  {}: {}\n", a.path, run_title(a));
  out += fmt::format("  B  {}: {}\n\n", b.path, run_title(b));
  const std::vector<Row> rows = compare_rows(a, b);
  std::size_t w0 = 6, w1 = 1, w2 = 1;
  for (const Row& r : rows) {
    w0 = std::max(w0, r.label.size());
    w1 = std::max(w1, r.a.size());
    w2 = std::max(w2, r.b.size());
  }
  out += fmt::format("  {:<{}}  {:>{}}  {:>{}}  {}\n", "metric", w0, "A", w1, "B", w2, "B/A");
  for (const Row& r : rows) {
    out += fmt::format("  {:<{}}  {:>{}}  {:>{}}  {}", r.label, w0, r.a, w1, r.b, w2, r.ratio);
    while (!out.empty() && out.back() == ' ') out.pop_back();
    out += '\n';
  }
  return out;
}

nlohmann::json compare_json(const LoadedLog& a, const LoadedLog& b) {
  const RunSummary& sa = a.analysis.summary;
  const RunSummary& sb = b.analysis.summary;
  auto q = [](double x, double y) {
    return x != 0 ? nlohmann::json(y / x) : nlohmann::json(nullptr);
  };
  nlohmann::json j;
  j["a"] = summary_json(a);
  j["b"] = summary_json(b);
  j["ratio_b_over_a"] = {{"rms_err_m", q(sa.rms_err_m, sb.rms_err_m)},
                         {"max_err_m", q(sa.max_err_m, sb.max_err_m)},
                         {"rms_err_robot_m", q(sa.rms_err_robot_m, sb.rms_err_robot_m)},
                         {"true_rms_err_m",
                          [&] {
                            const auto ta = recorded_true_error(a), tb = recorded_true_error(b);
                            return ta && tb ? q(ta->first, tb->first) : nlohmann::json(nullptr);
                          }()},
                         {"h2_cost", sa.h2_cost && sb.h2_cost ? q(*sa.h2_cost, *sb.h2_cost)
                                                              : nlohmann::json(nullptr)}};
  return j;
}

const std::vector<std::string>& csv_columns() {
  static const std::vector<std::string> columns = {"t_s",
                                                   "robot_t_s",
                                                   "traj_t_s",
                                                   "x_m",
                                                   "y_m",
                                                   "theta_rad",
                                                   "v_mps",
                                                   "omega_radps",
                                                   "wheel_left_radps",
                                                   "wheel_right_radps",
                                                   "enc_left_counts",
                                                   "enc_right_counts",
                                                   "ins_yaw_rad",
                                                   "ins_yaw_rate_radps",
                                                   "ins_ax_mps2",
                                                   "ins_ay_mps2",
                                                   "volts_left_v",
                                                   "volts_right_v",
                                                   "robot_err_x_m",
                                                   "robot_err_y_m",
                                                   "next_index",
                                                   "free_slots",
                                                   "session",
                                                   "cx_m",
                                                   "cy_m",
                                                   "has_ref",
                                                   "xr_m",
                                                   "yr_m",
                                                   "vxr_mps",
                                                   "vyr_mps",
                                                   "err_m",
                                                   "state",
                                                   "flags"};
  return columns;
}

std::size_t write_csv(std::ostream& out, const LogAnalysis& analysis) {
  fmt::memory_buffer buf;
  const auto& cols = csv_columns();
  for (std::size_t i = 0; i < cols.size(); ++i) {
    if (i) buf.push_back(',');
    fmt::format_to(std::back_inserter(buf), "{}", cols[i]);
  }
  buf.push_back('\n');
  std::size_t rows = 0;
  for (const TelemetryPoint& p : analysis.points) {
    const wire::Telemetry& t = p.tm;
    // fmt formats with the C locale's '.', whatever the user's locale.
    fmt::format_to(std::back_inserter(buf),
                   "{:.6f},{:.3f},{:.3f},{:.6f},{:.6f},{:.6f},{:.6f},{:.6f},{:.4f},{:.4f},{},{},{:."
                   "6f},{:.6f},{:.5f},{:.5f},"
                   "{:.4f},{:.4f},{:.6f},{:.6f},{},{},{},{:.6f},{:.6f},",
                   p.t_s, t.robot_time_s, t.traj_time_s, t.x, t.y, t.theta, t.v, t.omega,
                   t.wheel_rate_left, t.wheel_rate_right, t.enc_left, t.enc_right, t.ins_yaw,
                   t.ins_yaw_rate, t.ins_ax, t.ins_ay, t.volts_left, t.volts_right, t.err_x,
                   t.err_y, t.next_index, t.free_slots, p.session, p.cx, p.cy);
    if (p.has_ref) {
      fmt::format_to(std::back_inserter(buf), "1,{:.6f},{:.6f},{:.6f},{:.6f},{:.7f},", p.ref_x,
                     p.ref_y, p.ref_vx, p.ref_vy, p.err_m);
    } else {
      fmt::format_to(std::back_inserter(buf), "0,nan,nan,nan,nan,nan,");
    }
    fmt::format_to(std::back_inserter(buf), "{},{}\n", t.state, t.flags);
    ++rows;
    if (buf.size() > (1u << 20)) {
      out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
      buf.clear();
    }
  }
  out.write(buf.data(), static_cast<std::streamsize>(buf.size()));
  return rows;
}

}  // namespace ground::cli::replay
