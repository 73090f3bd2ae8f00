#!/usr/bin/env bash
# Benchmark: `poretrap inspect` of the 400³ Berea stack (64 M voxels) including the distance
# transform and the percolation diameters of all three axes. Prints the median wall time of
# $RUNS runs, their range and the peak resident memory, as a Markdown table. Goal (issue 2): under 10 s and 2 GB on 2 cores.
set -euo pipefail
cd "$(dirname "$0")/.."
data="${PORETRAP_SHARED_DATA:-../shared/data}/berea/berea_400_tif.zip"
[ -f "$data" ] || { echo "skipping: $data not found"; exit 0; }
runs="${RUNS:-5}"
cargo build --release --quiet
times=()
peak=0
for _ in $(seq "$runs"); do
  /usr/bin/time -f '%e %M' -o /tmp/poretrap-bench.$$ \
    "${CARGO_TARGET_DIR:-target}/release/poretrap" inspect "$data" --voxel-size "5.345 um" --json --quiet > /dev/null
  read -r secs kb < /tmp/poretrap-bench.$$
  times+=("$secs")
  [ "$kb" -gt "$peak" ] && peak=$kb
done
rm -f /tmp/poretrap-bench.$$
median=$(printf '%s\n' "${times[@]}" | sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}')
lo=$(printf '%s\n' "${times[@]}" | sort -g | head -1)
hi=$(printf '%s\n' "${times[@]}" | sort -g | tail -1)
load=$(cut -d' ' -f1-3 /proc/loadavg)
# One Markdown table (scripts/bench-all.sh puts it into BENCHMARKS.md as it is).
echo "| median of ${runs} | range | peak RSS | load at the end |"
echo "|---|---|---|---|"
echo "| ${median} s | ${lo}–${hi} s | $((peak / 1024)) MiB | ${load} |"
