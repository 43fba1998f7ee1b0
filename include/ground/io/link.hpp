// The byte-link interface every transport implements, the port-spec syntax, and open_link.
//
// A Link moves bytes and nothing else: framing, CRC and statistics live in the session
// (ground_core). All operations are asynchronous on one io_context; nothing here blocks on a
// read. Implementations: serial tty (serial.hpp), TCP client (tcp.hpp), BlueZ RFCOMM socket
// (rfcomm.hpp), pseudo-terminal master (pty.hpp), the pacing decorator (paced.hpp) and an
// in-memory pair for tests (make_memory_link_pair below).
//
// Port spec syntax (validate_link_spec / open_link):
//   a tty path                    /dev/rfcomm0, /dev/ttyUSB0, /dev/ttyACM0, /dev/pts/3, ...
//   tcp://HOST:PORT               tcp://127.0.0.1:5760, tcp://[::1]:5760, tcp://robot.local:5760
//   rfcomm://MAC[/CHANNEL]        rfcomm://00:11:22:AA:BB:CC/1 (channel 1..30, default 1)
#pragma once

#include <array>
#include <chrono>
#include <cstddef>
#include <cstdint>
#include <functional>
#include <memory>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>

#include "ground/io/asio.hpp"

namespace ground::io {

// ---- errors -------------------------------------------------------------------------------

// Link errors that have no errno. Everything else is reported as an errno value in
// std::system_category(), so callers can compare with std::errc (e.g.
// std::errc::device_or_resource_busy).
enum class LinkErrc {
  kEof = 1,  // the peer closed the link (read returned 0)
};

const std::error_category& link_category() noexcept;
std::error_code make_error_code(LinkErrc e) noexcept;

}  // namespace ground::io

template <>
struct std::is_error_code_enum<ground::io::LinkErrc> : std::true_type {};

namespace ground::io {

// True when ec means the link is gone and must be reopened: end of file, EIO (a tty whose
// other side hung up, a USB adapter unplugged), ECONNRESET, EPIPE, ENXIO, ENODEV,
// ECONNABORTED, ENOTCONN, ETIMEDOUT, EHOSTDOWN, EHOSTUNREACH, ENETDOWN, ENETUNREACH,
// ESHUTDOWN. False for success and for operation_canceled (our own close()).
bool is_disconnect(std::error_code ec) noexcept;

// ---- the interface --------------------------------------------------------------------------

class Link {
 public:
  // Called exactly once per operation, from the io_context, never from inside the call that
  // started the operation. n = bytes transferred.
  using Handler = std::function<void(std::error_code ec, std::size_t n)>;

  Link() = default;
  Link(const Link&) = delete;
  Link& operator=(const Link&) = delete;
  // Destroying a link closes it; handlers of operations still pending are then dropped, never
  // called (their owner is going away). Destroy links before their io_context.
  virtual ~Link();

  // Reads at least one byte into buf (which must stay valid until the handler runs). At most
  // one read may be outstanding. A disconnect is reported as an error code for which
  // is_disconnect() is true.
  virtual void async_read_some(std::span<std::uint8_t> buf, Handler h) = 0;

  // Writes all of data or fails. data is copied, so it need not outlive the call. Writes may
  // be started while earlier ones are pending: they go out in call order.
  virtual void async_write(std::span<const std::uint8_t> data, Handler h) = 0;

  // Closes the link: pending operations complete with std::errc::operation_canceled, later
  // ones fail with std::errc::bad_file_descriptor. Idempotent.
  virtual void close() = 0;

  // One line for logs and status: "serial /dev/rfcomm0 @115200", "tcp 127.0.0.1:5760".
  virtual std::string description() const = 0;

  // The OS file descriptor, or -1 when there is none (in-memory links, decorators).
  virtual int native_handle() const noexcept { return -1; }
};

// ---- options and spec -----------------------------------------------------------------------

struct LinkOptions {
  unsigned baud = 115200;  // [bit/s] serial ttys only; one of standard_bauds()
  bool exclusive = true;   // serial: refuse a tty another process holds (flock + TIOCEXCL)
  std::chrono::milliseconds connect_timeout{5000};  // [ms] tcp:// and rfcomm:// connect bound
};

enum class LinkKind { kSerial, kTcp, kRfcomm };

struct LinkSpec {
  LinkKind kind = LinkKind::kSerial;
  std::string text;                   // the spec as given
  std::string path;                   // serial: the tty path
  std::string host;                   // tcp: host name or address literal (no brackets)
  std::uint16_t port = 0;             // tcp: 1..65535
  std::array<std::uint8_t, 6> mac{};  // rfcomm: address as printed, mac[0] = "AA" of AA:BB:..
  std::uint8_t channel = 1;           // rfcomm: 1..30
};

// The standard termios rates accepted for serial ttys, ascending:
// 50 75 110 134 150 200 300 600 1200 1800 2400 4800 9600 19200 38400 57600 115200 230400
// 460800 500000 576000 921600 1000000 1152000 1500000 2000000 2500000 3000000 3500000 4000000.
std::span<const unsigned> standard_bauds() noexcept;
bool is_standard_baud(unsigned baud) noexcept;

// Parses a port spec (syntax above). Pure: opens nothing.
// @throws ConfigError naming the spec, the bad part and the accepted forms.
LinkSpec parse_link_spec(std::string_view spec);

// Validates a spec and the options that apply to it (baud for a tty) before anything is
// opened. @throws ConfigError, e.g.
//   "baud 12345 is not a standard serial rate; valid rates: 50, 75, ..., 4000000"
void validate_link_spec(std::string_view spec, const LinkOptions& options);

// Opens a link. On failure returns nullptr, sets ec and puts a one-line human explanation in
// why (naming the path or address and what to do). A syntactically bad spec gives
// std::errc::invalid_argument with the ConfigError text in why. tcp:// and rfcomm:// wait for
// the connection at most options.connect_timeout (the only wait here; serial opens at once).
std::unique_ptr<Link> open_link(asio::io_context& io, std::string_view spec,
                                const LinkOptions& options, std::error_code& ec, std::string& why);

// The same without blocking the io_context: handler(ec, why, link) runs from the io_context.
using OpenHandler = std::function<void(std::error_code ec, std::string why, std::unique_ptr<Link>)>;
void async_open_link(asio::io_context& io, std::string_view spec, const LinkOptions& options,
                     OpenHandler handler);

// ---- an in-memory pair ------------------------------------------------------------------------

// Two connected in-memory links on io: bytes written to one are read from the other. Closing
// either end makes the other end's reads fail with LinkErrc::kEof and its writes with EPIPE.
std::pair<std::unique_ptr<Link>, std::unique_ptr<Link>> make_memory_link_pair(asio::io_context& io);

// ---- a small owned file descriptor --------------------------------------------------------------

class UniqueFd {
 public:
  UniqueFd() = default;
  explicit UniqueFd(int fd) noexcept : fd_(fd) {}
  UniqueFd(UniqueFd&& o) noexcept : fd_(std::exchange(o.fd_, -1)) {}
  UniqueFd& operator=(UniqueFd&& o) noexcept;
  UniqueFd(const UniqueFd&) = delete;
  UniqueFd& operator=(const UniqueFd&) = delete;
  ~UniqueFd();

  int get() const noexcept { return fd_; }
  int release() noexcept { return std::exchange(fd_, -1); }
  void reset(int fd = -1) noexcept;
  explicit operator bool() const noexcept { return fd_ >= 0; }

 private:
  int fd_ = -1;
};

}  // namespace ground::io
