// Shared bits of the integration tests: where the binary and the config are, a pseudo-terminal
// the test holds itself (to prove that nothing reached it), and starting `ground emu --pty`.
#pragma once

#include <chrono>
#include <cstdint>
#include <string>
#include <vector>

#include "process.hpp"

namespace ground::itest {

inline const std::string kGround = GROUND_BINARY;
inline const std::string kSource = GROUND_SOURCE_DIR;
inline const std::string kConfig = kSource + "/config/";

// A pty pair opened by the test: the master (non-blocking) is the far end, where a robot
// would be; the slave path is what `ground tx --port` is given. The test also keeps the slave
// open (raw), so reads on the master report "no data" (EAGAIN) rather than EIO when a client
// has come and gone.
class TestPty {
 public:
  TestPty();
  ~TestPty();
  TestPty(const TestPty&) = delete;
  TestPty& operator=(const TestPty&) = delete;

  const std::string& path() const { return path_; }
  int master() const { return master_; }
  int slave() const { return slave_; }
  // Everything readable on the master now (non-blocking).
  std::vector<std::uint8_t> drain();
  // flock(LOCK_EX) on the held slave fd: the port is then busy for `ground tx`.
  bool lock_slave();

 private:
  int master_ = -1, slave_ = -1;
  std::string path_;
};

// `ground emu --pty [extra...]` started, its pty path read from stdout line 1.
struct Emulator {
  Process proc;
  std::string pty;  // "" when it did not come up (the test has failed then)
};
Emulator start_emulator(const std::string& dir, const std::vector<std::string>& extra = {},
                        std::chrono::milliseconds timeout = std::chrono::milliseconds(5000));

// Microseconds of the host monotonic clock (CLOCK_MONOTONIC, the run log's time base).
std::uint64_t monotonic_us();

}  // namespace ground::itest
