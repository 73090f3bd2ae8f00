#!/usr/bin/env bash
# Benchmark: the hard-case suite (cases/hard/*/manifest.yaml, issue 8 item 3) at full size.
# Runs each manifest with `poretrap run` and prints one Markdown table: case, wall time,
# particles injected, retained (straining / bridging / deposition), exited, in flight, the
# largest mass-balance residual over the coupling intervals (injected − exited − retained −
# in flight; 0 = exact), the energy ratio (fastest particle / (fluid-speed bound + settling
# speed))² against its limit, the NaN check, and the outcome (ran to the end, or clogged with
# the time), all from results.json → filtration.checks.
# Usage: scripts/bench-hard.sh [case ...]   (default: every folder of cases/hard with a manifest)
#   OUT=DIR keeps the runs there (default: a temporary folder, removed at the end).
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release --quiet
work=$(mktemp -d /tmp/poretrap-bench-hard.XXXXXX)
trap 'rm -rf "$work"' EXIT
# A private copy, so a rebuild during the benchmark cannot swap the binary under it.
cp "${CARGO_TARGET_DIR:-target}/release/poretrap" "$work/poretrap"
out="${OUT:-$work/runs}"
mkdir -p "$out"
if [ $# -gt 0 ]; then
  cases=("$@")
else
  cases=()
  for m in cases/hard/*/manifest.yaml; do cases+=("$(basename "$(dirname "$m")")"); done
fi
echo "| case | wall | injected | retained (str. / bridg. / depos.) | exited | in flight | mass-balance residual | energy ratio (limit) | NaN | outcome |"
echo "|---|---|---|---|---|---|---|---|---|---|"
status=0
for c in "${cases[@]}"; do
  manifest="cases/hard/$c/manifest.yaml"
  [ -f "$manifest" ] || { echo "no manifest $manifest" >&2; exit 2; }
  start=$(date +%s.%N)
  if ! "$work/poretrap" run "$manifest" --out "$out/$c" --quiet > "$out/$c.log" 2>&1; then
    echo "| $c | | | | | | | | | FAILED: $(tail -1 "$out/$c.log") |"
    status=1
    continue
  fi
  end=$(date +%s.%N)
  wall=$(awk -v a="$start" -v b="$end" 'BEGIN {printf "%.1f s", b - a}')
  jq -r --arg c "$c" --arg wall "$wall" '.filtration as $f | $f.checks as $k |
    "| \($c) | \($wall) | \($f.injected) | \($f.retained) (\($f.mechanisms.straining) / \($f.mechanisms.bridging) / \($f.mechanisms.deposition)) | \($f.exited) | \($f.in_flight) | \($k.mass_balance_max_residual) | \($k.energy_ratio * 1000 | round / 1000) (\($k.energy_ratio_limit)) | \(if $k.non_finite then "NON-FINITE" else "none" end) | \($k.message) |"' \
    "$out/$c/results.json"
  if ! jq -e '.filtration.checks | (.non_finite | not) and .mass_balance_max_residual == 0 and .energy_bounded' \
      "$out/$c/results.json" > /dev/null; then
    status=1
  fi
done
exit $status
