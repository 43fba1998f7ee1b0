#include "run.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <ctime>
#include <functional>
#include <string>

#include <fmt/core.h>

#include "command.hpp"
#include "ground/diag.hpp"
#include "ground/emu/inprocess.hpp"
#include "ground/emu/robot.hpp"
#include "ground/io/asio.hpp"
#include "ground/io/driver.hpp"
#include "ground/io/executor.hpp"
#include "ground/io/link.hpp"
#include "ground/io/runlog_writer.hpp"
#include "ground/mcap_export.hpp"
#include "ground/runlog.hpp"
#include "ground/session/budget.hpp"
#include "ground/version.hpp"
#include "mcap_compression.hpp"
#include "output_file.hpp"
#include "report.hpp"

namespace ground::cli {
namespace {

// Now, or SOURCE_DATE_EPOCH when set (reproducible runs: two runs with the same arguments
// write byte-identical logs; see protocol/LOGFORMAT.md).
std::string iso_utc_now() {
  std::time_t now = std::time(nullptr);
  if (const char* epoch = std::getenv("SOURCE_DATE_EPOCH")) {
    char* end = nullptr;
    const long long v = std::strtoll(epoch, &end, 10);
    if (end != epoch && *end == '\0' && v >= 0) now = static_cast<std::time_t>(v);
  }
  std::tm tm{};
  gmtime_r(&now, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

std::int64_t steady_us() {
  return std::chrono::duration_cast<std::chrono::microseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

// Live display on stderr: a rewritten status line on a terminal, plain lines otherwise.
class Display {
 public:
  explicit Display(const RunUi& ui) : ui_(ui), tty_(::isatty(STDERR_FILENO) == 1) {}
  ~Display() { clear(); }

  void status(const Session& s, const RunAnalyzer& a, double t_s) {
    if (ui_.quiet) return;
    if (tty_) {
      fmt::print(stderr, "\r{}\x1b[K", status_line(s, a));
      std::fflush(stderr);
      shown_ = true;
    } else if (t_s - last_plain_s_ >= 2.0) {
      // A line that says nothing new (the link lost, waiting to reopen: nothing moves) is
      // printed once.
      std::string line = status_line(s, a);
      if (line != last_plain_) fmt::print(stderr, "ground: {}\n", line);
      last_plain_ = std::move(line);
      last_plain_s_ = t_s;
    }
  }
  void note(const SessionNote& n) {
    const diag::Level level = n.level == SessionNote::Level::kInfo   ? diag::Level::kInfo
                              : n.level == SessionNote::Level::kWarn ? diag::Level::kWarn
                                                                     : diag::Level::kError;
    if (!diag::enabled(level)) return;
    clear();
    diag::log_at(level, static_cast<double>(n.t_us) / 1e6, n.text);
  }
  void clear() {
    if (shown_) {
      fmt::print(stderr, "\r\x1b[K");
      shown_ = false;
    }
  }

 private:
  const RunUi& ui_;
  bool tty_;
  bool shown_ = false;
  double last_plain_s_ = -1e9;
  std::string last_plain_;
};

const char* level_name(SessionNote::Level l) {
  switch (l) {
    case SessionNote::Level::kInfo:
      return "info";
    case SessionNote::Level::kWarn:
      return "warn";
    case SessionNote::Level::kError:
      return "error";
  }
  return "?";
}

// Ctrl-C (SIGINT) and SIGTERM, on the io_context that runs the session: the first asks for a
// controlled STOP, every later one for an ESTOP. The live view's buttons come here too: STOP
// as a first Ctrl-C (once: a STOP already asked for is not asked again), ESTOP as a later one.
class Interrupts {
 public:
  Interrupts(io::asio::io_context& io, std::function<void()> stop, std::function<void()> estop)
      : signals_(io, SIGINT, SIGTERM), stop_(std::move(stop)), estop_(std::move(estop)) {
    arm();
  }
  void cancel() { signals_.cancel(); }
  void stop_button() {
    if (count_ == 0) interrupt();
  }
  void estop_button() {
    count_ = std::max(count_, 1);
    interrupt();
  }

 private:
  void interrupt() { (++count_ == 1 ? stop_ : estop_)(); }
  void arm() {
    signals_.async_wait([this](const boost::system::error_code& ec, int) {
      if (ec) return;
      interrupt();
      arm();
    });
  }
  io::asio::signal_set signals_;
  std::function<void()> stop_, estop_;
  int count_ = 0;
};

// The page's STOP and ESTOP buttons: as Ctrl-C (the replay's commands mean nothing here).
void view_commands(io::ViewServer& server, Interrupts& interrupts) {
  server.on_command = [&interrupts](const ViewCommand& c) {
    if (c.kind == ViewCommand::Kind::kStop) interrupts.stop_button();
    if (c.kind == ViewCommand::Kind::kEstop) interrupts.estop_button();
  };
}

}  // namespace

int exit_code_for(Outcome o) {
  switch (o) {
    case Outcome::kCompleted:
      return kExitOk;
    case Outcome::kLinkLost:
      return kExitLink;
    case Outcome::kRefused:
    case Outcome::kFaulted:
      return kExitRobot;
    case Outcome::kInterrupted:
      return kExitInterrupted;
    case Outcome::kPending:
      return kExitFailure;
  }
  return kExitFailure;
}

nlohmann::json base_header(const std::vector<std::string>& argv, const RunTarget& target) {
  nlohmann::json h;
  h["tool"] = "ground";
  h["tool_version"] = kVersion;
  h["command_line"] = argv;
  h["port"] = target.emulate ? std::string("emulator") : target.port;
  if (!target.emulate) h["baud"] = target.link.baud;
  h["wall_clock_start"] = iso_utc_now();
  if (target.emulate && target.scenario) {
    h["scenario"] = target.scenario->to_json();
    h["time_base"] = "virtual";
  } else {
    h["time_base"] = "monotonic";
  }
  return h;
}

// The line's byte rate each way [B/s]: --link-rate, else a tty's baud, the emulated link's
// (the slower direction), or that of a 115200 baud serial line (TCP, RFCOMM, an unlimited
// emulated link). 8N1: 10 bit times per byte.
double link_byte_rate(unsigned link_rate_bps, const RunTarget& target, std::string& source) {
  if (link_rate_bps > 0) {
    source = fmt::format("--link-rate {}", link_rate_bps);
    return detail::serial_byte_rate(link_rate_bps);
  }
  if (target.emulate && target.scenario) {
    unsigned baud = 0;
    for (unsigned b : {target.scenario->uplink.baud, target.scenario->downlink.baud})
      if (b > 0 && (baud == 0 || b < baud)) baud = b;
    if (baud > 0) {
      source = fmt::format("the emulated link's {} baud", baud);
      return detail::serial_byte_rate(baud);
    }
    source = "an unlimited emulated link, taken as 115200 baud";
    return detail::serial_byte_rate(115200);
  }
  if (!target.emulate && io::parse_link_spec(target.port).kind == io::LinkKind::kSerial) {
    source = fmt::format("--baud {}", target.link.baud);
    return detail::serial_byte_rate(target.link.baud);
  }
  source = "no --link-rate: taken as a 115200 baud serial line";
  return detail::serial_byte_rate(115200);
}

nlohmann::json session_header(const SessionConfig& cfg, const std::string& anchor,
                              double link_timeout_s) {
  return {{"period_ms", cfg.period_ms},
          {"lead_s", cfg.lead_s},
          {"start_delay_ms", cfg.start_delay_ms},
          {"align_s", cfg.align_s},
          {"stop_decel_mps2", cfg.stop_decel_mps2},
          {"settle_s", cfg.settle_s},
          {"anchor", anchor},
          {"resume", cfg.resume},
          {"link_timeout_s", link_timeout_s}};
}

namespace {

// The reference of a segment as the live view draws it: at most 2000 points, 20 ms apart or
// more [m].
std::vector<std::array<double, 2>> reference_path(const Trajectory& t) {
  const double d = t.duration();
  const int n = std::clamp(static_cast<int>(d / 0.02), 1, 2000);
  std::vector<std::array<double, 2>> out;
  out.reserve(static_cast<std::size_t>(n) + 1);
  for (int i = 0; i <= n; ++i) {
    const RefSample s = t.sample(d * i / n);
    out.push_back({s.p.x(), s.p.y()});
  }
  return out;
}

}  // namespace

RunResult execute_run(Session& session, const RunTarget& target, const RunUi& ui,
                      nlohmann::json header, const AnalyzerOptions& analysis) {
  RunResult result;
  RunAnalyzer analyzer(analysis);
  Display display(ui);
  io::asio::io_context io;

  // --view: served before anything is opened (a port in use: nothing opened yet), fed by the
  // analyzer (points, events), the notes, and every update tick the phase and the link.
  std::unique_ptr<LiveView> view;
  std::optional<Micros> first_byte_us;  // session time of the run's first byte (the feed's t 0)
  const Trajectory* shown_segment = nullptr;
  if (ui.view && ui.view->given()) {
    view = std::make_unique<LiveView>(
        io, *ui.view,
        nlohmann::json{{"mode", "tx"}, {"title", ui.title}, {"settle_s", analysis.settle_s}});
    analyzer.set_observer(&view->feed());
    view->server().before_update = [&] {
      LiveFeed& f = view->feed();
      f.set_phase(phase_name(session.phase()));
      f.set_link(analyzer.live_link());
      if (&session.segment() != shown_segment) {
        shown_segment = &session.segment();
        f.set_reference(reference_path(session.segment()));
      }
    };
  }
  // The run is over: its last state and outcome to the page, then the view closes.
  auto finish_view = [&] {
    if (!view) return;
    view->server().before_update();
    view->feed().set_outcome(outcome_name(session.outcome()), session.outcome_text(),
                             exit_code_for(session.outcome()));
    view->server().finish();
  };

  // The time base of the records: the host monotonic clock for a real link (set once the
  // driver's clock starts), virtual time for the in-process emulator.
  std::int64_t epoch_us = 0;
  std::unique_ptr<io::RunLogWriter> log;
  // The file is created before the port is touched (a log that cannot be created is a usage
  // error with nothing opened); its header, which holds the port's clock, is written once the
  // port is open, before the first byte is sent. A port that cannot be opened leaves no empty
  // log behind.
  auto create_log = [&] {
    if (ui.log_path.empty()) return;
    std::error_code ec;
    std::string why;
    // "-": stdout, which then points at stderr (create_stdout): the summary goes there.
    if (ui.log_path == "-" && ui.json)
      throw Exit(kExitUsage, "--log - and --json: both would be on stdout");
    log = ui.log_path == "-" ? io::RunLogWriter::create_stdout(ec, why)
                             : io::RunLogWriter::create_file(ui.log_path, ec, why);
    if (!log) throw Exit(kExitUsage, why);
  };
  auto open_log = [&] {
    if (!log) return;
    header["monotonic_start_us"] = epoch_us;
    std::error_code ec;
    std::string why;
    if (!log->write_header(header, ec, why)) {
      log->discard();
      throw Exit(kExitUsage, why);
    }
  };
  // A write error on the log (a full disk) is said at once, and once.
  bool log_error_said = false;
  auto check_log = [&] {
    if (!log || !log->error() || log_error_said) return;
    log_error_said = true;
    display.clear();
    fmt::print(stderr,
               "ground: warning: cannot write the run log {}: {}; the run goes on, the log "
               "is incomplete\n",
               log->path(), log->error().message());
  };

  // --mcap: the temporary file created now (a path that cannot be written: exit 2 before
  // anything is opened); the exporter once the header is complete (open_log), fed the same
  // records as the log; renamed into place at the end, whatever the outcome.
  std::optional<StreamedOutputFile> mcap_file;
  std::unique_ptr<McapRunExporter> mcap;
  if (!ui.mcap_path.empty()) {
    if (ui.mcap_path == "-" && (ui.json || ui.log_path == "-"))
      throw Exit(kExitUsage, fmt::format("--mcap - and {}: both would be on stdout",
                                         ui.json ? "--json" : "--log -"));
    mcap_file.emplace(ui.mcap_path, "--mcap");
  }
  auto open_mcap = [&] {
    if (!mcap_file) return;
    header["monotonic_start_us"] = epoch_us;
    mcap = std::make_unique<McapRunExporter>(
        [&mcap_file](std::span<const std::uint8_t> b) { mcap_file->write(b); }, header,
        fmt::format("ground {}", kVersion), mcap_compression(ui.mcap_compression));
  };

  auto on_bytes = [&](runlog::RecordKind kind, Micros t, std::span<const std::uint8_t> bytes) {
    if (!first_byte_us) first_byte_us = t;
    if (mcap) mcap->record(kind, static_cast<std::uint64_t>(epoch_us + t), bytes);
    if (log) {
      log->record(kind, static_cast<std::uint64_t>(epoch_us + t), bytes);
      check_log();
    }
    if (kind == runlog::RecordKind::kTx) {
      analyzer.tx(epoch_us + t, bytes);
    } else {
      analyzer.rx(epoch_us + t, bytes);
    }
  };
  auto on_note = [&](const SessionNote& n) {
    display.note(n);
    if (view) {
      view->feed().note(static_cast<double>(n.t_us - first_byte_us.value_or(n.t_us)) / 1e6,
                        level_name(n.level), n.text);
    }
    if (mcap) {
      const std::string text =
          nlohmann::json{{"level", level_name(n.level)}, {"text", n.text}}.dump();
      mcap->record(runlog::RecordKind::kNote, static_cast<std::uint64_t>(epoch_us + n.t_us),
                   std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
    }
    if (log) {
      log->note(static_cast<std::uint64_t>(epoch_us + n.t_us),
                {{"level", level_name(n.level)}, {"text", n.text}});
      check_log();
    }
  };

  // Said once the port is open (or the emulator built): a port that cannot be opened says only
  // that.
  auto say_plan = [&] {
    if (!ui.plan_text.empty())
      display.note(SessionNote{0, SessionNote::Level::kInfo, ui.plan_text});
  };
  create_log();
  if (target.emulate) {
    open_log();
    open_mcap();
    say_plan();
    emu::EmuRobot robot(*target.scenario);
    emu::InProcessRun run(session, robot, *target.scenario);
    run.on_bytes = on_bytes;
    run.on_note = on_note;
    RunningStats truth_stats;
    std::unique_ptr<io::RunLogWriter> truth_log;
    if (!target.truth_log.empty()) {
      std::error_code ec;
      std::string why;
      nlohmann::json th = header;
      th["truth_log"] = true;
      truth_log = io::RunLogWriter::create(target.truth_log, th, ec, why);
      if (!truth_log) throw Exit(kExitUsage, why);
    }
    double last_status_s = -1;
    run.on_truth = [&](const emu::Truth& tr) {
      if (tr.has_ref && tr.traj_time_s >= analysis.settle_s && session.phase() == Phase::kRunning) {
        truth_stats.add(tr.err_m);
      }
      if (truth_log) {
        const auto payload = emu::encode_truth(tr);
        truth_log->record(runlog::RecordKind::kTruth, static_cast<std::uint64_t>(tr.t_s * 1e6),
                          payload);
      }
      if (target.realtime && tr.t_s - last_status_s >= 0.2) {
        display.status(session, analyzer, tr.t_s);
        last_status_s = tr.t_s;
      }
    };
    // Virtual time on the io_context, so that a signal's handler runs between steps.
    io::Executor exec(io, run, io::Executor::Time::kVirtual);
    exec.set_target_realtime_rate(target.realtime ? 1.0 : 0.0);
    Interrupts interrupts(
        io, [&] { run.request_stop(); }, [&] { run.request_estop(); });
    if (view) view_commands(view->server(), interrupts);
    exec.on_done = [&] {
      interrupts.cancel();
      finish_view();
    };
    exec.start();
    io.run();
    if (truth_stats.count() > 0) {
      result.true_rms_m = truth_stats.rms();
      result.true_max_m = truth_stats.max();
    }
    if (truth_log) truth_log->close();
  } else {
    std::error_code ec;
    std::string why;
    std::unique_ptr<io::Link> link = io::open_link(io, target.port, target.link, ec, why);
    if (!link) {
      if (log) log->discard();
      // A device that is not a tty (/dev/null) is a usage error: no byte was sent.
      throw Exit(ec == std::errc::inappropriate_io_control_operation ? kExitUsage : kExitLink, why);
    }
    say_plan();
    io::DriverOptions dopt;
    dopt.spec = target.port;
    dopt.link = target.link;
    dopt.reopen_for = target.reopen_for;
    io::SessionDriver driver(io, session, dopt);
    // Record times are the driver's clock put on the host monotonic clock.
    epoch_us = steady_us() - driver.now();
    open_log();
    open_mcap();
    driver.attach(std::move(link));
    driver.on_bytes = on_bytes;
    driver.on_note = on_note;
    driver.on_status = [&](Micros t) {
      display.status(session, analyzer, static_cast<double>(t) / 1e6);
      if (log) log->flush_if_due();
      check_log();
    };
    Interrupts interrupts(
        io, [&] { driver.request_stop(); }, [&] { driver.request_estop(); });
    if (view) view_commands(view->server(), interrupts);
    io::asio::steady_timer guard(io);
    driver.on_done = [&] {
      finish_view();
      // The last bytes are out: give the kernel a moment, then stop.
      guard.expires_after(std::chrono::milliseconds(50));
      guard.async_wait([&](const boost::system::error_code&) { io.stop(); });
    };
    driver.start();
    // If the final writes never complete (a dead port), stop 1 s after the session ended.
    while (!io.stopped()) {
      io.run_for(std::chrono::milliseconds(100));
      if (driver.done()) {
        io.run_for(std::chrono::milliseconds(1000));
        break;
      }
    }
    interrupts.cancel();
  }
  display.clear();

  result.outcome = session.outcome();
  result.outcome_text = session.outcome_text();
  result.summary = analyzer.summary();
  result.exit_code = exit_code_for(result.outcome);

  nlohmann::json summary = result.summary.to_json();
  summary["outcome"] = outcome_name(result.outcome);
  summary["outcome_text"] = result.outcome_text;
  summary["exit_code"] = result.exit_code;
  if (result.true_rms_m) {
    summary["tracking"]["true_rms_err_m"] = *result.true_rms_m;
    summary["tracking"]["true_max_err_m"] = *result.true_max_m;
  }
  std::string log_text;
  if (log) summary["log"] = log->path();
  const nlohmann::json summary_note = {{"summary", summary}};
  const auto summary_t_us = static_cast<std::uint64_t>(epoch_us) +
                            static_cast<std::uint64_t>(result.summary.duration_s * 1e6);
  std::string mcap_text;
  if (mcap) {
    // The same summary NOTE as the log's: the MCAP's "run_summary" metadata.
    const std::string text = summary_note.dump();
    mcap->record(runlog::RecordKind::kNote, summary_t_us,
                 std::span(reinterpret_cast<const std::uint8_t*>(text.data()), text.size()));
    mcap->finish();
    try {
      mcap_file->commit();
      mcap_text =
          fmt::format("{} ({} messages)", mcap_file->name(), mcap->writer().message_count());
    } catch (const Exit& e) {
      diag::error("{}", e.what());
      mcap_text = fmt::format("{} NOT WRITTEN", mcap_file->name());
      if (result.exit_code == kExitOk) result.exit_code = kExitFailure;
      summary["exit_code"] = result.exit_code;
    }
    summary["mcap"] = mcap_text;
  }
  if (log) {
    log->note(summary_t_us, summary_note);
    log->close();
    check_log();
    log_text = log->path();
    if (log->error()) {
      // The log stops at its last whole record: say where, and exit 5 if the run itself
      // succeeded (a run that failed keeps its own code; the warning said it all the same).
      const auto last = log->last_whole_t_us();
      log_text = fmt::format(
          "{} INCOMPLETE ({}): {} records, up to t = {}", log->path(), log->error().message(),
          log->records_written(),
          last ? fmt::format("{:.3f} s",
                             static_cast<double>(static_cast<std::int64_t>(*last) - epoch_us) / 1e6)
               : std::string("(no record)"));
      summary["log_incomplete"] = log_text;
      if (result.exit_code == kExitOk) result.exit_code = kExitLogIncomplete;
      summary["exit_code"] = result.exit_code;
    }
  }

  if (ui.json) {
    fmt::print("{}\n", summary.dump(2));
  } else {
    Report r;
    r.title = ui.title.empty() ? "run summary" : "run summary: " + ui.title;
    r.add("outcome",
          fmt::format("{}{}", outcome_name(result.outcome),
                      result.outcome_text.empty() ? "" : " (" + result.outcome_text + ")"));
    add_summary_rows(r, result.summary, analysis.settle_s);
    if (result.true_rms_m) {
      r.add("true error (emulator)",
            fmt::format("rms {}, max {}", format_length(*result.true_rms_m),
                        format_length(*result.true_max_m)));
    }
    if (log) r.add("log", log_text);
    if (mcap) r.add("mcap", mcap_text);
    if (view)
      r.add("live view",
            fmt::format("{} ({} updates sent)", view->url(), view->server().updates_sent()));
    fmt::print("{}", r.str());
  }
  return result;
}

}  // namespace ground::cli
