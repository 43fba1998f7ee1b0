#!/usr/bin/env bash
# find_package(ground) against the staged install: configure, build and run consumer/.
#   test_find_package.sh STAGE CONSUMER_SOURCE C_COMPILER CXX_COMPILER VERSION [CXX_FLAGS LDFLAGS]
# CXX_FLAGS and LDFLAGS: those of the build that was installed (the sanitizer build's libraries
# need their runtime in whatever links them).
set -euo pipefail
stage=$1 src=$2
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cmake -S "$src" -B "$work" -DCMAKE_PREFIX_PATH="$stage" -DCMAKE_C_COMPILER="$3" \
      -DCMAKE_CXX_COMPILER="$4" -DCMAKE_BUILD_TYPE=Release -DCMAKE_C_FLAGS="${6:-}" \
      -DCMAKE_CXX_FLAGS="${6:-}" -DCMAKE_EXE_LINKER_FLAGS="${7:-}" > "$work/configure.log" ||
  { cat "$work/configure.log"; exit 1; }
cmake --build "$work" -j2 > "$work/build.log" || { cat "$work/build.log"; exit 1; }
out=$("$work/consumer")
echo "$out"
# CRC of "123456789" = 0x29B1 (PROTOCOL.md); circle r = 0.5 m at 0.2 m/s with 1.2 s of ramps:
# 2 pi 0.5 / 0.2 + 1.2 = 16.908 s.
[ "$out" = "ground $5 crc 0x29B1 duration 16.908 s" ] || { echo "unexpected: $out"; exit 1; }
