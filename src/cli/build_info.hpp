// What `ground --version` says beside the version: the git commit the binary was built from
// and the build type, captured at build time (scripts/cmake/build_info.cmake writes
// build_info.cpp).
#pragma once

namespace ground::cli {
extern const char* const kGitCommit;  // "1a2b3c4d5e6f", "...-dirty", or "unknown" (no .git)
extern const char* const kBuildType;  // CMAKE_BUILD_TYPE: "RelWithDebInfo", "Release", ...
}  // namespace ground::cli
