// Output files (--csv, --svg, --plot): written to a temporary file in the same directory and
// renamed into place, so a crash never leaves half a file and a symlink at the path is
// replaced, never followed (it cannot be used to truncate what it points at). A path that is
// a device or a FIFO (/dev/stdout, a pipe) is written directly; there is nothing to replace.
#pragma once

#include <string>

namespace ground::cli {

// Writes `content` to `path`; `option` ("--csv") names it in errors.
// @throws Exit 2 when the file cannot be created (a missing directory, a directory at the
// path, no permission), Exit 1 when writing fails (a full disk, /dev/full).
void write_output_file(const std::string& path, const std::string& content, const char* option);

}  // namespace ground::cli
