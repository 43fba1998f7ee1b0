// Helpers shared by the tests that run the real `ground` binary or touch real files.
#pragma once

#include <string>

namespace ground::test {

// The whole content of a file ("" when it cannot be read).
std::string slurp(const std::string& path);
// Writes text to path (truncating).
void write_file(const std::string& path, const std::string& text);

// A scratch file name private to this process and the running test: ctest runs the cases of
// one executable in parallel processes in one directory.
std::string scratch(const std::string& name);

struct ShellResult {
  int code = -1;  // exit code; -1 when the shell did not exit normally
  std::string out, err;
};

// Runs `ground <args>` through /bin/sh (the caller quotes args where needed), stdout and
// stderr captured through scratch files.
ShellResult ground(const std::string& args);

}  // namespace ground::test
