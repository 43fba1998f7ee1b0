#include "output_file.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <csignal>
#include <cstdio>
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

int take_stdout(const char* option) {
  std::fflush(stdout);
  if (::isatty(STDOUT_FILENO) == 1) {
    throw Exit(kExitUsage, fmt::format("{} -: stdout is a terminal, and the output is binary; "
                                       "pipe it or redirect it to a file",
                                       option));
  }
  const int fd = ::fcntl(STDOUT_FILENO, F_DUPFD_CLOEXEC, 3);
  if (fd < 0 || ::dup2(STDERR_FILENO, STDOUT_FILENO) < 0) {
    throw Exit(kExitUsage,
               fmt::format("{} -: cannot use stdout: {}", option, std::strerror(errno)));
  }
  std::signal(SIGPIPE, SIG_IGN);
  return fd;
}

StreamedOutputFile::StreamedOutputFile(const std::string& path, const char* option)
    : path_(path), option_(option) {
  if (path == "-") {
    fd_ = take_stdout(option);
    return;
  }
  struct stat st {};
  const bool exists = ::stat(path.c_str(), &st) == 0;
  if (exists && S_ISDIR(st.st_mode)) {
    throw Exit(kExitUsage, fmt::format("{} {}: is a directory", option, path));
  }
  if (exists && !S_ISREG(st.st_mode)) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
    if (fd_ < 0) {
      throw Exit(kExitUsage,
                 fmt::format("{} {}: cannot open: {}", option, path, std::strerror(errno)));
    }
    return;
  }
  const std::filesystem::path p(path);
  const std::string dir = p.has_parent_path() ? p.parent_path().string() : std::string(".");
  tmp_ = dir + "/." + p.filename().string() + ".tmpXXXXXX";
  fd_ = ::mkstemp(tmp_.data());
  if (fd_ < 0) {
    throw Exit(kExitUsage, fmt::format("{} {}: cannot create a file in {}: {}", option, path, dir,
                                       std::strerror(errno)));
  }
}

StreamedOutputFile::~StreamedOutputFile() {
  if (fd_ >= 0) ::close(fd_);
  if (!committed_ && !tmp_.empty()) ::unlink(tmp_.c_str());
}

void StreamedOutputFile::write(std::span<const std::uint8_t> bytes) {
  if (fd_ < 0 || error_ != 0) return;
  std::size_t off = 0;
  while (off < bytes.size()) {
    const ssize_t n = ::write(fd_, bytes.data() + off, bytes.size() - off);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      error_ = errno;
      return;
    }
    off += static_cast<std::size_t>(n);
  }
}

void StreamedOutputFile::commit() {
  if (committed_ || fd_ < 0) return;
  int e = error_;
  if (!tmp_.empty()) {
    if (!e && ::fchmod(fd_, 0644) != 0) e = errno;
    if (!e && ::fsync(fd_) != 0) e = errno;
  }
  if (::close(fd_) != 0 && !e) e = errno;
  fd_ = -1;
  if (!e && !tmp_.empty() && ::rename(tmp_.c_str(), path_.c_str()) != 0) e = errno;
  if (e) {
    if (!tmp_.empty()) ::unlink(tmp_.c_str());
    write_failed(option_, name(), e);
  }
  committed_ = true;
}

}  // namespace ground::cli
