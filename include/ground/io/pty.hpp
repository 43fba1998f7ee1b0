// Pseudo-terminal pairs for the emulator's process mode (`ground emu --pty`): the emulator
// (the robot end) holds the master; a client (`ground tx --port /dev/pts/N`) opens the slave
// path as an ordinary serial tty (serial.hpp).
//
// Client disconnects, and why the emulator keeps a slave fd open:
//   On Linux, once the last process holding the slave closes it, reads on the master fail
//   with EIO (and poll reports POLLHUP without end) until someone opens the slave again. A
//   robot must outlive its ground station going away and coming back, so open_pty_pair also
//   opens the slave itself and keeps that fd (slave_hold) for the life of the pair: the
//   slave is then never "closed by the last process", the master never sees EIO, and
//   clients may come and go. Like a real UART, the robot end does not learn that a client
//   left; the firmware's link watchdog (no valid frame for 500 ms) is what stops the robot.
//   Two consequences, both handled:
//   - Bytes the robot writes while no client is connected pile up in the slave's input
//     queue (about 20 KB on Linux). The next client discards them: open_serial flushes
//     (TCIOFLUSH) on open. When the queue is full, PtyLink drops further writes instead of
//     stalling (drop_when_full, the default), as a UART transmits into the void; the count
//     is in dropped_bytes().
//   - The hold fd must not be made exclusive; clients' exclusivity on a pty comes from
//     open_serial's flock (TIOCEXCL is not used on pty slaves, see serial.hpp).
//   Should EIO still happen (a pair built without the hold), PtyLink does not report it:
//   with survive_hangup (default) it waits for the next client, retrying every 20 ms.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <system_error>

#include "ground/io/asio.hpp"
#include "ground/io/link.hpp"

namespace ground::io {

struct PtyPair {
  UniqueFd master;         // the robot end: non-blocking, raw
  UniqueFd slave_hold;     // kept open by the emulator, see above; raw 8N1 at baud
  std::string slave_path;  // "/dev/pts/N": print it, clients open it
};

// posix_openpt + grantpt + unlockpt + ptsname; master and slave in raw mode (no echo, no
// line editing, no CR/NL translation), the slave's termios rate set to baud. On failure ec
// is set and the returned pair is empty.
PtyPair open_pty_pair(std::error_code& ec, unsigned baud = 115200);

struct PtyLinkOptions {
  bool drop_when_full = true;  // see above; false: writes wait until a client reads
  bool survive_hangup = true;  // EIO on a read: wait for the next client instead of failing
};

// The robot end of a pty pair as a Link. Owns the master and the hold fd.
class PtyLink final : public Link {
 public:
  PtyLink(asio::io_context& io, PtyPair pair, PtyLinkOptions options = {});
  ~PtyLink() override;

  void async_read_some(std::span<std::uint8_t> buf, Handler h) override;
  // With drop_when_full, completes with n = data.size() even when the slave's queue was full
  // and some bytes were dropped (counted in dropped_bytes()).
  void async_write(std::span<const std::uint8_t> data, Handler h) override;
  void close() override;
  std::string description() const override;  // "pty /dev/pts/N (robot end)"
  int native_handle() const noexcept override;

  const std::string& slave_path() const noexcept { return slave_path_; }
  std::uint64_t dropped_bytes() const noexcept;

 private:
  struct State;
  static void read_with_retry(const std::shared_ptr<State>& st, std::span<std::uint8_t> buf,
                              Handler h);
  std::shared_ptr<State> state_;
  std::string slave_path_;
};

}  // namespace ground::io
