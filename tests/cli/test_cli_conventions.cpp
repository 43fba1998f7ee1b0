// The conventions every subcommand follows, run as the real binary in a separate process:
// `-` for stdout/stdin, --json, --version, the usage line and "did you mean", per-subcommand
// exit codes, the config search and `ground config`, and the diagnostics (one format, -q,
// -v, --log-level, --diag-log as JSON lines, colour only on a terminal and never with
// NO_COLOR).
#include <gmock/gmock.h>
#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <string>

#include "support.hpp"

namespace {

using ::testing::HasSubstr;
using ::testing::Not;
using ::testing::StartsWith;

using Result = ground::test::ShellResult;
using ground::test::ground;
using ground::test::scratch;
using ground::test::slurp;

const std::string kConfig = std::string(GROUND_SOURCE_DIR) + "/config";

std::size_t lines(const std::string& s) {
  std::size_t n = 0;
  for (char c : s) n += c == '\n';
  return n;
}

// ---- `-` ------------------------------------------------------------------------------------

TEST(Dash, TrajCsvDashWritesTheSamplesToStdoutAndTheResultToStderr) {
  const Result r = ground("traj line --length 0.5 --dt 0.1 --csv -");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_FALSE(std::filesystem::exists("-")) << "a file named - was written";
  // line 0.5 m at 0.2 m/s with ramps of 1.2 s: 0.5 / 0.2 + 1.2 = 3.7 s; samples every 0.1 s
  // from 0 plus the end: 37 + 1 = 38 rows under the header.
  EXPECT_THAT(r.out, StartsWith("t_s,x_m,y_m,"));
  EXPECT_EQ(lines(r.out), 39u) << r.out;
  EXPECT_THAT(r.err, HasSubstr("duration       3.700 s\n"));
  EXPECT_THAT(r.err, HasSubstr("csv            stdout (38 samples every 0.1 s)\n"));
}

TEST(Dash, TrajSvgDashWritesTheSvgToStdout) {
  const Result r = ground("traj circle --svg -");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, StartsWith("<svg"));
  EXPECT_THAT(r.out, HasSubstr("</svg>"));
  EXPECT_THAT(r.err, HasSubstr("svg            stdout\n"));
}

TEST(Dash, TwoOutputsOnStdoutAreRefused) {
  const Result both = ground("traj circle --csv - --svg -");
  EXPECT_EQ(both.code, 2);
  EXPECT_EQ(both.err, "ground: error: --csv - and --svg -: only one can be stdout\n");
  const Result json = ground("traj circle --csv - --json");
  EXPECT_EQ(json.code, 2);
  EXPECT_EQ(json.err, "ground: error: --json and --csv -: both would be on stdout\n");
}

TEST(Dash, ReplayDashReadsTheLogFromStdin) {
  const std::string log = scratch("run.glog");
  const Result tx = ground("tx --traj line --length 0.3 --emulate -q --log " + log);
  ASSERT_EQ(tx.code, 0) << tx.err;
  const Result from_file = ground("replay --json " + log);
  const Result from_stdin = ground("replay --json - < " + log);
  ASSERT_EQ(from_stdin.code, 0) << from_stdin.err;
  ASSERT_EQ(from_file.code, 0) << from_file.err;
  // The same analysis either way, but for the name of the log.
  auto j_file = nlohmann::json::parse(from_file.out),
       j_stdin = nlohmann::json::parse(from_stdin.out);
  j_file.erase("log");
  j_stdin.erase("log");
  EXPECT_EQ(j_file, j_stdin);
  // Not a run log on stdin: named as stdin.
  const Result bad = ground("replay - < /dev/null");
  EXPECT_EQ(bad.code, 2);
  EXPECT_THAT(bad.err, StartsWith("ground: error: stdin: "));
  std::filesystem::remove(log);
}

// ---- --json ---------------------------------------------------------------------------------

TEST(Json, TrajPrintsItsResultAsJson) {
  const Result r = ground("traj circle --radius 0.5 --json --robot robot.json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  // As TrajCli.CirclePrintsDurationLengthAndPeaks: 2 pi 0.5 / 0.2 + 1.2 = 16.908 s, pi m.
  EXPECT_NEAR(j.at("duration_s").get<double>(), 16.908, 1e-3);
  EXPECT_NEAR(j.at("length_m").get<double>(), 3.14159, 1e-4);
  EXPECT_NEAR(j.at("peak_yaw_rate_radps").get<double>(), 0.4, 1e-4);
  EXPECT_EQ(j.at("limits").at("pass"), true);
}

TEST(Json, GainsPrintsTheReportAsJson) {
  const Result r = ground("gains --json");
  ASSERT_EQ(r.code, 0) << r.err;
  const auto j = nlohmann::json::parse(r.out);
  EXPECT_EQ(j.at("controller"), "h2");
  EXPECT_EQ(j.at("pass"), true);
  EXPECT_EQ(j.at("gains"), kConfig + "/gains.json");
  ASSERT_TRUE(j.at("checks").is_array());
  EXPECT_FALSE(j.at("checks").empty());
  for (const auto& c : j.at("checks")) EXPECT_NE(c.at("status"), "FAIL") << c.dump();
  // eta = alpha2 g211, as the text report derives it.
  const auto& w = j.at("h2_weights");
  EXPECT_NEAR(j.at("h2").at("eta").get<double>(),
              w.at("alpha2").get<double>() * w.at("g211").get<double>(), 1e-12);
}

// ---- the command line -----------------------------------------------------------------------

TEST(CommandLine, VersionNamesTheCommitAndTheBuildType) {
  const Result r = ground("--version");
  ASSERT_EQ(r.code, 0) << r.err;
  std::istringstream in(r.out);
  std::string version, commit, type;
  std::getline(in, version);
  std::getline(in, commit);
  std::getline(in, type);
  EXPECT_THAT(version, StartsWith("ground 0."));
  // 12 hex digits of the checkout's HEAD (maybe "-dirty"), or "unknown" outside git.
  EXPECT_THAT(commit, testing::MatchesRegex("commit ([0-9a-f]{12}(-dirty)?|unknown)"));
  EXPECT_THAT(type, testing::MatchesRegex("build type [A-Za-z]+"));
}

TEST(CommandLine, UsageSaysGroundWhateverPathStartedIt) {
  const Result r = ground("gains --help");
  ASSERT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("Usage: ground gains "));
  EXPECT_THAT(r.out, Not(HasSubstr(GROUND_BINARY)));
}

TEST(CommandLine, AnUnknownSubcommandGetsASuggestion) {
  const Result txx = ground("txx --emulate");
  EXPECT_EQ(txx.code, 2);
  EXPECT_EQ(txx.err,
            "ground: error: unknown subcommand txx; did you mean tx?\n"
            "Run `ground --help` for the subcommands.\n");
  const Result rep = ground("repaly x.glog");
  EXPECT_THAT(rep.err, HasSubstr("unknown subcommand repaly; did you mean replay?"));
  const Result far = ground("zzzzzzzz");
  EXPECT_EQ(far.code, 2);
  EXPECT_THAT(far.err, HasSubstr("unknown subcommand zzzzzzzz; the subcommands are bench, "));
}

TEST(CommandLine, EachSubcommandsHelpListsItsOwnExitCodes) {
  const Result tx = ground("tx --help");
  EXPECT_THAT(tx.out, HasSubstr("Exit codes: 0 done, 2 usage"));
  EXPECT_THAT(tx.out, Not(HasSubstr("1 a check failed")));
  const Result gains = ground("gains --help");
  EXPECT_THAT(gains.out, HasSubstr("Exit codes: 0 all checks pass, 1 a check failed, 2 "));
  EXPECT_THAT(gains.out, Not(HasSubstr("3 link")));
  const Result ports = ground("ports --help");
  EXPECT_THAT(ports.out, HasSubstr("Exit codes: 0 done (also when no port is found), 2 usage"));
  for (const char* sub : {"bench", "completion", "config", "emu", "replay", "traj"}) {
    const Result r = ground(std::string(sub) + " --help");
    EXPECT_EQ(r.code, 0) << sub;
    EXPECT_EQ(r.out.find("Exit codes:"), r.out.rfind("Exit codes:")) << sub << ": listed twice";
    EXPECT_THAT(r.out, HasSubstr("Exit codes:")) << sub;
  }
}

TEST(CommandLine, HelpShowsDefaultsAndRangesInOneStyle) {
  const Result r = ground("tx --help");
  // A number option and a trajectory field read the same way.
  EXPECT_THAT(r.out, HasSubstr("Reference kept buffered ahead of the robot [s] (default 0.5, in "
                               "[0.05, 10])"));
  EXPECT_THAT(r.out, HasSubstr("Circle: radius [m] (default 0.5, in [0.01, 1000])"));
  EXPECT_THAT(r.out, HasSubstr("--lap-time FLOAT"));
  EXPECT_THAT(r.out, HasSubstr("--sample-period-ms UINT"));
  // CLI11's own forms are not shown.
  EXPECT_THAT(r.out, Not(HasSubstr("=0.5")));
  EXPECT_THAT(r.out, Not(HasSubstr(" in [0.05 - 10]")));
  EXPECT_THAT(r.out, Not(HasSubstr("--period")));
}

// ---- the config search ----------------------------------------------------------------------

// Runs the test's commands from a fresh directory with the environment given, then goes back.
class Scratch {
 public:
  Scratch() : back_(std::filesystem::current_path()) {
    dir_ = std::filesystem::temp_directory_path() / scratch("conf");
    std::filesystem::create_directories(dir_);
    std::filesystem::current_path(dir_);
    saved_ = std::getenv("GROUND_CONFIG_DIR");
    saved_xdg_ = std::getenv("XDG_CONFIG_HOME") ? std::getenv("XDG_CONFIG_HOME") : "";
  }
  ~Scratch() {
    std::filesystem::current_path(back_);
    ::setenv("GROUND_CONFIG_DIR", saved_.c_str(), 1);
    if (saved_xdg_.empty()) {
      ::unsetenv("XDG_CONFIG_HOME");
    } else {
      ::setenv("XDG_CONFIG_HOME", saved_xdg_.c_str(), 1);
    }
    std::error_code ec;
    std::filesystem::remove_all(dir_, ec);
  }
  const std::filesystem::path& dir() const { return dir_; }

 private:
  std::filesystem::path back_, dir_;
  std::string saved_, saved_xdg_;
};

TEST(ConfigSearch, EachFileComesFromTheFirstDirectoryHoldingIt) {
  Scratch here;
  // ./config holds only gains.json; $XDG_CONFIG_HOME/ground holds robot.json; the environment
  // names no directory: robot.json from XDG, gains.json from ./config.
  std::filesystem::create_directories("config");
  std::filesystem::copy_file(kConfig + "/gains.json", "config/gains.json");
  std::filesystem::create_directories("xdg/ground");
  std::filesystem::copy_file(kConfig + "/robot.json", "xdg/ground/robot.json");
  ::unsetenv("GROUND_CONFIG_DIR");
  ::setenv("XDG_CONFIG_HOME", (here.dir() / "xdg").c_str(), 1);
  const Result r = ground("config");
  EXPECT_EQ(r.code, 0) << r.err;
  EXPECT_THAT(r.out, HasSubstr("$XDG_CONFIG_HOME/ground  " +
                               (here.dir() / "xdg/ground/robot.json").string() + "\n"));
  EXPECT_THAT(r.out, HasSubstr("./config                 config/gains.json\n"));
  // No scenarios here: the ones found are none of the source tree's.
  EXPECT_THAT(r.out, Not(HasSubstr("scenarios/nominal.json")));
  // --config-dir wins over everything, $GROUND_CONFIG_DIR over ./config.
  ::setenv("GROUND_CONFIG_DIR", kConfig.c_str(), 1);
  const Result env = ground("config --json");
  ASSERT_EQ(env.code, 0) << env.err;
  const auto j = nlohmann::json::parse(env.out);
  EXPECT_EQ(j.at("files").at(0).at("origin"), "$GROUND_CONFIG_DIR");
  EXPECT_EQ(j.at("files").at(1).at("origin"), "$GROUND_CONFIG_DIR");
  std::filesystem::create_directories("mine");
  std::filesystem::copy_file(kConfig + "/robot.json", "mine/robot.json");
  const Result given = ground("config --config-dir mine");
  EXPECT_THAT(given.out, HasSubstr("--config-dir             mine/robot.json\n"));
  // The search's order is printed under the files.
  EXPECT_THAT(given.out, HasSubstr("Searched in this order"));
}

TEST(ConfigSearch, NothingFoundIsAClearErrorNamingWhereItLooked) {
  Scratch here;
  ::unsetenv("GROUND_CONFIG_DIR");
  ::setenv("XDG_CONFIG_HOME", (here.dir() / "nothing").c_str(), 1);
  if (std::filesystem::exists("/etc/ground/robot.json")) GTEST_SKIP() << "/etc/ground is set up";
  // The build tree's binary has no share/ground beside it and no compiled-in source path.
  const Result r = ground("gains");
  EXPECT_EQ(r.code, 2);
  EXPECT_THAT(r.err, StartsWith("ground: error: no gains.json found: looked in "));
  EXPECT_THAT(r.err, HasSubstr("(see `ground config`)"));
  // Not the source tree's config/ (only <build>/../share/ground, from the binary's place).
  EXPECT_THAT(r.err, Not(HasSubstr(kConfig)));
  const Result bad = ground("gains --config-dir no_such_dir");
  EXPECT_EQ(bad.code, 2);
  EXPECT_EQ(bad.err, "ground: error: --config-dir no_such_dir: not a directory\n");
  const Result scen = ground("tx --traj circle --emulate --config-dir " + kConfig +
                             " --scenario no_such --no-log -q");
  EXPECT_EQ(scen.code, 2);
  EXPECT_THAT(scen.err, HasSubstr("scenario no_such: no scenarios/no_such.json in the config "
                                  "search"));
  EXPECT_THAT(scen.err, HasSubstr("scenarios found: all_effects, lossy, nominal"));
}

// ---- diagnostics ----------------------------------------------------------------------------

TEST(Diagnostics, QuietLeavesOnlyWarningsAndErrors) {
  const Result loud = ground("tx --traj line --length 0.3 --emulate --no-log");
  ASSERT_EQ(loud.code, 0) << loud.err;
  const Result quiet = ground("tx --traj line --length 0.3 --emulate --no-log -q");
  ASSERT_EQ(quiet.code, 0) << quiet.err;
  EXPECT_THAT(loud.err, HasSubstr("ground: ["));  // information at run times
  EXPECT_EQ(quiet.err, "");
  // The summary is a result, not a diagnostic: -q keeps it.
  EXPECT_EQ(loud.out, quiet.out);
  EXPECT_FALSE(quiet.out.empty());
  // --log-level wins: off hides even errors, the exit code still tells.
  const Result off = ground("gains no_such.json --log-level off");
  EXPECT_EQ(off.code, 2);
  EXPECT_EQ(off.err, "");
  const Result both = ground("gains -q -v");
  EXPECT_EQ(both.code, 2);
  EXPECT_THAT(both.err, HasSubstr("excludes"));
}

TEST(Diagnostics, DiagLogWritesEveryMessageAsAJsonLine) {
  const std::string file = scratch("diag.jsonl");
  std::filesystem::remove(file);
  const Result r = ground("tx --traj line --length 0.3 --emulate --no-log --diag-log " + file);
  ASSERT_EQ(r.code, 0) << r.err;
  const Result e = ground("gains no_such.json --diag-log " + file);
  ASSERT_EQ(e.code, 2);
  std::istringstream in(slurp(file));
  std::string line;
  int infos = 0, errors = 0, timed = 0;
  std::string last_msg;
  while (std::getline(in, line)) {
    const auto j = nlohmann::json::parse(line);  // each line one object
    EXPECT_THAT(j.at("time").get<std::string>(),
                testing::MatchesRegex("[0-9]{4}-[0-9]{2}-[0-9]{2}T[0-9:]{8}\\.[0-9]{3}Z"));
    infos += j.at("level") == "info";
    errors += j.at("level") == "error";
    timed += j.at("t_s").is_number();
    last_msg = j.at("msg");
  }
  EXPECT_GT(infos, 0);
  EXPECT_GT(timed, 0);  // the run's messages carry the run time
  EXPECT_EQ(errors, 1);
  // Appended (the second run's error is last), the same text as on stderr.
  EXPECT_EQ("ground: error: " + last_msg + "\n", e.err);
  // A --diag-log that cannot be opened is a usage error.
  const Result bad = ground("gains --diag-log /no/such/dir/x.jsonl");
  EXPECT_EQ(bad.code, 2);
  EXPECT_THAT(bad.err, StartsWith("ground: error: --diag-log /no/such/dir/x.jsonl: cannot open"));
  std::filesystem::remove(file);
}

// Under `script` (util-linux), stderr is a pseudo-terminal: colour, unless NO_COLOR is set.
TEST(Diagnostics, ColourOnlyOnATerminalAndNeverWithNoColor) {
  if (std::system("command -v script >/dev/null 2>&1") != 0) GTEST_SKIP() << "no script(1)";
  const std::string out = scratch("tty.txt");
  const std::string cmd = std::string("TERM=xterm script -qec \"'") + GROUND_BINARY +
                          "' gains no_such.json\" /dev/null > " + out;
  ::unsetenv("NO_COLOR");
  std::system(cmd.c_str());
  const std::string coloured = slurp(out);
  EXPECT_THAT(coloured, HasSubstr("ground: \x1b["));  // an escape around "error"
  EXPECT_THAT(coloured, HasSubstr("error\x1b[m: no_such.json"));
  std::system(("NO_COLOR=1 " + cmd).c_str());
  const std::string plain = slurp(out);
  EXPECT_THAT(plain, HasSubstr("ground: error: no_such.json"));
  EXPECT_THAT(plain, Not(HasSubstr("\x1b[")));
  // Not a terminal: never colour.
  const Result piped = ground("gains no_such.json");
  EXPECT_THAT(piped.err, Not(HasSubstr("\x1b[")));
  std::filesystem::remove(out);
}

}  // namespace
