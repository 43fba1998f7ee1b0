# Writes OUTPUT (a C++ source) with the git commit of SOURCE_DIR and BUILD_TYPE, rewriting it
# only when they change: run at every build (the ground_build_info target), so that
# `ground --version` names the commit it was built from, and `ground` relinks only when that
# changes. Outside a git checkout of SOURCE_DIR itself (a source tarball, perhaps unpacked
# inside some other repository) the commit is "unknown".
#   cmake -DSOURCE_DIR=... -DOUTPUT=... -DBUILD_TYPE=... -P build_info.cmake
set(commit "unknown")
find_package(Git QUIET)
if(GIT_FOUND)
  execute_process(COMMAND ${GIT_EXECUTABLE} -C ${SOURCE_DIR} rev-parse --show-toplevel
                  OUTPUT_VARIABLE top RESULT_VARIABLE rc ERROR_QUIET
                  OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(rc EQUAL 0)
    file(REAL_PATH "${top}" top)
    file(REAL_PATH "${SOURCE_DIR}" src)
  endif()
  if(rc EQUAL 0 AND top STREQUAL src)
    execute_process(COMMAND ${GIT_EXECUTABLE} -C ${SOURCE_DIR} rev-parse --short=12 HEAD
                    OUTPUT_VARIABLE head RESULT_VARIABLE rc ERROR_QUIET
                    OUTPUT_STRIP_TRAILING_WHITESPACE)
    if(rc EQUAL 0 AND head)
      set(commit "${head}")
      execute_process(COMMAND ${GIT_EXECUTABLE} -C ${SOURCE_DIR} status --porcelain
                              --untracked-files=no
                      OUTPUT_VARIABLE changes RESULT_VARIABLE rc ERROR_QUIET)
      if(rc EQUAL 0 AND NOT changes STREQUAL "")
        string(APPEND commit "-dirty")
      endif()
    endif()
  endif()
endif()
if(NOT BUILD_TYPE)
  set(BUILD_TYPE "unspecified")
endif()
set(text "// Generated at build time by scripts/cmake/build_info.cmake: do not edit.
#include \"build_info.hpp\"

namespace ground::cli {
const char* const kGitCommit = \"${commit}\";
const char* const kBuildType = \"${BUILD_TYPE}\";
}  // namespace ground::cli
")
if(EXISTS "${OUTPUT}")
  file(READ "${OUTPUT}" old)
else()
  set(old "")
endif()
if(NOT old STREQUAL text)
  file(WRITE "${OUTPUT}" "${text}")
endif()
