// Link interface pieces: error category, port-spec parsing and validation, open_link dispatch,
// the in-memory pair and UniqueFd.
#include "ground/io/link.hpp"

#include <sys/stat.h>

#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <deque>
#include <optional>

#include <fmt/format.h>

#include "ground/error.hpp"
#include "ground/io/rfcomm.hpp"
#include "ground/io/serial.hpp"
#include "ground/io/tcp.hpp"
#include "stream_link.hpp"

namespace ground::io {

// ---- errors -------------------------------------------------------------------------------

namespace {
class LinkCategory final : public std::error_category {
 public:
  const char* name() const noexcept override { return "ground.link"; }
  std::string message(int ev) const override {
    switch (static_cast<LinkErrc>(ev)) {
      case LinkErrc::kEof:
        return "end of file: the other side closed the link";
    }
    return "unknown link error";
  }
};
}  // namespace

const std::error_category& link_category() noexcept {
  static const LinkCategory category;
  return category;
}

std::error_code make_error_code(LinkErrc e) noexcept {
  return {static_cast<int>(e), link_category()};
}

bool is_disconnect(std::error_code ec) noexcept {
  if (!ec) return false;
  if (ec == LinkErrc::kEof) return true;
  if (ec.category() != std::system_category() && ec.category() != std::generic_category()) {
    return false;
  }
  switch (ec.value()) {
    case EIO:
    case ECONNRESET:
    case EPIPE:
    case ENXIO:
    case ENODEV:
    case ECONNABORTED:
    case ENOTCONN:
    case ETIMEDOUT:
    case EHOSTDOWN:
    case EHOSTUNREACH:
    case ENETDOWN:
    case ENETUNREACH:
    case ESHUTDOWN:
      return true;
    default:
      return false;
  }
}

Link::~Link() = default;

namespace detail {

std::error_code to_std_error(const boost::system::error_code& ec) noexcept {
  if (!ec) return {};
  if (ec == asio::error::eof) return LinkErrc::kEof;
  if (ec.category() == boost::system::system_category()) {
    return {ec.value(), std::system_category()};
  }
  if (ec.category() == boost::system::generic_category()) {
    return {ec.value(), std::generic_category()};
  }
  return static_cast<std::error_code>(ec);
}

std::string errno_text(int err) {
  return std::system_category().message(err);
}

}  // namespace detail

// ---- bauds ----------------------------------------------------------------------------------

namespace {
constexpr std::array<unsigned, 30> kStandardBauds = {
    50,     75,     110,     134,     150,     200,     300,     600,     1200,    1800,
    2400,   4800,   9600,    19200,   38400,   57600,   115200,  230400,  460800,  500000,
    576000, 921600, 1000000, 1152000, 1500000, 2000000, 2500000, 3000000, 3500000, 4000000};
}  // namespace

std::span<const unsigned> standard_bauds() noexcept {
  return kStandardBauds;
}

bool is_standard_baud(unsigned baud) noexcept {
  return std::binary_search(kStandardBauds.begin(), kStandardBauds.end(), baud);
}

// ---- spec parsing ---------------------------------------------------------------------------

namespace {

constexpr const char* kForms =
    "expected a tty path (/dev/ttyUSB0, /dev/rfcomm0, /dev/pts/3), tcp://HOST:PORT or "
    "rfcomm://AA:BB:CC:DD:EE:FF[/CHANNEL]";

[[noreturn]] void bad_spec(std::string_view spec, std::string_view problem) {
  throw ConfigError(fmt::format("port '{}': {}", spec, problem));
}

// Parses a decimal integer in [lo, hi]; nullopt on anything else (sign, junk, overflow).
std::optional<unsigned long> parse_uint(std::string_view s, unsigned long lo, unsigned long hi) {
  if (s.empty() || s.size() > 10) return std::nullopt;
  unsigned long v = 0;
  const auto* end = s.data() + s.size();
  auto [p, err] = std::from_chars(s.data(), end, v);
  if (err != std::errc{} || p != end || v < lo || v > hi) return std::nullopt;
  return v;
}

void parse_tcp(std::string_view spec, std::string_view rest, LinkSpec& out) {
  auto [host, port] = detail::parse_host_port(spec, rest, 1);
  out.kind = LinkKind::kTcp;
  out.host = std::move(host);
  out.port = port;
}

void parse_rfcomm(std::string_view spec, std::string_view rest, LinkSpec& out) {
  std::string_view mac = rest;
  std::string_view channel;
  if (const auto slash = rest.find('/'); slash != std::string_view::npos) {
    mac = rest.substr(0, slash);
    channel = rest.substr(slash + 1);
    if (channel.empty()) bad_spec(spec, "missing channel after '/'; channels are 1..30");
  }
  const auto addr = parse_bdaddr(mac);
  if (!addr) {
    bad_spec(spec, fmt::format("malformed Bluetooth address '{}'; expected six hex pairs "
                               "separated by ':', e.g. rfcomm://00:11:22:AA:BB:CC/1",
                               mac));
  }
  out.kind = LinkKind::kRfcomm;
  out.mac = *addr;
  out.channel = 1;
  if (!channel.empty()) {
    const auto c = parse_uint(channel, 1, 30);
    if (!c) bad_spec(spec, fmt::format("RFCOMM channel '{}' is not in 1..30", channel));
    out.channel = static_cast<std::uint8_t>(*c);
  }
}

}  // namespace

namespace detail {

std::pair<std::string, std::uint16_t> parse_host_port(std::string_view spec, std::string_view rest,
                                                      unsigned min_port) {
  std::string_view host;
  std::string_view port;
  if (!rest.empty() && rest.front() == '[') {  // [v6]:port
    const auto close = rest.find(']');
    if (close == std::string_view::npos || close + 1 >= rest.size() || rest[close + 1] != ':') {
      bad_spec(spec, "expected tcp://[IPV6]:PORT for an IPv6 address");
    }
    host = rest.substr(1, close - 1);
    port = rest.substr(close + 2);
  } else {
    const auto colon = rest.rfind(':');
    if (colon == std::string_view::npos)
      bad_spec(spec, "missing ':PORT'; expected tcp://HOST:PORT");
    host = rest.substr(0, colon);
    port = rest.substr(colon + 1);
    if (host.find(':') != std::string_view::npos) {
      bad_spec(spec, "an IPv6 address must be in brackets: tcp://[::1]:PORT");
    }
  }
  if (host.empty()) bad_spec(spec, "missing host; expected tcp://HOST:PORT");
  // Digits and dots only: an IPv4 address (never looked up as a host name), so it must be one.
  if (host.find_first_not_of("0123456789.") == std::string_view::npos) {
    boost::system::error_code aec;
    (void)boost::asio::ip::make_address_v4(std::string(host), aec);
    if (aec) {
      bad_spec(spec, fmt::format("'{}' is not an IPv4 address (four numbers 0..255 separated by "
                                 "'.')",
                                 host));
    }
  }
  const auto p = parse_uint(port, min_port, 65535);
  if (!p) bad_spec(spec, fmt::format("port number '{}' is not in {}..65535", port, min_port));
  return {std::string(host), static_cast<std::uint16_t>(*p)};
}

}  // namespace detail

LinkSpec parse_link_spec(std::string_view spec) {
  LinkSpec out;
  out.text = std::string(spec);
  if (spec.empty()) {
    throw ConfigError(fmt::format("no port given; {}", kForms));
  }
  const auto scheme_end = spec.find("://");
  if (scheme_end == std::string_view::npos) {
    out.kind = LinkKind::kSerial;
    out.path = std::string(spec);
    return out;
  }
  const auto scheme = spec.substr(0, scheme_end);
  const auto rest = spec.substr(scheme_end + 3);
  if (scheme == "tcp") {
    parse_tcp(spec, rest, out);
  } else if (scheme == "rfcomm") {
    parse_rfcomm(spec, rest, out);
  } else {
    bad_spec(spec, fmt::format("unknown scheme '{}://'; {}", scheme, kForms));
  }
  return out;
}

namespace {

void validate_spec(const LinkSpec& s, const LinkOptions& options) {
  if (s.kind == LinkKind::kSerial && !is_standard_baud(options.baud)) {
    throw ConfigError(baud_error_text(options.baud));
  }
  if (options.connect_timeout.count() <= 0 && s.kind != LinkKind::kSerial) {
    throw ConfigError(
        fmt::format("connect timeout {} ms is not positive", options.connect_timeout.count()));
  }
}

}  // namespace

void validate_link_spec(std::string_view spec, const LinkOptions& options) {
  const LinkSpec s = parse_link_spec(spec);
  validate_spec(s, options);
  // A path that exists but is no device at all (a regular file, a directory) is a usage error,
  // found before anything is opened. A device that is not a tty (/dev/null) is found at open.
  if (struct stat st{};
      s.kind == LinkKind::kSerial && ::stat(s.path.c_str(), &st) == 0 && !S_ISCHR(st.st_mode)) {
    const char* kind = S_ISREG(st.st_mode)    ? "a regular file"
                       : S_ISDIR(st.st_mode)  ? "a directory"
                       : S_ISFIFO(st.st_mode) ? "a FIFO"
                       : S_ISSOCK(st.st_mode) ? "a socket"
                                              : "a block device";
    throw ConfigError(
        fmt::format("serial {}: not a tty ({}); give the device node of a serial "
                    "port, e.g. /dev/ttyUSB0 or /dev/rfcomm0",
                    s.path, kind));
  }
}

// ---- open -------------------------------------------------------------------------------------

std::unique_ptr<Link> open_link(asio::io_context& io, std::string_view spec,
                                const LinkOptions& options, std::error_code& ec, std::string& why) {
  ec.clear();
  why.clear();
  LinkSpec s;
  try {
    s = parse_link_spec(spec);
    validate_spec(s, options);  // a path that is no tty: open_serial's ENOTTY
  } catch (const ConfigError& e) {
    ec = std::make_error_code(std::errc::invalid_argument);
    why = e.what();
    return nullptr;
  }
  switch (s.kind) {
    case LinkKind::kSerial:
      return open_serial(io, s.path, options, ec, why);
    case LinkKind::kTcp:
      return open_tcp(io, s.host, s.port, options, ec, why);
    case LinkKind::kRfcomm:
      return open_rfcomm(io, s.mac, s.channel, options, ec, why);
  }
  ec = std::make_error_code(std::errc::invalid_argument);
  why = "unknown link kind";
  return nullptr;
}

void async_open_link(asio::io_context& io, std::string_view spec, const LinkOptions& options,
                     OpenHandler handler) {
  LinkSpec s;
  try {
    s = parse_link_spec(spec);
    validate_spec(s, options);  // a path that is no tty: open_serial's ENOTTY
  } catch (const ConfigError& e) {
    asio::post(io, [h = std::move(handler), why = std::string(e.what())]() mutable {
      h(std::make_error_code(std::errc::invalid_argument), std::move(why), nullptr);
    });
    return;
  }
  switch (s.kind) {
    case LinkKind::kSerial: {
      // Opening a tty does not wait for anything, so it is done here and only the result is
      // deferred, to keep the "handler never runs inside the call" rule.
      std::error_code ec;
      std::string why;
      auto link = open_serial(io, s.path, options, ec, why);
      asio::post(io, [h = std::move(handler), ec, why = std::move(why),
                      l = std::move(link)]() mutable { h(ec, std::move(why), std::move(l)); });
      return;
    }
    case LinkKind::kTcp:
      async_open_tcp(io, s.host, s.port, options, std::move(handler));
      return;
    case LinkKind::kRfcomm:
      async_open_rfcomm(io, s.mac, s.channel, options, std::move(handler));
      return;
  }
}

// ---- in-memory pair ---------------------------------------------------------------------------

namespace {

// One direction of the pair: bytes written by one end, waiting to be read by the other.
struct Pipe {
  std::deque<std::uint8_t> bytes;
  std::span<std::uint8_t> read_buf;
  Link::Handler read_handler;  // set while a read is pending
  bool writer_closed = false;
  bool reader_closed = false;
  bool reader_destroyed = false;
  bool writer_destroyed = false;
};

struct PairState {
  explicit PairState(asio::io_context& c) : io(c) {}
  asio::io_context& io;
  Pipe dir[2];  // dir[i]: written by end i, read by end 1 - i
};

class MemoryLink final : public Link {
 public:
  MemoryLink(std::shared_ptr<PairState> st, int end) : st_(std::move(st)), end_(end) {}
  ~MemoryLink() override {
    in().reader_destroyed = true;
    out().writer_destroyed = true;
    in().read_handler = nullptr;
    shutdown();
  }

  void async_read_some(std::span<std::uint8_t> buf, Handler h) override {
    Pipe& p = in();
    if (p.reader_closed) {
      post_reader(std::move(h), std::make_error_code(std::errc::bad_file_descriptor), 0);
      return;
    }
    p.read_buf = buf;
    p.read_handler = std::move(h);
    pump(st_, 1 - end_);
  }

  void async_write(std::span<const std::uint8_t> data, Handler h) override {
    Pipe& p = out();
    if (p.writer_closed) {
      post_writer(std::move(h), std::make_error_code(std::errc::bad_file_descriptor), 0);
      return;
    }
    if (p.reader_closed) {
      post_writer(std::move(h), std::make_error_code(std::errc::broken_pipe), 0);
      return;
    }
    p.bytes.insert(p.bytes.end(), data.begin(), data.end());
    post_writer(std::move(h), {}, data.size());
    pump(st_, end_);
  }

  void close() override {
    Pipe& p = in();
    if (p.read_handler && !p.reader_closed) {
      post_reader(std::exchange(p.read_handler, nullptr),
                  std::make_error_code(std::errc::operation_canceled), 0);
    }
    shutdown();
  }

  std::string description() const override { return fmt::format("memory end {}", end_); }

 private:
  Pipe& in() { return st_->dir[1 - end_]; }
  Pipe& out() { return st_->dir[end_]; }

  void shutdown() {
    in().reader_closed = true;
    in().bytes.clear();
    out().writer_closed = true;
    pump(st_, end_);  // the peer's pending read sees eof
  }

  // Completions are posted; they are dropped if this end is destroyed meanwhile.
  void post_reader(Handler h, std::error_code ec, std::size_t n) {
    asio::post(st_->io, [st = st_, d = 1 - end_, h = std::move(h), ec, n] {
      if (!st->dir[d].reader_destroyed) h(ec, n);
    });
  }
  void post_writer(Handler h, std::error_code ec, std::size_t n) {
    asio::post(st_->io, [st = st_, d = end_, h = std::move(h), ec, n] {
      if (!st->dir[d].writer_destroyed) h(ec, n);
    });
  }

  // Completes the pending read of direction d (written by end d) if it can be completed.
  static void pump(const std::shared_ptr<PairState>& st, int d) {
    Pipe& p = st->dir[d];
    if (!p.read_handler || p.reader_destroyed) return;
    if (!p.bytes.empty()) {
      const std::size_t n = std::min(p.read_buf.size(), p.bytes.size());
      std::copy_n(p.bytes.begin(), n, p.read_buf.begin());
      p.bytes.erase(p.bytes.begin(), p.bytes.begin() + static_cast<std::ptrdiff_t>(n));
      asio::post(st->io, [st, d, h = std::exchange(p.read_handler, nullptr), n] {
        if (!st->dir[d].reader_destroyed) h({}, n);
      });
    } else if (p.writer_closed) {
      asio::post(st->io, [st, d, h = std::exchange(p.read_handler, nullptr)] {
        if (!st->dir[d].reader_destroyed) h(make_error_code(LinkErrc::kEof), 0);
      });
    }
  }

  std::shared_ptr<PairState> st_;
  int end_;
};

}  // namespace

std::pair<std::unique_ptr<Link>, std::unique_ptr<Link>> make_memory_link_pair(
    asio::io_context& io) {
  auto st = std::make_shared<PairState>(io);
  return {std::make_unique<MemoryLink>(st, 0), std::make_unique<MemoryLink>(st, 1)};
}

// ---- UniqueFd -----------------------------------------------------------------------------------

UniqueFd& UniqueFd::operator=(UniqueFd&& o) noexcept {
  if (this != &o) reset(o.release());
  return *this;
}

UniqueFd::~UniqueFd() {
  reset();
}

void UniqueFd::reset(int fd) noexcept {
  if (fd_ >= 0) ::close(fd_);
  fd_ = fd;
}

}  // namespace ground::io
