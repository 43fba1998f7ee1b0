// Golden runs: fixed-seed emulated runs of the real binary write run logs that are compared
// byte for byte with the digests recorded in golden/runs.sha256. A refactor must keep them
// identical; a change that means to alter what goes on the wire (or into the log) regenerates
// them on purpose and says why in its commit:
//
//     GROUND_GOLDEN_UPDATE=1 ctest -R GoldenRun     (rewrites golden/runs.sha256)
//
// Each run starts in a directory of its own holding a copy of config/, with SOURCE_DATE_EPOCH=0
// (the header's wall clock), argv[0] "ground" (what a user's shell passes) and relative file
// names, so nothing in the log depends on the machine, the checkout, the build directory or the
// time.
#include <gtest/gtest.h>

#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>

#include "itest.hpp"

namespace ground::itest {
namespace {

const std::string kGolden = kSource + "/tests/integration/golden/";

struct GoldenCase {
  const char* name;  // the log is <name>.glog
  std::vector<std::string> args;
};

// Each case drives a different part of the session: the reference scenario (clean link with
// latency), a lossy link (selective repeat, copies, retries), a long outage with --resume (link
// loss, reopen, re-anchoring), the baseline controller, and replay's re-streaming.
const std::vector<GoldenCase>& cases() {
  static const std::vector<GoldenCase> c{
      {"circle_reference",
       {"tx", "--traj", "circle", "--emulate", "--scenario", "reference", "--seed", "5"}},
      {"square_lossy",
       {"tx", "--traj", "square", "--emulate", "--scenario", "lossy", "--seed", "3"}},
      {"circle_outage_resume",
       {"tx", "--traj", "circle", "--emulate", "--scenario", "outage.json", "--resume"}},
      {"square_kanayama",
       {"tx", "--traj", "square", "--emulate", "--scenario", "reference", "--controller",
        "kanayama_pi", "--seed", "2"}},
      {"replay_circle", {"replay", "circle_reference.glog", "--to", "emulate", "--speed", "max"}},
  };
  return c;
}

std::string sha256(const std::string& path) {
  const std::string cmd = "sha256sum '" + path + "'";
  std::FILE* p = ::popen(cmd.c_str(), "r");
  if (!p) return "";
  char buf[128] = {};
  const std::size_t n = std::fread(buf, 1, 64, p);
  ::pclose(p);
  return std::string(buf, n);
}

std::map<std::string, std::string> recorded() {
  std::map<std::string, std::string> out;
  std::istringstream in(slurp(kGolden + "runs.sha256"));
  std::string digest, name;
  while (in >> digest >> name) out[name] = digest;
  return out;
}

TEST(GoldenRun, EmulatedRunsWriteTheRecordedLogsByteForByte) {
  const std::string dir = test_dir();
  std::filesystem::copy_file(kGolden + "outage.json", dir + "/outage.json");
  std::filesystem::copy(kSource + "/config", dir + "/config",
                        std::filesystem::copy_options::recursive);
  ::setenv("SOURCE_DATE_EPOCH", "0", 1);
  ::unsetenv("GROUND_CONFIG_DIR");
  const bool update = std::getenv("GROUND_GOLDEN_UPDATE") != nullptr;
  const auto want = recorded();
  std::ostringstream digests;
  for (const GoldenCase& c : cases()) {
    std::vector<std::string> argv{"ground"};
    argv.insert(argv.end(), c.args.begin(), c.args.end());
    const std::string log = std::string(c.name) + ".glog";
    argv.insert(argv.end(), {"--log", log, "--quiet"});
    SpawnOptions opt;
    opt.exe = kGround;
    opt.cwd = dir;
    const RunOutput r =
        run(argv, dir + "/" + c.name + ".out", dir + "/" + c.name + ".err", 60s, opt);
    ASSERT_TRUE(r.status.exited && r.status.code == 0) << c.name << ": " << r.status.str() << "\n"
                                                       << r.err;
    const std::string digest = sha256(dir + "/" + log);
    ASSERT_EQ(digest.size(), 64u) << "sha256sum failed on " << log;
    digests << digest << "  " << log << "\n";
    if (update) continue;
    const auto it = want.find(log);
    ASSERT_NE(it, want.end()) << log << " has no recorded digest in golden/runs.sha256";
    EXPECT_EQ(digest, it->second) << c.name << ": the run log differs from the golden one (kept in "
                                  << dir << "/" << log
                                  << "; compare with `ground replay` of a log written by "
                                  << "the previous commit)";
  }
  if (update) {
    std::ofstream(kGolden + "runs.sha256") << digests.str();
    GTEST_SKIP() << "golden digests rewritten: " << kGolden << "runs.sha256";
  }
}

}  // namespace
}  // namespace ground::itest
