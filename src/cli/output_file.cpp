#include "output_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>

#include <fmt/core.h>

#include "command.hpp"

namespace ground::cli {
namespace {

// Writes all of content to fd; errno of the failure, or 0.
int write_all(int fd, const std::string& content) {
  std::size_t off = 0;
  while (off < content.size()) {
    const ssize_t n = ::write(fd, content.data() + off, content.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) return errno;
    off += static_cast<std::size_t>(n);
  }
  return 0;
}

[[noreturn]] void write_failed(const char* option, const std::string& path, int e) {
  throw Exit(kExitFailure, fmt::format("{} {}: cannot write: {}", option, path, std::strerror(e)));
}

}  // namespace

void write_output_file(const std::string& path, const std::string& content, const char* option) {
  struct stat st {};
  const bool exists = ::stat(path.c_str(), &st) == 0;  // what a symlink points at
  if (exists && S_ISDIR(st.st_mode)) {
    throw Exit(kExitUsage, fmt::format("{} {}: is a directory", option, path));
  }
  if (exists && !S_ISREG(st.st_mode)) {
    // A device or a FIFO: written in place.
    const int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
    if (fd < 0) {
      throw Exit(kExitUsage,
                 fmt::format("{} {}: cannot open: {}", option, path, std::strerror(errno)));
    }
    const int e = write_all(fd, content);
    ::close(fd);
    if (e) write_failed(option, path, e);
    return;
  }
  const std::filesystem::path p(path);
  const std::string dir = p.has_parent_path() ? p.parent_path().string() : std::string(".");
  std::string tmp = dir + "/." + p.filename().string() + ".tmpXXXXXX";
  const int fd = ::mkstemp(tmp.data());
  if (fd < 0) {
    throw Exit(kExitUsage, fmt::format("{} {}: cannot create a file in {}: {}", option, path, dir,
                                       std::strerror(errno)));
  }
  int e = write_all(fd, content);
  if (!e && ::fchmod(fd, 0644) != 0) e = errno;
  if (!e && ::fsync(fd) != 0) e = errno;
  if (::close(fd) != 0 && !e) e = errno;
  if (!e && ::rename(tmp.c_str(), path.c_str()) != 0) e = errno;
  if (e) {
    ::unlink(tmp.c_str());
    write_failed(option, path, e);
  }
}

}  // namespace ground::cli
