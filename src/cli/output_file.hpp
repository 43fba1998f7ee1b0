// Output files (--csv, --svg, --plot): written to a temporary file in the same directory and
// renamed into place, so a crash never leaves half a file and a symlink at the path is
// replaced, never followed (it cannot be used to truncate what it points at). A path that is
// a device or a FIFO (/dev/stdout, a pipe) is written directly; there is nothing to replace.
#pragma once

#include <cstdint>
#include <span>
#include <string>

namespace ground::cli {

// Writes `content` to `path`; `option` ("--csv") names it in errors.
// @throws Exit 2 when the file cannot be created (a missing directory, a directory at the
// path, no permission), Exit 1 when writing fails (a full disk, /dev/full).
void write_output_file(const std::string& path, const std::string& content, const char* option);

// The same rules for a file written in pieces while a run goes on (--mcap): the temporary
// file is created at once (so a path that cannot be written is refused, exit 2, before
// anything starts), written as the pieces come, and renamed into place by commit(); destroyed
// without commit() (the command failed before its end), the temporary is removed. "-" is
// stdout (take_stdout()). A write error is remembered and reported by commit() (exit 1).
class StreamedOutputFile {
 public:
  StreamedOutputFile(const std::string& path, const char* option);
  ~StreamedOutputFile();
  StreamedOutputFile(const StreamedOutputFile&) = delete;
  StreamedOutputFile& operator=(const StreamedOutputFile&) = delete;

  void write(std::span<const std::uint8_t> bytes);
  // @throws Exit 1 when a write, the fsync or the rename failed.
  void commit();
  // "stdout" for "-", else the path.
  std::string name() const { return path_ == "-" ? "stdout" : path_; }

 private:
  std::string path_, tmp_;  // tmp_ "" when written in place (stdout, a device, a FIFO)
  const char* option_;
  int fd_ = -1;
  int error_ = 0;
  bool committed_ = false;
};

// For a binary output on "-": a duplicate of fd 1 for it, and fd 1 pointed at stderr, so that
// what the command prints afterwards (its summary) cannot land in the binary stream; SIGPIPE
// ignored (a reader that goes away is a write error, not a killed run).
// @throws Exit 2 when stdout is a terminal (binary on a terminal helps nobody), naming option.
int take_stdout(const char* option);

}  // namespace ground::cli
