#include "itest.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <termios.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <ctime>

namespace ground::itest {

TestPty::TestPty() {
  master_ = ::posix_openpt(O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (master_ < 0 || ::grantpt(master_) != 0 || ::unlockpt(master_) != 0) {
    ADD_FAILURE() << "posix_openpt: " << std::strerror(errno);
    return;
  }
  const char* name = ::ptsname(master_);
  if (!name) {
    ADD_FAILURE() << "ptsname: " << std::strerror(errno);
    return;
  }
  path_ = name;
  ::fcntl(master_, F_SETFL, ::fcntl(master_, F_GETFL) | O_NONBLOCK);
  slave_ = ::open(path_.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (slave_ < 0) {
    ADD_FAILURE() << "open " << path_ << ": " << std::strerror(errno);
    return;
  }
  termios t{};
  ::tcgetattr(slave_, &t);
  ::cfmakeraw(&t);
  ::tcsetattr(slave_, TCSANOW, &t);
}

TestPty::~TestPty() {
  if (slave_ >= 0) ::close(slave_);
  if (master_ >= 0) ::close(master_);
}

std::vector<std::uint8_t> TestPty::drain() {
  std::vector<std::uint8_t> got;
  std::uint8_t buf[512];
  for (;;) {
    const ssize_t n = ::read(master_, buf, sizeof buf);
    if (n > 0) {
      got.insert(got.end(), buf, buf + n);
      continue;
    }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && errno != EAGAIN && errno != EIO)
      ADD_FAILURE() << "read master: " << std::strerror(errno);
    return got;
  }
}

bool TestPty::lock_slave() {
  return ::flock(slave_, LOCK_EX | LOCK_NB) == 0;
}

Emulator start_emulator(const std::string& dir, const std::vector<std::string>& extra,
                        std::chrono::milliseconds timeout) {
  Emulator e;
  std::vector<std::string> argv{kGround, "emu", "--pty"};
  argv.insert(argv.end(), extra.begin(), extra.end());
  e.proc = Process::spawn(argv, dir + "/emu.out", dir + "/emu.err");
  const bool up = e.proc.wait_for_out(
      [](const std::string& s) { return s.find('\n') != std::string::npos; }, timeout);
  if (!up) {
    ADD_FAILURE() << "ground emu --pty printed no path within " << timeout.count()
                  << " ms; stderr:\n"
                  << e.proc.err();
    return e;
  }
  const std::string out = e.proc.out();
  e.pty = out.substr(0, out.find('\n'));
  EXPECT_EQ(e.pty.rfind("/dev/pts/", 0), 0u) << "first line of stdout: " << e.pty;
  return e;
}

std::uint64_t monotonic_us() {
  timespec ts{};
  ::clock_gettime(CLOCK_MONOTONIC, &ts);
  return static_cast<std::uint64_t>(ts.tv_sec) * 1'000'000u +
         static_cast<std::uint64_t>(ts.tv_nsec) / 1000u;
}

}  // namespace ground::itest
