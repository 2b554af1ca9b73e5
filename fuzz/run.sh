#!/usr/bin/env bash
# Runs the libFuzzer targets of a fuzz build for a bounded time each, in parallel (one core each),
# on the seed corpora of fuzz/corpus/, and prints how many inputs each executed without a crash.
#   usage: fuzz/run.sh BUILD_DIR SECONDS
# New interesting inputs go to BUILD_DIR/fuzz-work/NAME/corpus (the repo's corpus is only read);
# a crashing input is saved as BUILD_DIR/fuzz-work/NAME/crash-* and the script exits with 1.
set -euo pipefail
cd "$(dirname "$0")/.."
build=${1:?usage: fuzz/run.sh BUILD_DIR SECONDS}
seconds=${2:-20}
names=(scenario csv)

pids=()
for name in "${names[@]}"; do
  work="$build/fuzz-work/$name"
  mkdir -p "$work/corpus"
  # -timeout: an input taking over 10 s counts as a hang; -rss_limit_mb: over 2 GiB as a leak/blow-up.
  "$build/bin/maglev_fuzz_$name" -seed=1 -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -max_len=8192 -dict="fuzz/$name.dict" -artifact_prefix="$work/" -print_final_stats=1 \
    "$work/corpus" "fuzz/corpus/$name" >"$work/log.txt" 2>&1 &
  pids+=($!)
done

status=0
total=0
for i in "${!names[@]}"; do
  name=${names[$i]}
  log="$build/fuzz-work/$name/log.txt"
  if wait "${pids[$i]}"; then
    runs=$(sed -n 's/^stat::number_of_executed_units: *\([0-9]*\).*/\1/p' "$log" | tail -1)
    seeds=$(ls "fuzz/corpus/$name" | wc -l)
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo '?')
    echo "fuzz: $name: ${runs:-?} executions in $seconds s without a crash ($seeds seeds, coverage $cov edges)"
    total=$((total + ${runs:-0}))
  else
    echo "fuzz: $name: FAILED (crash, leak, hang or property violation); log: $log" >&2
    tail -n 60 "$log" >&2
    status=1
  fi
done
if ((status == 0)); then echo "fuzz: $total executions in total, no crash"; fi
exit $status
