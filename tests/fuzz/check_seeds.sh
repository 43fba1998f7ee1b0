#!/bin/sh
# The fuzz_session seeds that replay a whole run must still complete one against today's
# session (its frames, timers and link plan): a seed that stalls in a phase leaves the fuzzer
# exploring only that phase's neighbourhood, silently. On failure: regenerate the corpus with
# tests/fuzz/make_seeds.py.
#   check_seeds.sh FUZZ_SESSION_BINARY CORPUS_DIR SEED...
set -u
bin=$1 dir=$2
shift 2
status=0
for seed in "$@"; do
  report=$(FUZZ_SESSION_REPORT=1 "$bin" "$dir/$seed" 2>&1 | grep -m1 '^fuzz_session:')
  case $report in
    *"outcome completed"*) echo "$seed: $report" ;;
    *) echo "$seed: does not complete a run: ${report:-no report}" \
         "(regenerate the seeds: tests/fuzz/make_seeds.py build/ground tests/fuzz/corpus)"
       status=1 ;;
  esac
done
exit $status
