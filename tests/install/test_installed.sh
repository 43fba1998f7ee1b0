#!/usr/bin/env bash
# The staged install (cmake --install BUILD --prefix STAGE, the install_stage fixture), used as
# a user would: from an empty directory outside the source and build trees, with an empty
# HOME and no GROUND_CONFIG_DIR, so that only the install's share/ground can be found.
#   test_installed.sh STAGE
set -euo pipefail
stage=$1
g=$stage/bin/ground
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cd "$work"
export HOME=$work XDG_CONFIG_HOME=$work/xdg
unset GROUND_CONFIG_DIR
fail() { echo "FAIL: $*" >&2; exit 1; }

# What the install holds.
for f in bin/ground share/ground/robot.json share/ground/gains.json \
         share/ground/scenarios/nominal.json share/doc/ground/PROTOCOL.md \
         share/doc/ground/LOGFORMAT.md share/bash-completion/completions/ground \
         share/zsh/vendor-completions/_ground share/fish/vendor_completions.d/ground.fish \
         share/man/man1/ground.1 share/man/man1/ground-tx.1 share/man/man1/ground-gains.1 \
         lib/cmake/ground/groundConfig.cmake include/robotlink/frame.h include/ground/version.hpp; do
  [ -e "$stage/$f" ] || fail "$f not installed"
done
# A man page per subcommand, each a real page (help2man's .TH and the options).
for sub in $("$g" completion bash | sed -n 's/^      \(.*\)) sub=.*/\1/p' | tr '|' ' '); do
  page=$stage/share/man/man1/ground-$sub.1
  [ -s "$page" ] || fail "no man page for $sub"
  grep -q '^\.TH GROUND-' "$page" || fail "$page: no .TH"
  # NAME: "ground-SUB - DESCRIPTION", the description being the one the CLI definition gives
  # (the first line of `ground SUB --help`), roff's \- read back as -.
  name=$(sed -n '/^\.SH NAME$/{n;p;q}' "$page" | sed 's/\\-/-/g')
  "$g" "$sub" --help > "$work/help.txt"  # not piped into head: pipefail would see SIGPIPE
  want="ground-$sub - $(head -n 1 "$work/help.txt")"
  [ "$name" = "$want" ] || fail "$page: NAME line '$name', expected '$want'"
done
grep -F -q -- '\-\-traj' "$stage/share/man/man1/ground-tx.1" || fail "ground-tx.1 lacks --traj"

# Every config file comes from the install.
out=$("$g" config)
echo "$out"
echo "$out" | grep -q "^install prefix *$stage/share/ground/robot.json$" || fail "robot.json not from the install"
echo "$out" | grep -q "^install prefix *$stage/share/ground/gains.json$" || fail "gains.json not from the install"

# The emulated circle and the gains check run from here.
"$g" tx --traj circle --emulate --log circle.glog > tx.out 2> tx.err || { cat tx.err; fail "tx exited $?"; }
grep -q "completed" tx.out || { cat tx.out; fail "tx did not complete"; }
[ -s circle.glog ] || fail "no run log"
"$g" replay circle.glog > replay.out || fail "replay exited $?"
"$g" gains > gains.out || { cat gains.out; fail "gains exited $?"; }
grep -q "^gains: $stage/share/ground/gains.json$" gains.out || fail "gains not from the install"
grep -q "^result: all checks pass$" gains.out || fail "gains checks"
echo "installed ground runs from $work"
