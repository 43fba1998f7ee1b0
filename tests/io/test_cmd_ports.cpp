// `ground ports` run as a process: exit 0 and a sensible message on any machine.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <sys/wait.h>

#include <cstdio>
#include <string>

#include <nlohmann/json.hpp>

namespace {

using ::testing::AnyOf;
using ::testing::HasSubstr;
using ::testing::StartsWith;

struct ProcessResult {
  int exit_code = -1;
  std::string out;
};

ProcessResult run_ground(const std::string& args) {
  ProcessResult r;
  const std::string cmd = std::string(GROUND_BINARY) + " " + args + " 2>/dev/null";
  FILE* p = popen(cmd.c_str(), "r");
  if (p == nullptr) return r;
  char buf[4096];
  for (std::size_t n; (n = fread(buf, 1, sizeof buf, p)) > 0;) r.out.append(buf, n);
  const int status = pclose(p);
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  return r;
}

TEST(GroundPorts, ExitsZeroWithAMessage) {
  const ProcessResult r = run_ground("ports");
  EXPECT_EQ(r.exit_code, 0);
  // Either the "none" message naming where it looked, or a list of /dev paths.
  EXPECT_THAT(r.out, AnyOf(StartsWith("No serial ports found (looked at /dev/serial/by-id/*, "
                                      "/dev/ttyUSB*, /dev/ttyACM*, /dev/rfcomm*)."),
                           HasSubstr(" found:\n  /dev/")));
}

TEST(GroundPorts, JsonIsParsable) {
  const ProcessResult r = run_ground("ports --json");
  EXPECT_EQ(r.exit_code, 0);
  const auto j = nlohmann::json::parse(r.out);  // throws (fails the test) if not JSON
  ASSERT_TRUE(j.contains("ports"));
  EXPECT_TRUE(j["ports"].is_array());
  EXPECT_EQ(j["searched"], "/dev/serial/by-id/*, /dev/ttyUSB*, /dev/ttyACM*, /dev/rfcomm*");
  for (const auto& p : j["ports"]) {
    EXPECT_THAT(p["path"].get<std::string>(), StartsWith("/dev/"));
    EXPECT_THAT(p["busy"].get<std::string>(), AnyOf("free", "busy", "unknown"));
  }
}

TEST(GroundPorts, HelpDescribesTheCommand) {
  const ProcessResult r = run_ground("ports --help");
  EXPECT_EQ(r.exit_code, 0);
  EXPECT_THAT(r.out, HasSubstr("--json"));
}

}  // namespace
