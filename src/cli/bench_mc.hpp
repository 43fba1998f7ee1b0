// `ground bench --monte-carlo N`: N robots drawn from a population scenario (emu/scenario.hpp,
// "Populations"), every controller on every draw (paired) on the circle and the square, and
// what the draws say per controller and trajectory: mean, p50, p95 and max of the true RMS error
// after settling, the fraction of failed runs (bench_run.hpp), the paper's cost J, and the paired
// comparison (the fraction of draws where each H2-family controller beats the baseline).
//
// Results are a function of (population file, seed, N, settings) alone: draw k is the
// population's draw(k) whichever thread runs it, so any --jobs gives the same bytes. --shard K/M
// runs the draws [floor((K-1) N / M), floor(K N / M)): the M slices are disjoint and cover
// 0..N-1, and --merge of their JSON files gives the report of the whole run, byte for byte.
//
// The JSON (the format --merge reads):
//   {"ground_bench": "monte_carlo", "format": 1, "population": NAME, "seed": S, "draws": N,
//    "shard": [K, M] | null, "settle_s": s, "trajectories": [...], "controllers": [...],
//    "runs": [{"draw", "draw_seed", "traj", "controller", "rms_m", "max_m", "J",
//              "saturated_pct", "peak_volts", "outcome", "failure"}, ...],   // draw order
//    "summary": {"complete": bool, "rows": [...], "paired": [...]}}
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "bench_run.hpp"
#include "ground/config.hpp"

namespace ground::cli {

struct McOptions {
  std::uint64_t draws = 0;
  unsigned jobs = 1;
  std::string scenario_path;  // the population file
  std::string scenario_name;  // as the report names it
  std::optional<std::uint64_t> seed;
  unsigned shard_index = 1, shard_count = 1;  // K/M
  std::vector<std::string> trajs{"circle", "square"};
  BenchSettings settings;
  bool progress = false;  // a progress bar on stderr
};

// One run of the Monte Carlo bench, as its JSON holds it.
struct McRecord {
  std::uint64_t draw = 0, draw_seed = 0;
  std::string traj, controller;
  double rms_m = 0, max_m = 0, J = 0, saturated_pct = 0, peak_volts = 0;
  std::string outcome, failure;
};

struct McResult {
  std::string population;
  std::uint64_t seed = 0, draws = 0;
  std::optional<std::pair<unsigned, unsigned>> shard;
  double settle_s = 0;
  std::vector<std::string> trajs, controllers;
  std::vector<McRecord> runs;  // by draw, then trajectory, then controller
  double wall_s = 0;           // not in the JSON (it would differ between --jobs)
  double virtual_s = 0;        // ditto
};

// "K/M" with 1 <= K <= M. @throws ConfigError "--shard K/M: ..." naming what is wrong.
std::pair<unsigned, unsigned> parse_shard(const std::string& text);

// Runs the draws of the shard. @throws ConfigError for the population file and its draws.
McResult run_monte_carlo(const McOptions& o, const RobotConfig& robot, const GainsConfig& gains);

// The JSON above (summary included) and back. from_json @throws ConfigError naming `name` and
// what is missing or wrong ("not a ground bench --monte-carlo --json file", a field).
nlohmann::json mc_to_json(const McResult& r);
McResult mc_from_json(const nlohmann::json& j, const std::string& name);
// Combines shards of one run. @throws ConfigError when they are not of the same run
// (population, seed, draws, settings) or share a draw.
McResult mc_merge(const std::vector<std::pair<std::string, McResult>>& parts);

// One CSV line per run, with a header line.
std::string mc_to_csv(const McResult& r);
// The human-readable report (the table of the summary).
std::string mc_report(const McResult& r);

}  // namespace ground::cli
