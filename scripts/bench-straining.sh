#!/usr/bin/env bash
# Straining on the Berea 200³ crop: retained fraction against d_p / percolation diameter.
# For each ratio, particles of that diameter (about $N of them: the concentration is set so that
# one pore volume carries N particles) are injected into the clean-bed Stokes flow along x for
# one pore volume. Gravity is off and the flow is never re-solved (flow_update 0.99), so what is
# measured is the geometric capture of the clean bed. Prints one table: ratio, d_p, injected,
# exited, retained, in flight, retained fraction of the settled particles with its counting
# (binomial) standard error, mechanism split, wall time.
# Usage: [N=200] [RATIOS="0.25 0.5 0.75 1 1.25"] scripts/bench-straining.sh
set -euo pipefail
cd "$(dirname "$0")/.."
n="${N:-200}"
ratios="${RATIOS:-0.25 0.5 0.75 1 1.25}"
cargo build --release --quiet
work=$(mktemp -d /tmp/poretrap-bench-straining.XXXXXX)
cp "${CARGO_TARGET_DIR:-target}/release/poretrap" "$work/poretrap"
berea="${PORETRAP_SHARED_DATA:-$PWD/../shared/data}/berea/berea_200_crop.raw.gz"
# Percolation diameter along x and connected pore volume of the crop, from poretrap inspect.
read -r d_perc_um pore_volume_m3 < <("$work/poretrap" inspect "$berea" --dims 200,200,200 \
  --voxel-size "5.345 um" --pore-label 0 --json | python3 -c "import json, sys
r = json.load(sys.stdin)
print(1e6 * r['percolation_diameter_m']['x'],
      r['connected_porosity_by_axis']['x'] * (200 * r['voxel_size_m']) ** 3)")
echo "percolation diameter along x: $d_perc_um um; connected pore volume $pore_volume_m3 m3"
printf '%-6s %8s %8s %7s %8s %9s %8s %14s %9s %9s %11s %8s\n' ratio d_um injected exited retained \
  in_flight fraction "± (1 s.e.)" straining bridging deposition wall_s
for r in $ratios; do
  d=$(python3 -c "print(round($r * $d_perc_um, 2))")
  c=$(python3 -c "import math; print(f'{100 * $n * math.pi / 6 * ($d * 1e-6) ** 3 / $pore_volume_m3:.6g}')")
  cat > "$work/m_$r.yaml" <<YAML
version: 1
name: berea-straining-$r
seed: 11
image: { path: $berea, dims: [200, 200, 200], voxel_size: 5.345 um, pore_label: 0 }
flow: { axis: x, pressure_drop: 1 Pa }
particles: { diameter: $d um, density: 2650 kg/m3, concentration: $c %, gravity: false }
coupling: { darcy_velocity: 0.1 mm/s, pore_volumes: 1, flow_update: 0.99 }
YAML
  s=$(date +%s.%N)
  "$work/poretrap" run "$work/m_$r.yaml" --out "$work/run_$r" -q > /dev/null
  t=$(python3 -c "import sys,time; print(time.time() - float(sys.argv[1]))" "$s")
  python3 - "$work/run_$r/results.json" "$r" "$d" "$t" <<'PY'
import json, math, sys
f = json.load(open(sys.argv[1]))["filtration"]
r, d, t = sys.argv[2], float(sys.argv[3]), float(sys.argv[4])
settled = f["exited"] + f["retained"]
p = f["retained"] / settled if settled else float("nan")
se = math.sqrt(p * (1 - p) / settled) if settled else float("nan")
m = f["mechanisms"]
print(f"{r:<6} {d:8.2f} {f['injected']:8d} {f['exited']:7d} {f['retained']:8d} {f['in_flight']:9d}"
      f" {p:8.3f} {se:14.3f} {m['straining']:9d} {m['bridging']:9d} {m['deposition']:11d} {t:8.1f}")
PY
done
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); $(date -u +%F)"
rm -rf "$work"
