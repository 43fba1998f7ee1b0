// `--port auto` with the real binary: the port scan pointed (GROUND_PORTS_ROOT) at a /dev-like
// tree the test builds, whose candidates are symlinks to real pseudo-terminals. None: exit 2
// naming where it looked; several: exit 2 listing them, nothing sent to either; one: the run
// goes to it (a `ground emu --pty` behind the symlink) and completes.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "itest.hpp"
#include "log_util.hpp"

namespace ground::itest {
namespace {

namespace fs = std::filesystem;
using ::testing::HasSubstr;
using ::testing::Not;

// A /dev + /sys + /proc tree under the test's directory, and GROUND_PORTS_ROOT pointing at it
// for the children spawned while it lives (posix_spawn passes the test's environment on).
struct PortsRoot {
  explicit PortsRoot(const std::string& dir) : root(dir + "/root") {
    fs::create_directories(root / "dev");
    fs::create_directories(root / "sys");
    fs::create_directories(root / "proc");
    ::setenv("GROUND_PORTS_ROOT", root.c_str(), 1);
  }
  ~PortsRoot() { ::unsetenv("GROUND_PORTS_ROOT"); }
  PortsRoot(const PortsRoot&) = delete;
  PortsRoot& operator=(const PortsRoot&) = delete;
  // dev/NAME -> target (a real tty), as udev's links and the kernel's nodes appear.
  void add(const std::string& name, const std::string& target) const {
    fs::create_symlink(target, root / "dev" / name);
  }
  std::string searched() const {
    const std::string d = (root / "dev").string();
    return d + "/serial/by-id/*, " + d + "/ttyUSB*, " + d + "/ttyACM*, " + d + "/rfcomm*";
  }
  fs::path root;
};

const std::vector<std::string> kLine = {"--traj", "line", "--length", "0.2", "--speed", "0.2"};

std::vector<std::string> tx_auto(const std::string& log) {
  std::vector<std::string> a{kGround, "tx"};
  a.insert(a.end(), kLine.begin(), kLine.end());
  a.insert(a.end(), {"--port", "auto", "--log", log});
  return a;
}

TEST(PortAuto, NoCandidateIsRefusedNamingWhereItLooked) {
  const std::string dir = test_dir();
  const PortsRoot tree(dir);
  const RunOutput ports = run({kGround, "ports"}, dir + "/ports.out", dir + "/ports.err", 10s);
  EXPECT_EQ(ports.status.code, 0) << ports.err;
  EXPECT_THAT(ports.out, HasSubstr("No serial ports found (looked at " + tree.searched() + ")."));

  const RunOutput r = run(tx_auto(dir + "/run.glog"), dir + "/out", dir + "/err", 10s);
  EXPECT_EQ(r.status.code, 2) << r.status.str() << "\n" << r.err;
  EXPECT_THAT(r.err, HasSubstr("auto: no serial port found (looked at " + tree.searched() + ")"));
  EXPECT_FALSE(fs::exists(dir + "/run.glog"));  // refused while parsing: nothing opened
}

TEST(PortAuto, SeveralCandidatesAreRefusedListingThemAndNothingIsSent) {
  const std::string dir = test_dir();
  const PortsRoot tree(dir);
  TestPty a, b;
  ASSERT_FALSE(a.path().empty());
  ASSERT_FALSE(b.path().empty());
  tree.add("ttyUSB0", a.path());
  tree.add("ttyACM0", b.path());

  const RunOutput ports =
      run({kGround, "ports", "--json"}, dir + "/ports.out", dir + "/ports.err", 10s);
  ASSERT_EQ(ports.status.code, 0) << ports.err;
  const auto j = nlohmann::json::parse(ports.out);
  ASSERT_EQ(j["ports"].size(), 2u) << ports.out;
  EXPECT_EQ(j["searched"], tree.searched());

  const RunOutput r = run(tx_auto(dir + "/run.glog"), dir + "/out", dir + "/err", 10s);
  EXPECT_EQ(r.status.code, 2) << r.status.str() << "\n" << r.err;
  EXPECT_THAT(r.err, HasSubstr("auto: 2 serial ports found, name one:"));
  // Each listed by the device it resolves to (the symlinks are followed, as udev's are).
  EXPECT_THAT(r.err, HasSubstr("\n  " + a.path()));
  EXPECT_THAT(r.err, HasSubstr("\n  " + b.path()));
  EXPECT_FALSE(fs::exists(dir + "/run.glog"));
  EXPECT_TRUE(a.drain().empty());
  EXPECT_TRUE(b.drain().empty());
}

TEST(PortAuto, TheOneCandidateIsUsedAndTheRunCompletes) {
  const std::string dir = test_dir();
  const PortsRoot tree(dir);
  Emulator emu = start_emulator(dir);
  ASSERT_FALSE(emu.pty.empty());
  tree.add("ttyUSB0", emu.pty);
  // Not a candidate name: ignored by the scan, so "auto" still finds exactly one.
  tree.add("ttyS0", emu.pty);

  const std::string log_path = dir + "/run.glog";
  const RunOutput r = run(tx_auto(log_path), dir + "/out", dir + "/err", 30s);
  ASSERT_FALSE(r.timed_out);
  EXPECT_EQ(r.status.code, 0) << r.status.str() << "\n" << r.err;
  EXPECT_THAT(r.err, Not(HasSubstr("error")));
  const LogContents log = read_log(log_path);
  // The header records the device the run used: the pty the symlink resolves to.
  EXPECT_EQ(log.header.value("port", std::string()), emu.pty) << log.header.dump();
  EXPECT_TRUE(log.summary.traj_done);
  EXPECT_GT(log.rx_count(RL_MSG_TELEMETRY), 10u);
}

}  // namespace
}  // namespace ground::itest
