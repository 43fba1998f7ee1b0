// ground config [--json] [--scenarios] [--config-dir DIR]: each config file `ground` would use
// and the directory of the search it came from (as `git config --show-origin` does), then the
// search itself. Exit 1 when robot.json or gains.json is found nowhere.
#include <algorithm>
#include <memory>
#include <string>
#include <vector>

#include <fmt/core.h>
#include <fmt/format.h>
#include <nlohmann/json.hpp>

#include "command.hpp"
#include "options.hpp"
#include "resolve.hpp"

namespace ground::cli {
namespace {

struct ConfigArgs {
  OutputArgs out;
  bool scenarios_only = false;
};

struct Row {
  std::string name;  // "robot.json", "scenarios/lossy.json"
  std::optional<FoundConfig> found;
};

void run(const ConfigArgs& a, Context& ctx) {
  if (a.scenarios_only) {
    for (const std::string& n : scenario_names()) fmt::print("{}\n", n);
    ctx.exit_code = kExitOk;
    return;
  }
  const std::vector<ConfigDir> search = config_search();
  std::vector<Row> rows;
  for (const char* name : {"robot.json", "gains.json"}) {
    rows.push_back({name, find_in_search(name, search)});
  }
  for (const std::string& s : scenario_names()) {
    const std::string name = "scenarios/" + s + ".json";
    rows.push_back({name, find_in_search(name, search)});
  }
  const bool complete = rows[0].found && rows[1].found;
  ctx.exit_code = complete ? kExitOk : kExitFailure;

  if (a.out.json) {
    nlohmann::json files = nlohmann::json::array();
    for (const Row& r : rows) {
      files.push_back({{"name", r.name},
                       {"path", r.found ? nlohmann::json(r.found->path) : nlohmann::json()},
                       {"origin", r.found ? nlohmann::json(r.found->origin) : nlohmann::json()}});
    }
    nlohmann::json dirs = nlohmann::json::array();
    for (const ConfigDir& d : search) {
      dirs.push_back({{"origin", d.origin},
                      {"dir", d.dir.empty() ? nlohmann::json() : nlohmann::json(d.dir)},
                      {"exists", d.exists}});
    }
    fmt::print("{}\n", nlohmann::json{{"files", files}, {"search", dirs}}.dump(2));
    return;
  }

  std::size_t w = 0;
  for (const ConfigDir& d : search) w = std::max(w, d.origin.size());
  for (const Row& r : rows) {
    if (r.found) {
      fmt::print("{:<{}}  {}\n", r.found->origin, w, r.found->path);
    } else {
      fmt::print("{:<{}}  {}\n", "(not found)", w, r.name);
    }
  }
  fmt::print("\nSearched in this order (the first directory holding a file wins):\n");
  for (const ConfigDir& d : search) {
    std::string where = d.dir;
    if (d.dir.empty()) {
      where = d.origin.starts_with("$") ? "not set" : "not given";
    } else if (!d.exists) {
      where += " (no such directory)";
    }
    fmt::print("  {:<{}}  {}\n", d.origin, w, where);
  }
  if (!complete) {
    diag::error(
        "{} found in no directory of the search; install the package's share/ground, or put "
        "the file in ~/.config/ground or --config-dir DIR",
        rows[0].found ? "gains.json" : "robot.json");
  }
}

void setup(CLI::App& app, Context& ctx) {
  auto a = std::make_shared<ConfigArgs>();
  CLI::App* cmd = app.add_subcommand(
      "config",
      "Show the config files ground would use (robot.json, gains.json, scenarios/) and the "
      "directory of the search each came from");
  CLI::App& g = section(*cmd, "Config");
  add_config_dir_option(*cmd, g);
  g.add_flag("--scenarios", a->scenarios_only,
             "Print only the scenario names found, one a line (for scripts and completion)");
  add_output_options(*cmd, a->out, {});
  cmd->footer("Exit codes: 0 done, 1 robot.json or gains.json found nowhere, 2 usage error.");
  cmd->callback([a, &ctx] { run(*a, ctx); });
}

}  // namespace

GROUND_COMMAND("config", setup);

}  // namespace ground::cli
