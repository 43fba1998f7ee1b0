#include "ground/input_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>

#include <fmt/core.h>

#include "ground/error.hpp"

namespace ground {
namespace {

const char* kind_of(mode_t m) {
  if (S_ISREG(m)) return "";
  if (S_ISDIR(m)) return "a directory";
  if (S_ISFIFO(m)) return "a FIFO";
  if (S_ISCHR(m)) return "a character device";
  if (S_ISBLK(m)) return "a block device";
  if (S_ISSOCK(m)) return "a socket";
  return "not a file";
}

std::string mib(std::uint64_t bytes) {
  return fmt::format("{:.1f}", static_cast<double>(bytes) / (1 << 20));
}

}  // namespace

std::string non_regular_kind(const std::string& path) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) return {};
  return kind_of(st.st_mode);
}

int open_regular_file(const std::string& path) {
  // O_NONBLOCK: opening a FIFO with no writer would block; the type is checked right after.
  const int fd = ::open(path.c_str(), O_RDONLY | O_NONBLOCK | O_CLOEXEC);
  if (fd < 0) throw ConfigError(fmt::format("{}: cannot read: {}", path, std::strerror(errno)));
  struct stat st {};
  if (::fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    const int e = errno;
    ::close(fd);
    if (!S_ISREG(st.st_mode) && st.st_mode != 0) {
      throw ConfigError(fmt::format("{}: not a regular file ({})", path, kind_of(st.st_mode)));
    }
    throw ConfigError(fmt::format("{}: cannot read: {}", path, std::strerror(e)));
  }
  ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  return fd;
}

std::string read_regular_file(const std::string& path, std::size_t max_bytes, const char* what) {
  const int fd = open_regular_file(path);
  struct stat st {};
  ::fstat(fd, &st);
  auto too_large = [&](std::uint64_t n) {
    ::close(fd);
    throw ConfigError(fmt::format("{}: too large ({} MiB; the limit for {} is {} MiB)", path,
                                  mib(n), what, mib(max_bytes)));
  };
  if (static_cast<std::uint64_t>(st.st_size) > max_bytes)
    too_large(static_cast<std::uint64_t>(st.st_size));
  std::string out(static_cast<std::size_t>(st.st_size), '\0');
  std::size_t used = 0;
  while (true) {
    if (used == out.size()) {
      if (out.size() > max_bytes) too_large(out.size());  // it grew while being read
      out.resize(std::max<std::size_t>(4096, out.size() * 2));
    }
    const ssize_t n = ::read(fd, out.data() + used, out.size() - used);
    if (n < 0) {
      if (errno == EINTR) continue;
      const int e = errno;
      ::close(fd);
      throw ConfigError(fmt::format("{}: cannot read: {}", path, std::strerror(e)));
    }
    if (n == 0) break;
    used += static_cast<std::size_t>(n);
  }
  ::close(fd);
  if (used > max_bytes) too_large(used);
  out.resize(used);
  return out;
}

}  // namespace ground
