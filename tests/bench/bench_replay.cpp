// Replay throughput: a synthetic one-hour run at 50 Hz telemetry (real frames from the codec,
// the real log format, RX split across records as a port delivers it; tests/replay/synth_log.hpp)
// written to a file, then read back and summarised by analyze_log(), the code `ground replay`
// runs. Prints a table; the figure to reach (DESIGN.md section 7) is under 1 s for the hour.
//
//   build-x/tests/bench/bench_replay [path/to/ground]
//
// With the ground binary as argument it also times `ground replay LOG --json` end to end.
#include <sys/wait.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <string>

#include <fmt/core.h>

#include "../replay/synth_log.hpp"
#include "ground/analysis.hpp"
#include "ground/runlog.hpp"

namespace {

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

// The best of n runs of f (seconds): the least disturbed by the other work on the machine.
template <class F>
double best_of(int n, F&& f) {
  double best = 1e300;
  for (int i = 0; i < n; ++i) {
    const auto t0 = std::chrono::steady_clock::now();
    f();
    best = std::min(best, seconds_since(t0));
  }
  return best;
}

}  // namespace

int main(int argc, char** argv) {
  using namespace ground;
  testing::LineRun run;
  run.duration_s = 3600.0;
  run.telemetry_end_s = 3599.98;
  run.offset_m = [](double t) { return 0.002 * std::sin(0.7 * t); };
  run.saturated = [](std::size_t j) { return j % 97 == 0; };
  run.rtt_ms = [](std::size_t k) { return 8.0 + static_cast<double>(k % 7); };
  const auto t_synth = std::chrono::steady_clock::now();
  const std::vector<std::uint8_t> bytes = testing::synth_line_run(run);
  const double synth_s = seconds_since(t_synth);

  const std::filesystem::path path =
      std::filesystem::temp_directory_path() / "bench_replay_1h.glog";
  {
    std::ofstream out(path, std::ios::binary | std::ios::trunc);
    out.write(reinterpret_cast<const char*>(bytes.data()),
              static_cast<std::streamsize>(bytes.size()));
  }
  const double mb = static_cast<double>(bytes.size()) / 1e6;

  LogAnalysis a;
  AnalyzerOptions summary_only;
  summary_only.keep_points = false;
  const double read_s = best_of(3, [&] { (void)runlog::read_file(path.string()); });
  const double summary_s = best_of(3, [&] {
    const std::vector<std::uint8_t> data = runlog::read_file(path.string());
    a = analyze_log(data, path.string(), summary_only);
  });
  AnalyzerOptions with_points;
  with_points.keep_points = true;
  std::size_t points = 0;
  const double points_s = best_of(3, [&] {
    const std::vector<std::uint8_t> data = runlog::read_file(path.string());
    points = analyze_log(data, path.string(), with_points).points.size();
  });

  fmt::print(
      "replay of a synthetic one-hour run, 50 Hz telemetry ({} frames, {} records, {:.1f} MB)\n",
      a.summary.telemetry, a.parse.records, mb);
  fmt::print("  (synthesised in {:.2f} s; best of 3 runs each)\n\n", synth_s);
  fmt::print("  {:<44} {:>9} {:>10}\n", "step", "seconds", "MB/s");
  fmt::print("  {:<44} {:>9.3f} {:>10.0f}\n", "read the file", read_s, mb / read_s);
  fmt::print("  {:<44} {:>9.3f} {:>10.0f}\n", "read + parse + decode + summarise", summary_s,
             mb / summary_s);
  fmt::print("  {:<44} {:>9.3f} {:>10.0f}\n",
             fmt::format("same, keeping {} points (CSV, plot)", points), points_s, mb / points_s);
  double binary_s = -1;
  if (argc > 1) {
    const std::string cmd =
        fmt::format("'{}' replay '{}' --json > /dev/null", argv[1], path.string());
    binary_s = best_of(3, [&] {
      const int status = std::system(cmd.c_str());
      if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) fmt::print(stderr, "failed: {}\n", cmd);
    });
    fmt::print("  {:<44} {:>9.3f} {:>10.0f}\n", "ground replay LOG --json (process)", binary_s,
               mb / binary_s);
  }
  fmt::print("\n  summary: rms {:.3f} mm over {} samples, J = {:.4g}, {} pings\n",
             a.summary.rms_err_m * 1e3, a.summary.err_samples, a.summary.h2_cost.value_or(0.0),
             a.summary.rtt_ms.size());
  const double worst = std::max(summary_s, binary_s);
  fmt::print("  target: one hour summarised in < 1 s: {} ({:.3f} s)\n",
             worst < 1.0 ? "met" : "NOT MET", worst);
  if (!std::getenv("BENCH_KEEP")) std::filesystem::remove(path);
  return worst < 1.0 ? 0 : 1;
}
