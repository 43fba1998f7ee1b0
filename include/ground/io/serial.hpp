// Serial tty links: any tty path (/dev/rfcomm*, /dev/ttyUSB*, /dev/ttyACM*, /dev/pts/*).
//
// Contract of open_serial(path, options):
//   - the path must exist (else ENOENT, "no such device") and be a character device that is
//     a terminal (else ENOTTY, "not a tty (a regular file)" / "(a directory)" / ...);
//   - opened O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC (never becomes our controlling
//     terminal; reads are asynchronous through asio::posix::stream_descriptor);
//   - with options.exclusive: an advisory flock(LOCK_EX | LOCK_NB), then TIOCEXCL on real
//     ports (not on pty slaves, where the flag would outlive a killed holder and lock later
//     clients out). The kernel's TIOCEXCL does not stop root (CAP_SYS_ADMIN), the flock
//     does, so two ground processes never share a port whoever runs them. Held elsewhere
//     (by TIOCEXCL or by a ground process's flock) -> EBUSY, "busy";
//   - raw 8N1 at options.baud: cfmakeraw, CS8, CLOCAL | CREAD, no parity, one stop bit, no
//     RTS/CTS and no XON/XOFF flow control, VMIN = 1, VTIME = 0; the rate is read back and
//     a driver that did not take it is an error; stale input and output are flushed;
//   - EACCES -> "permission denied", naming the owning group (e.g. dialout) and the fix.
// The description is "serial PATH @BAUD".
#pragma once

#include <memory>
#include <string>
#include <system_error>

#include "ground/io/asio.hpp"
#include "ground/io/link.hpp"

namespace ground::io {

std::unique_ptr<Link> open_serial(asio::io_context& io, const std::string& path,
                                  const LinkOptions& options, std::error_code& ec,
                                  std::string& why);

// Puts a tty fd in raw 8N1 at baud (the termios settings listed above) and reads the rate
// back. Returns EINVAL for a non-standard baud, ENOTTY for a non-tty, EIO when the driver
// kept another rate.
std::error_code configure_raw_tty(int fd, unsigned baud);

// The termios input and output rate of a tty fd in bit/s, 0 when unknown (not a tty).
unsigned tty_baud(int fd);

// Wraps an open, already configured fd (ownership taken) as a Link through
// asio::posix::stream_descriptor. The fd is switched to non-blocking.
std::unique_ptr<Link> make_fd_link(asio::io_context& io, UniqueFd fd, std::string description);

// "baud 12345 is not a standard serial rate; valid rates: 50, 75, ..., 4000000"
std::string baud_error_text(unsigned baud);

}  // namespace ground::io
