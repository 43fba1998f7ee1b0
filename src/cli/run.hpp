// Executing a run: the part of `ground tx` that `ground replay --to` reuses. Everything is
// validated before this is called; execute_run() opens the log, then the port (or builds the
// emulator), drives the one Session until it is done, and reports.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "ground/analysis.hpp"
#include "ground/emu/scenario.hpp"
#include "ground/io/link.hpp"
#include "ground/session.hpp"
#include "view.hpp"

namespace ground::cli {

struct RunTarget {
  bool emulate = false;
  std::string port;  // spec, when !emulate
  io::LinkOptions link;
  std::chrono::milliseconds reopen_for{5000};
  std::optional<emu::Scenario> scenario;  // when emulate
  bool realtime = false;                  // emulate: pace to the wall clock
  std::string truth_log;                  // emulate: write the truth here ("" = none)
};

struct RunUi {
  bool quiet = false;
  bool json = false;                      // summary as JSON on stdout
  std::string log_path;                   // "" = no log, "-" = stdout
  std::string mcap_path;                  // "" = none: the run as MCAP, written during the run
  std::string mcap_compression = "zstd";  // its chunks': "zstd" or "none"
  std::string title;                      // "circle, H2, emulator (scenario nominal)"
  std::string plan_text;                  // the link plan, said once the port is open ("" = none)
  const ViewArgs* view = nullptr;         // --view: the live view, when given
};

struct RunResult {
  Outcome outcome = Outcome::kPending;
  std::string outcome_text;
  RunSummary summary;
  std::optional<double> true_rms_m, true_max_m;  // emulator truth after settling
  int exit_code = 1;
};

// The run-log header fields common to every run (tool, version, command line, time, port).
nlohmann::json base_header(const std::vector<std::string>& argv, const RunTarget& target);
// The header's "session": the settings of the session, how the reference was anchored and the
// link timeout as the command line gave it [s].
// The line's byte rate each way [B/s] for the session's pacing and setpoint timeouts
// (SessionConfig::link_byte_rate): link_rate_bps (--link-rate) when > 0, else the tty's baud,
// the emulated link's slower direction, or 115200 baud (TCP, RFCOMM, an unlimited emulated
// link). source: where the rate came from, in words.
double link_byte_rate(unsigned link_rate_bps, const RunTarget& target, std::string& source);

nlohmann::json session_header(const SessionConfig& cfg, const std::string& anchor,
                              double link_timeout_s);

// Maps a session outcome to the documented exit code.
int exit_code_for(Outcome o);

// Runs the session against the target. Throws cli::Exit for a log or port that cannot be
// opened (exit 2 and 3).
RunResult execute_run(Session& session, const RunTarget& target, const RunUi& ui,
                      nlohmann::json header, const AnalyzerOptions& analysis);

}  // namespace ground::cli
