// Input files (configs, waypoint files, run logs): only regular files are read, and configs are
// bounded in size, so /dev/zero, a FIFO or a directory given by mistake is a named error at once
// instead of memory growing without bound or a read that blocks forever.
#pragma once

#include <cstddef>
#include <string>

namespace ground {

// Configs and waypoint files are at most this large (a config is a few KiB).
inline constexpr std::size_t kMaxConfigBytes = std::size_t{16} << 20;

// What kind of file is at `path` when it is not a regular one: "a directory", "a FIFO",
// "a character device", "a block device", "a socket"; "" for a regular file.
std::string non_regular_kind(const std::string& path);

// Opens a regular file for reading (never blocks on a FIFO) and returns its descriptor.
// @throws ConfigError "<path>: cannot read: <reason>" or "<path>: not a regular file (a FIFO)".
int open_regular_file(const std::string& path);

// The whole content of a regular file of at most max_bytes.
// @throws ConfigError as open_regular_file(), or "<path>: too large (<n> MiB; the limit for
// <what> is <m> MiB)".
std::string read_regular_file(const std::string& path, std::size_t max_bytes = kMaxConfigBytes,
                              const char* what = "a configuration file");

}  // namespace ground
