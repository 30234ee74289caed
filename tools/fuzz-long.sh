#!/usr/bin/env bash
# The long fuzzing run (README "How solar is tested"): every target of tests/fuzz for RUNS
# executions (default 10^6) from its seed corpus, growing a corpus of its own in
# build/fuzz/fuzz-long/TARGET; prints executions, seconds, corpus size and any finding (an
# input that failed lands in build/fuzz/fuzz-long/TARGET-crash-*: add it to
# tests/fuzz/regressions/TARGET/ with the fix). Usage: tools/fuzz-long.sh [RUNS] [TARGET...]
set -euo pipefail
cd "$(dirname "$0")/.."
runs=${1:-1000000}
shift || true
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_can fuzz_model fuzz_drive_log fuzz_car_config
                                     fuzz_scenario fuzz_channel_lines fuzz_v4l2_frame)
tools/setup-deps.sh
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
out=build/fuzz/fuzz-long
mkdir -p "$out"
status=0
printf '%-20s %12s %9s %8s  %s\n' target executions seconds corpus finding
for t in "${targets[@]}"; do
  mkdir -p "$out/$t"
  dict=()
  [ -f "tests/fuzz/dict/$t.dict" ] && dict=(-dict="tests/fuzz/dict/$t.dict")
  case $t in  # as in tests/fuzz/CMakeLists.txt
    fuzz_can | fuzz_channel_lines) max_len=4096 ;;
    fuzz_model | fuzz_car_config | fuzz_scenario) max_len=8192 ;;
    fuzz_drive_log) max_len=16384 ;;
    *) max_len=65536 ;;
  esac
  start=$(date +%s)
  # An input running over 60 s is a finding (a hang); do not pause a run (kill -STOP): the
  # time would count against the input it was in.
  if build/fuzz/bin/"$t" -seed=7 -runs="$runs" -max_len=$max_len -timeout=60 -rss_limit_mb=2048 \
       -print_final_stats=1 -artifact_prefix="$out/$t-" "${dict[@]}" "$out/$t" \
       "tests/fuzz/corpus/$t" >"$out/$t.log" 2>&1; then
    finding=none
  else
    finding="see $out/$t.log"
    status=1
  fi
  executed=$(sed -n 's/^stat::number_of_executed_units: *//p' "$out/$t.log" | tail -1)
  printf '%-20s %12s %9s %8s  %s\n' "$t" "${executed:-?}" "$(($(date +%s) - start))" \
    "$(ls "$out/$t" | wc -l)" "$finding"
done
exit $status
