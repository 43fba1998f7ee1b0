// Serial links and pty pairs through the real kernel tty layer: the slave of a pty opened
// exactly as `ground tx --port /dev/pts/N` opens it, the master as the emulator's robot end.
#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include <fcntl.h>
#include <grp.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "ground/io/pty.hpp"
#include "ground/io/serial.hpp"
#include "io_test_util.hpp"

namespace ground::io {
namespace {

using ::testing::HasSubstr;
using ::testing::StartsWith;
using namespace test;
namespace fs = std::filesystem;

// A pty pair whose master is a PtyLink (the robot end) and whose slave path a test opens.
struct PtyFixture : ::testing::Test {
  void SetUp() override { make_robot({}); }

  void make_robot(PtyLinkOptions options) {
    robot.reset();
    std::error_code ec;
    PtyPair pair = open_pty_pair(ec);
    ASSERT_FALSE(ec) << ec.message();
    path = pair.slave_path;
    robot = std::make_unique<PtyLink>(io, std::move(pair), options);
  }

  std::unique_ptr<Link> open_client(LinkOptions o = {}) {
    std::error_code ec;
    std::string why;
    auto link = open_link(io, path, o, ec, why);
    EXPECT_TRUE(link) << why;
    return link;
  }

  // Writes data on link and runs until the write completed; returns its error.
  std::error_code write_all(Link& link, const std::vector<std::uint8_t>& data) {
    bool done = false;
    std::error_code result;
    link.async_write(data, [&](std::error_code ec, std::size_t n) {
      result = ec;
      if (!ec) {
        EXPECT_EQ(n, data.size());
      }
      done = true;
    });
    EXPECT_TRUE(run_until(io, [&] { return done; }));
    return result;
  }

  asio::io_context io;
  std::string path;
  std::unique_ptr<PtyLink> robot;
};

using SerialPty = PtyFixture;

TEST_F(SerialPty, ExchangesBytesBothWaysWithTheMaster) {
  auto client = open_client();
  ASSERT_TRUE(client);
  EXPECT_EQ(client->description(), "serial " + path + " @115200");
  EXPECT_EQ(robot->description(), "pty " + path + " (robot end)");

  // All 256 byte values, several times: raw mode must pass 0x00, 0x03 (^C), 0x0A, 0x0D,
  // 0x11/0x13 (XON/XOFF), 0x7F untouched.
  std::vector<std::uint8_t> all;
  for (int rep = 0; rep < 8; ++rep) {
    for (int v = 0; v < 256; ++v) all.push_back(static_cast<std::uint8_t>(v));
  }
  const auto reply = pattern(1500, 7);
  auto at_robot = Reader::start(*robot, all.size());
  auto at_client = Reader::start(*client, reply.size());
  EXPECT_FALSE(write_all(*client, all));
  EXPECT_FALSE(write_all(*robot, reply));
  ASSERT_TRUE(run_until(io, [&] { return at_robot->done() && at_client->done(); }));
  EXPECT_FALSE(at_robot->failed) << at_robot->error.message();
  EXPECT_FALSE(at_client->failed) << at_client->error.message();
  EXPECT_EQ(at_robot->got, all);
  EXPECT_EQ(at_client->got, reply);
  EXPECT_EQ(robot->dropped_bytes(), 0u);
}

TEST_F(SerialPty, BaudAndRawModeAppliedToTheFd) {
  LinkOptions o;
  o.baud = 57600;
  auto client = open_client(o);
  ASSERT_TRUE(client);
  const int fd = client->native_handle();
  ASSERT_GE(fd, 0);
  termios t{};
  ASSERT_EQ(tcgetattr(fd, &t), 0);
  EXPECT_EQ(cfgetospeed(&t), static_cast<speed_t>(B57600));
  EXPECT_EQ(cfgetispeed(&t), static_cast<speed_t>(B57600));
  EXPECT_EQ(tty_baud(fd), 57600u);
  EXPECT_EQ(t.c_cflag & CSIZE, static_cast<tcflag_t>(CS8));
  EXPECT_EQ(t.c_cflag & (PARENB | CSTOPB | CRTSCTS), 0u);
  EXPECT_EQ(t.c_cflag & (CLOCAL | CREAD), static_cast<tcflag_t>(CLOCAL | CREAD));
  EXPECT_EQ(t.c_lflag & (ECHO | ICANON | ISIG | IEXTEN), 0u);
  EXPECT_EQ(t.c_iflag & (IXON | IXOFF | ICRNL | INLCR | ISTRIP), 0u);
  EXPECT_EQ(t.c_oflag & OPOST, 0u);
  EXPECT_EQ(fcntl(fd, F_GETFL) & O_NONBLOCK, O_NONBLOCK);
  EXPECT_EQ(client->description(), "serial " + path + " @57600");
}

TEST_F(SerialPty, InvalidBaudRejectedBeforeOpening) {
  LinkOptions o;
  o.baud = 12345;
  std::error_code ec;
  std::string why;
  EXPECT_EQ(open_serial(io, path, o, ec, why), nullptr);
  EXPECT_EQ(ec, std::errc::invalid_argument);
  EXPECT_THAT(why, StartsWith("serial " + path +
                              ": baud 12345 is not a standard serial rate; "
                              "valid rates: 50, 75, 110"));
  // Nothing was opened, so the port is free for a valid open.
  EXPECT_TRUE(open_client());
}

TEST_F(SerialPty, SecondOpenIsBusy) {
  auto first = open_client();
  ASSERT_TRUE(first);
  std::error_code ec;
  std::string why;
  EXPECT_EQ(open_link(io, path, {}, ec, why), nullptr);
  EXPECT_EQ(ec, std::errc::device_or_resource_busy);
  EXPECT_EQ(why, "serial " + path +
                     ": busy: another process has it open exclusively; close that program first");

  // Without exclusivity a second handle is allowed (and the first still works).
  LinkOptions shared;
  shared.exclusive = false;
  EXPECT_TRUE(open_link(io, path, shared, ec, why)) << why;

  // Closing the holder frees the port.
  first.reset();
  EXPECT_TRUE(open_link(io, path, {}, ec, why)) << why;
}

TEST_F(SerialPty, BusyErrorNamesTheHoldingProcess) {
  int ready[2];
  ASSERT_EQ(pipe(ready), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    asio::io_context child_io;
    std::error_code ec;
    std::string why;
    auto link = open_serial(child_io, path, {}, ec, why);
    const char ok = link ? 'y' : 'n';
    (void)!write(ready[1], &ok, 1);
    pause();  // until killed
    _exit(0);
  }
  close(ready[1]);
  char ok = 0;
  ASSERT_EQ(read(ready[0], &ok, 1), 1);  // test code: the child answers at once
  close(ready[0]);
  EXPECT_EQ(ok, 'y');
  std::error_code ec;
  std::string why;
  auto link = open_link(io, path, {}, ec, why);
  kill(child, SIGKILL);
  waitpid(child, nullptr, 0);
  EXPECT_EQ(link, nullptr);
  EXPECT_EQ(ec, std::errc::device_or_resource_busy);
  EXPECT_THAT(why, HasSubstr("busy: another process has it open exclusively (held by pid " +
                             std::to_string(child) + " ("));
  // The lock died with its holder: the port opens again (a killed `ground tx` does not lock
  // the emulator's pty for the next one).
  EXPECT_TRUE(open_link(io, path, {}, ec, why)) << why;
}

TEST_F(SerialPty, UnprivilegedClientCanReopenAfterAnExclusiveOne) {
  // TIOCEXCL on a pty slave would outlive its holder; open_serial must not leave it behind.
  if (geteuid() != 0) GTEST_SKIP() << "needs root to switch to an unprivileged user";
  ASSERT_EQ(chmod(path.c_str(), 0666), 0);
  { ASSERT_TRUE(open_client()); }  // exclusive open and close
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    if (setgid(65534) != 0 || setuid(65534) != 0) _exit(3);
    asio::io_context child_io;
    std::error_code ec;
    std::string why;
    auto link = open_serial(child_io, path, {}, ec, why);
    if (!link) std::fprintf(stderr, "child: %s\n", why.c_str());
    _exit(link ? 0 : 1);
  }
  int status = 0;
  ASSERT_EQ(waitpid(child, &status, 0), child);
  ASSERT_TRUE(WIFEXITED(status));
  EXPECT_EQ(WEXITSTATUS(status), 0);
}

TEST_F(SerialPty, PermissionDeniedNamesTheGroup) {
  if (geteuid() != 0) GTEST_SKIP() << "needs root to switch to an unprivileged user";
  const group* dialout = getgrnam("dialout");
  if (dialout == nullptr) GTEST_SKIP() << "no dialout group here";
  ASSERT_EQ(chown(path.c_str(), 0, dialout->gr_gid), 0);
  ASSERT_EQ(chmod(path.c_str(), 0660), 0);
  int out[2];
  ASSERT_EQ(pipe(out), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(out[0]);
    if (setgroups(0, nullptr) != 0 || setgid(65534) != 0 || setuid(65534) != 0) _exit(3);
    asio::io_context child_io;
    std::error_code ec;
    std::string why;
    auto link = open_serial(child_io, path, {}, ec, why);
    const std::string msg = (ec == std::errc::permission_denied ? "EACCES " : "other ") + why;
    (void)!write(out[1], msg.data(), msg.size());
    _exit(0);
  }
  close(out[1]);
  std::string msg;
  char buf[512];
  for (ssize_t n; (n = read(out[0], buf, sizeof buf)) > 0;)
    msg.append(buf, static_cast<std::size_t>(n));
  close(out[0]);
  waitpid(child, nullptr, 0);
  EXPECT_EQ(msg, "EACCES serial " + path +
                     ": permission denied (the device belongs to group 'dialout', mode 0660; add "
                     "your user to that group: sudo usermod -aG dialout $USER, then log in again)");
}

TEST(Serial, RegularFileIsNotATty) {
  asio::io_context io;
  const fs::path file =
      fs::temp_directory_path() / ("ground_io_not_a_tty_" + std::to_string(getpid()));
  std::ofstream(file) << "hello";
  std::error_code ec;
  std::string why;
  EXPECT_EQ(open_link(io, file.string(), {}, ec, why), nullptr);
  fs::remove(file);
  EXPECT_EQ(ec, std::errc::inappropriate_io_control_operation);  // ENOTTY
  EXPECT_EQ(why, "serial " + file.string() +
                     ": not a tty (a regular file); give the device node of a serial port, e.g. "
                     "/dev/ttyUSB0 or /dev/rfcomm0");
}

TEST(Serial, DirectoryAndNonTtyDeviceAreNotTtys) {
  asio::io_context io;
  std::error_code ec;
  std::string why;
  EXPECT_EQ(open_link(io, "/tmp", {}, ec, why), nullptr);
  EXPECT_EQ(ec, std::errc::inappropriate_io_control_operation);
  EXPECT_THAT(why, StartsWith("serial /tmp: not a tty (a directory)"));
  EXPECT_EQ(open_link(io, "/dev/null", {}, ec, why), nullptr);
  EXPECT_EQ(ec, std::errc::inappropriate_io_control_operation);
  EXPECT_THAT(why, StartsWith("serial /dev/null: not a tty (a character device that is not a "
                              "terminal)"));
}

TEST(Serial, MissingPathIsNoSuchDevice) {
  asio::io_context io;
  std::error_code ec;
  std::string why;
  EXPECT_EQ(open_link(io, "/dev/ttyUSB_ground_missing", {}, ec, why), nullptr);
  EXPECT_EQ(ec, std::errc::no_such_file_or_directory);
  EXPECT_EQ(why,
            "serial /dev/ttyUSB_ground_missing: no such device (nothing at that path: is the "
            "adapter plugged in, the Bluetooth device bound? `ground ports` lists candidates)");
}

TEST_F(SerialPty, ClosingTheMasterIsADisconnectForTheClient) {
  auto client = open_client();
  ASSERT_TRUE(client);
  auto r = Reader::start(*client, 1);
  robot.reset();  // the emulator went away: master and hold fd closed
  ASSERT_TRUE(run_until(io, [&] { return r->done(); }));
  ASSERT_TRUE(r->failed);
  EXPECT_TRUE(is_disconnect(r->error)) << r->error.message();
}

TEST_F(SerialPty, CloseCancelsAPendingRead) {
  auto client = open_client();
  ASSERT_TRUE(client);
  auto r = Reader::start(*client, 1);
  client->close();
  ASSERT_TRUE(run_until(io, [&] { return r->done(); }));
  EXPECT_EQ(r->error, std::errc::operation_canceled);
  EXPECT_FALSE(is_disconnect(r->error));
  std::error_code wec;
  bool done = false;
  client->async_write(bytes("x"), [&](std::error_code ec, std::size_t) {
    wec = ec;
    done = true;
  });
  ASSERT_TRUE(run_until(io, [&] { return done; }));
  EXPECT_EQ(wec, std::errc::bad_file_descriptor);
}

// ---- the robot end: clients come and go --------------------------------------------------

using PtyRobotEnd = PtyFixture;

TEST_F(PtyRobotEnd, SurvivesClientsDisconnectingAndReconnecting) {
  // The robot keeps one read pending across three client sessions; a client leaving must
  // not fail it, and each new client is heard. survive_hangup is off, so this is the hold
  // fd's doing alone: without it the read would fail with EIO (see PtyPairWithoutHold).
  PtyLinkOptions strict;
  strict.survive_hangup = false;
  make_robot(strict);
  std::vector<std::uint8_t> heard;
  std::error_code robot_error;
  std::vector<std::uint8_t> buf(256);
  std::function<void()> read_more = [&] {
    robot->async_read_some(buf, [&](std::error_code ec, std::size_t n) {
      heard.insert(heard.end(), buf.begin(), buf.begin() + static_cast<std::ptrdiff_t>(n));
      if (ec) {
        robot_error = ec;
        return;
      }
      read_more();
    });
  };
  read_more();
  std::string expected;
  for (int session = 0; session < 3; ++session) {
    auto client = open_client();
    ASSERT_TRUE(client) << "session " << session;
    const std::string msg = "hello from client " + std::to_string(session) + "\n";
    expected += msg;
    EXPECT_FALSE(write_all(*client, bytes(msg)));
    ASSERT_TRUE(run_until(io, [&] { return heard.size() == expected.size(); }));
    // The robot answers and this client hears it.
    auto r = Reader::start(*client, 4);
    EXPECT_FALSE(write_all(*robot, bytes("ack" + std::to_string(session))));
    ASSERT_TRUE(run_until(io, [&] { return r->done(); }));
    EXPECT_EQ(r->got, bytes("ack" + std::to_string(session)));
    client.reset();  // the client process goes away
    run_for(io, std::chrono::milliseconds(30));
    EXPECT_FALSE(robot_error) << robot_error.message();
  }
  EXPECT_EQ(std::string(heard.begin(), heard.end()), expected);
}

TEST_F(PtyRobotEnd, NewClientSeesBytesQueuedBeforeItOpened) {
  // PROTOCOL.md 8.1: the ground keeps what waits in the port when it opens it (the robot's boot
  // EVENT RESET; before, the open flushed it, sometimes half of it). An earlier session's tail is
  // the session's to ignore (telemetry before its HELLO_ACK).
  EXPECT_FALSE(write_all(*robot, bytes("boot reset")));
  auto client = open_client();
  ASSERT_TRUE(client);
  auto r = Reader::start(*client, 15);
  EXPECT_FALSE(write_all(*robot, bytes("fresh")));
  ASSERT_TRUE(run_until(io, [&] { return r->done(); }));
  EXPECT_EQ(std::string(r->got.begin(), r->got.end()), "boot resetfresh");
}

TEST_F(PtyRobotEnd, WritesWithNobodyListeningAreDroppedNotStalled) {
  // The slave's queue holds some kilobytes; 256 KiB cannot fit, the rest is dropped and each
  // write still completes (a UART transmits whether or not anyone listens).
  const auto chunk = pattern(4096, 3);
  int completed = 0;
  for (int i = 0; i < 64; ++i) {
    robot->async_write(chunk, [&](std::error_code ec, std::size_t n) {
      EXPECT_FALSE(ec);
      EXPECT_EQ(n, chunk.size());
      ++completed;
    });
  }
  ASSERT_TRUE(run_until(io, [&] { return completed == 64; }));
  EXPECT_GT(robot->dropped_bytes(), 0u);
  EXPECT_LT(robot->dropped_bytes(), 64u * 4096u);
}

TEST(PtyPairWithoutHold, EioIsSurvivedOrReported) {
  // Without the hold fd the kernel gives EIO on the master after the last client closes.
  for (const bool survive : {true, false}) {
    SCOPED_TRACE(survive ? "survive_hangup" : "report hangup");
    asio::io_context io;
    std::error_code ec;
    PtyPair pair = open_pty_pair(ec);
    ASSERT_FALSE(ec);
    pair.slave_hold.reset();
    const std::string path = pair.slave_path;
    PtyLinkOptions po;
    po.survive_hangup = survive;
    PtyLink robot(io, std::move(pair), po);
    std::string why;
    auto client = open_link(io, path, {}, ec, why);
    ASSERT_TRUE(client) << why;
    auto r = Reader::start(robot, 6);
    client.reset();  // last slave fd closed: EIO on the master from now on
    run_for(io, std::chrono::milliseconds(60));
    if (!survive) {
      ASSERT_TRUE(r->done());
      EXPECT_EQ(r->error, std::errc::io_error);
      EXPECT_TRUE(is_disconnect(r->error));
      continue;
    }
    EXPECT_FALSE(r->done());  // still waiting, not failed
    client = open_link(io, path, {}, ec, why);
    ASSERT_TRUE(client) << why;
    bool wrote = false;
    client->async_write(bytes("again!"), [&](std::error_code, std::size_t) { wrote = true; });
    ASSERT_TRUE(run_until(io, [&] { return r->done() && wrote; }));
    EXPECT_FALSE(r->failed) << r->error.message();
    EXPECT_EQ(r->got, bytes("again!"));
  }
}

TEST(PtyPair, RawModeOnBothSides) {
  std::error_code ec;
  PtyPair pair = open_pty_pair(ec, 115200);
  ASSERT_FALSE(ec);
  EXPECT_THAT(pair.slave_path, StartsWith("/dev/pts/"));
  for (int fd : {pair.master.get(), pair.slave_hold.get()}) {
    termios t{};
    ASSERT_EQ(tcgetattr(fd, &t), 0);
    EXPECT_EQ(t.c_lflag & (ECHO | ICANON | ISIG), 0u);
    EXPECT_EQ(t.c_oflag & OPOST, 0u);
  }
  EXPECT_EQ(tty_baud(pair.slave_hold.get()), 115200u);
  EXPECT_EQ(fcntl(pair.master.get(), F_GETFL) & O_NONBLOCK, O_NONBLOCK);
}

}  // namespace
}  // namespace ground::io
