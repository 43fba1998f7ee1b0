// Serial tty links: open, lock, configure raw 8N1, and explain every failure.
#include "ground/io/serial.hpp"

#include <fcntl.h>
#include <grp.h>
#include <sys/file.h>
#include <sys/ioctl.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <termios.h>
#include <unistd.h>

#include <cerrno>
#include <utility>
#include <vector>

#include <fmt/format.h>

#include "ground/io/ports.hpp"
#include "stream_link.hpp"

namespace ground::io {

namespace {

struct BaudSpeed {
  unsigned baud;
  speed_t speed;
};

// The termios constants for every rate of standard_bauds(), same order.
constexpr BaudSpeed kSpeeds[] = {
    {50, B50},           {75, B75},           {110, B110},         {134, B134},
    {150, B150},         {200, B200},         {300, B300},         {600, B600},
    {1200, B1200},       {1800, B1800},       {2400, B2400},       {4800, B4800},
    {9600, B9600},       {19200, B19200},     {38400, B38400},     {57600, B57600},
    {115200, B115200},   {230400, B230400},   {460800, B460800},   {500000, B500000},
    {576000, B576000},   {921600, B921600},   {1000000, B1000000}, {1152000, B1152000},
    {1500000, B1500000}, {2000000, B2000000}, {2500000, B2500000}, {3000000, B3000000},
    {3500000, B3500000}, {4000000, B4000000}};

std::optional<speed_t> speed_for(unsigned baud) {
  for (const auto& s : kSpeeds) {
    if (s.baud == baud) return s.speed;
  }
  return std::nullopt;
}

unsigned baud_for(speed_t speed) {
  for (const auto& s : kSpeeds) {
    if (s.speed == speed) return s.baud;
  }
  return 0;
}

// Unix98 pty slaves have majors 136..143 (UNIX98_PTY_SLAVE_MAJOR + 0..7).
bool is_pty_slave(dev_t rdev) {
  return major(rdev) >= 136 && major(rdev) <= 143;
}

std::error_code errno_code(int e) {
  return {e, std::system_category()};
}

const char* file_kind(mode_t mode) {
  if (S_ISREG(mode)) return "a regular file";
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISFIFO(mode)) return "a FIFO";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISLNK(mode)) return "a symbolic link";
  return "a character device that is not a terminal";
}

std::string group_name(gid_t gid) {
  std::vector<char> buf(4096);
  group g{};
  group* result = nullptr;
  if (getgrgid_r(gid, &g, buf.data(), buf.size(), &result) == 0 && result != nullptr) {
    return result->gr_name;
  }
  return std::to_string(gid);
}

std::string permission_text(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    return fmt::format("serial {}: permission denied (a directory on the way is not searchable)",
                       path);
  }
  const std::string group = group_name(st.st_gid);
  return fmt::format(
      "serial {}: permission denied (the device belongs to group '{}', mode {:04o}; add your "
      "user to that group: sudo usermod -aG {} $USER, then log in again)",
      path, group, st.st_mode & 07777, group);
}

std::string busy_text(const std::string& path) {
  std::string who;
  const HolderScan scan = find_holders(path);
  for (const auto& h : scan.holders) {
    if (h.pid == static_cast<int>(::getpid())) continue;  // our own other handle is no news
    who += fmt::format("{}pid {} ({})", who.empty() ? "" : ", ", h.pid, h.command);
  }
  return fmt::format(
      "serial {}: busy: another process has it open exclusively{}; close that program first", path,
      who.empty() ? "" : fmt::format(" (held by {})", who));
}

}  // namespace

std::string baud_error_text(unsigned baud) {
  return fmt::format("baud {} is not a standard serial rate; valid rates: {}", baud,
                     fmt::join(standard_bauds(), ", "));
}

unsigned tty_baud(int fd) {
  termios t{};
  if (::tcgetattr(fd, &t) != 0) return 0;
  const unsigned out = baud_for(::cfgetospeed(&t));
  return out == baud_for(::cfgetispeed(&t)) ? out : 0;
}

std::error_code configure_raw_tty(int fd, unsigned baud) {
  const auto speed = speed_for(baud);
  if (!speed) return errno_code(EINVAL);
  termios t{};
  if (::tcgetattr(fd, &t) != 0) return errno_code(errno);
  ::cfmakeraw(&t);  // no echo, no canonical mode, no signals, no CR/NL translation, CS8
  t.c_cflag |= CLOCAL | CREAD;
  t.c_cflag &= ~static_cast<tcflag_t>(PARENB | CSTOPB | CRTSCTS | CSIZE);
  t.c_cflag |= CS8;
  t.c_iflag &= ~static_cast<tcflag_t>(IXON | IXOFF | IXANY);
  t.c_cc[VMIN] = 1;
  t.c_cc[VTIME] = 0;
  if (::cfsetispeed(&t, *speed) != 0 || ::cfsetospeed(&t, *speed) != 0) return errno_code(EINVAL);
  if (::tcsetattr(fd, TCSANOW, &t) != 0) return errno_code(errno);
  // tcsetattr succeeds if any one change took; read back what the driver really kept.
  if (tty_baud(fd) != baud) return errno_code(EIO);
  return {};
}

std::unique_ptr<Link> make_fd_link(asio::io_context& io, UniqueFd fd, std::string description) {
  asio::posix::stream_descriptor sd(io);
  sd.assign(fd.release());
  boost::system::error_code ignored;
  sd.non_blocking(true, ignored);
  return std::make_unique<detail::StreamLink<asio::posix::stream_descriptor>>(
      std::move(sd), std::move(description));
}

std::unique_ptr<Link> open_serial(asio::io_context& io, const std::string& path,
                                  const LinkOptions& options, std::error_code& ec,
                                  std::string& why) {
  ec.clear();
  why.clear();
  auto fail = [&](int err, std::string text) -> std::unique_ptr<Link> {
    ec = errno_code(err);
    why = std::move(text);
    return nullptr;
  };
  if (!is_standard_baud(options.baud)) {
    return fail(EINVAL, fmt::format("serial {}: {}", path, baud_error_text(options.baud)));
  }
  const auto no_device = [&] {
    return fmt::format(
        "serial {}: no such device (nothing at that path: is the adapter plugged in, the "
        "Bluetooth device bound? `ground ports` lists candidates)",
        path);
  };

  // stat first, so a regular file or a FIFO is never opened (opening a FIFO could block).
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    const int e = errno;
    if (e == ENOENT || e == ENOTDIR) return fail(ENOENT, no_device());
    if (e == EACCES) return fail(EACCES, permission_text(path));
    return fail(e, fmt::format("serial {}: cannot open: {}", path, detail::errno_text(e)));
  }
  if (!S_ISCHR(st.st_mode)) {
    return fail(ENOTTY, fmt::format("serial {}: not a tty ({}); give the device node of a "
                                    "serial port, e.g. /dev/ttyUSB0 or /dev/rfcomm0",
                                    path, file_kind(st.st_mode)));
  }

  UniqueFd fd(::open(path.c_str(), O_RDWR | O_NOCTTY | O_NONBLOCK | O_CLOEXEC));
  if (!fd) {
    const int e = errno;
    switch (e) {
      case ENOENT:
      case ENODEV:
      case ENXIO:
        return fail(e, no_device());
      case EACCES:
      case EPERM:
        return fail(EACCES, permission_text(path));
      case EBUSY:  // TIOCEXCL set by another (unprivileged) holder
        return fail(EBUSY, busy_text(path));
      default:
        return fail(e, fmt::format("serial {}: cannot open: {}", path, detail::errno_text(e)));
    }
  }
  if (!::isatty(fd.get())) {
    return fail(ENOTTY, fmt::format("serial {}: not a tty ({}); give the device node of a "
                                    "serial port, e.g. /dev/ttyUSB0 or /dev/rfcomm0",
                                    path, file_kind(st.st_mode)));
  }
  if (options.exclusive) {
    // The flock first: TIOCEXCL is a property of the tty, and setting it while someone else
    // holds the port would lock them in with us.
    if (::flock(fd.get(), LOCK_EX | LOCK_NB) != 0) {
      const int e = errno;
      if (e == EWOULDBLOCK) return fail(EBUSY, busy_text(path));
      return fail(e, fmt::format("serial {}: cannot lock: {}", path, detail::errno_text(e)));
    }
    // TIOCEXCL only on real ports. On a pty slave the flag outlives its holder (the pair,
    // and so the flag, lasts as long as the master side), so a client that was killed would
    // lock every later client out of an emulator; the flock, which dies with its process,
    // is what keeps a pty exclusive.
    if (!is_pty_slave(st.st_rdev) && ::ioctl(fd.get(), TIOCEXCL) != 0) {
      const int e = errno;
      return fail(e, fmt::format("serial {}: cannot make exclusive (TIOCEXCL): {}", path,
                                 detail::errno_text(e)));
    }
  }
  if (const auto cerr = configure_raw_tty(fd.get(), options.baud)) {
    if (cerr.value() == EIO) {
      return fail(EIO, fmt::format("serial {}: the driver did not accept {} baud (it kept {})",
                                   path, options.baud, tty_baud(fd.get())));
    }
    return fail(cerr.value(), fmt::format("serial {}: cannot configure raw 8N1 at {} baud: {}",
                                          path, options.baud, cerr.message()));
  }
  // Output an earlier holder queued and never sent is not ours to send. Input already waiting
  // is kept (PROTOCOL.md 8.1): it may hold the robot's boot EVENT RESET (the open itself can
  // reset a board through DTR), and flushing it could cut a frame in two. An earlier session's
  // tail is harmless: the session ignores telemetry before its HELLO_ACK, and a frame cut by
  // the open is one framing error, counted.
  ::tcflush(fd.get(), TCOFLUSH);
  return make_fd_link(io, std::move(fd), fmt::format("serial {} @{}", path, options.baud));
}

}  // namespace ground::io
