// `ground replay`: reading a run log and reporting it — the summary (table and JSON), the
// comparison of two runs, and the per-telemetry CSV export. The numbers come from
// analyze_log() (ground/analysis.hpp), the same RunAnalyzer `ground tx` runs live.
#pragma once

#include <cstdint>
#include <optional>
#include <ostream>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "ground/analysis.hpp"
#include "report.hpp"

namespace ground::cli::replay {

struct LoadedLog {
  std::string path;
  std::vector<std::uint8_t> stdin_bytes;  // path "-": the log as read (to read it again)
  AnalyzerOptions options;  // as the run used them (header), settle_s maybe overridden
  LogAnalysis analysis;
};

// Reads and analyses a log. settle_s overrides the header's settling time when given;
// keep_points keeps every telemetry point (for the CSV and the plot; the summary needs none).
// @throws ConfigError naming the path: missing or unreadable file, not a run log, a newer
// format version, a corrupt header.
LoadedLog load_log(const std::string& path, std::optional<double> settle_s = std::nullopt,
                   bool keep_points = true);

// "circle, H2, emulator (scenario nominal)" from the header and the recorded gains.
std::string run_title(const LoadedLog& log);
// "H2", "Kanayama+PI" or "?" for RunSummary::controller.
std::string controller_title(const std::string& controller);

// Fields of the recorded summary NOTE that differ from the recomputed summary (dotted paths,
// e.g. "tracking.rms_err_m"); empty when they agree. Only the keys RunSummary::to_json() writes
// are compared (the outcome and the emulator's truth are not in the log's bytes).
std::vector<std::string> differences_from_recorded(const LoadedLog& log);

// The summary table: run, trajectory, recorded outcome, add_summary_rows(), setpoints, log
// integrity (torn tail, corrupt records), agreement with the recorded summary, notes.
Report summary_report(const LoadedLog& log);

// The summary as JSON: the keys of RunSummary::to_json() at the top level (as `ground tx
// --json` prints them) plus "log", "format_version", "integrity", "run", "settle_s",
// "outcome" (recorded, or null), "recorded" (the summary NOTE or null), "matches_recorded"
// (null without a recorded summary), "differences", "notes".
nlohmann::json summary_json(const LoadedLog& log);

// The emulator's true error (rms, max after settling [m]) the run's recorded summary NOTE
// carries (tracking.true_rms_err_m, true_max_err_m: `ground tx --emulate` writes them), if any.
std::optional<std::pair<double, double>> recorded_true_error(const LoadedLog& log);

// Two runs side by side: a table of the metrics (A, B, B/A where a ratio means something).
std::string compare_table(const LoadedLog& a, const LoadedLog& b);
nlohmann::json compare_json(const LoadedLog& a, const LoadedLog& b);

// The CSV columns, in order (time first, SI units in the names; "session" counts the robot's
// accepted HELLOs: its pose estimate restarts at the origin at each).
const std::vector<std::string>& csv_columns();
// One header line, then one row per telemetry frame: plain comma-separated values, '.' as the
// decimal point, no spaces, no quoting; "nan" where there is no reference (has_ref = 0).
// Returns the number of rows written.
std::size_t write_csv(std::ostream& out, const LogAnalysis& analysis);

}  // namespace ground::cli::replay
