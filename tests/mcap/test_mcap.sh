#!/usr/bin/env bash
# MCAP export, end to end: `ground tx --emulate ... --log run.glog --mcap tx.mcap` writes the
# MCAP during the run; `ground replay run.glog --mcap replay.mcap` exports the log afterwards:
# the same records, so the same bytes. Then check_mcap.cjs reads it with @mcap/core under node
# and checks every channel, the message counts and values against `ground replay --json` and
# `--csv` of the same log: the zstd-compressed default (decompressed with fzstd), and the same
# log exported with --mcap-compression none.
#   test_mcap.sh GROUND NODE NODE_MODULES SCENARIO|pty   (pty: over a real pty to `ground emu --pty`)
set -euo pipefail
ground=$1 node=$2 modules=$3 scenario=$4
here=$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)
fail() { echo "FAIL: $*" >&2; exit 1; }
for m in @mcap/core fzstd; do
  [ -f "$modules/$m/package.json" ] ||
    fail "$m is not installed in $modules (scripts/setup installs it with npm)"
done
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"

if [ "$scenario" = pty ]; then
  # A real link in real time: `ground emu --pty` as a separate process, the host clock.
  "$ground" emu --pty > emu.out 2> emu.err &
  emu=$!
  trap 'kill $emu 2>/dev/null || true; rm -rf "$work"' EXIT
  for _ in $(seq 50); do [ -s emu.out ] && break; sleep 0.1; done
  port=$(head -n 1 emu.out)
  [ -n "$port" ] || fail "ground emu --pty printed no pty: $(cat emu.err)"
  "$ground" tx --traj line --length 0.3 --speed 0.2 --port "$port" -q \
    --log run.glog --mcap tx.mcap > tx.out || fail "tx exited $?: $(cat tx.out)"
  kill $emu
  wait $emu 2>/dev/null || true
  rm -f emu.out emu.err
else
  "$ground" tx --traj circle --radius 0.3 --emulate --scenario "$scenario" --seed 11 -q \
    --log run.glog --mcap tx.mcap > tx.out || fail "tx exited $?: $(cat tx.out)"
fi
grep -q "^  mcap  *tx.mcap ([0-9]* messages)" tx.out || fail "tx's summary names the MCAP: $(cat tx.out)"
[ -z "$(ls -A . | grep -v '^\(run.glog\|tx.mcap\|tx.out\)$')" ] || fail "left behind: $(ls -A)"
"$ground" replay run.glog --mcap replay.mcap > replay.out || fail "replay exited $?"
grep -q "^  mcap  *replay.mcap ([0-9]* messages on 14 channels, [0-9]* bytes)" replay.out ||
  fail "replay's report names the MCAP: $(cat replay.out)"
cmp tx.mcap replay.mcap || fail "the MCAP written during the run differs from the log's export"
"$ground" replay run.glog --json > replay.json
"$ground" replay run.glog --csv run.csv > /dev/null
# zstd chunks by default; uncompressed with --mcap-compression none, the same messages.
NODE_PATH=$modules "$node" "$here/check_mcap.cjs" tx.mcap replay.json run.csv zstd
"$ground" replay run.glog --mcap plain.mcap --mcap-compression none > /dev/null ||
  fail "replay --mcap-compression none exited $?"
NODE_PATH=$modules "$node" "$here/check_mcap.cjs" plain.mcap replay.json run.csv none
size() { stat -c %s "$1"; }
[ "$(size tx.mcap)" -lt "$(size plain.mcap)" ] || fail "zstd is no smaller than none"
echo "sizes: log $(size run.glog) B, MCAP zstd $(size tx.mcap) B, uncompressed $(size plain.mcap) B"
