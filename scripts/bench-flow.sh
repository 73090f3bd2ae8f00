#!/usr/bin/env bash
# Benchmark: native Stokes solver against OpenFOAM's voxel route (blockMesh + subsetMesh +
# simpleFoam, SIMPLEC + GAMG, stopped on flow-rate stagnation) on the same voxels, in one run.
# Prints one table: geometry, fluid cells, whole-run wall time native (median of $RUNS) and
# OpenFOAM (median of $FOAM_RUNS) and their ratio; then the time each solver needed to get its k
# within 0.5 % of its own converged value (from tables/flow_convergence_<axis>.csv: the first
# iteration after which the flow rate stays within 0.5 % of the last one; native counted from the
# start of its setup, OpenFOAM from the start of blockMesh) and that ratio; both k and their
# difference.
# Usage: [SC_FRACTIONS="0.216 0.125"] [BEREA_SIZES="40"] [REFINE="1 2"] scripts/bench-flow.sh [sizes...]
#   sizes: voxels per simple-cubic cell side (default 40; one SC c = 0.216 cell at 80 takes ~30 min
#   of simpleFoam on this 2-core machine); BEREA_SIZES: sides of centred sub-volumes of the
#   Berea 200³ crop (40 is centred at 80, as in earlier tables).
# GMSH=1 adds OpenFOAM's gmsh (tetrahedral) route on the same geometry: its mesh cells, the
# script that meshed (pore.geo, or pore_keep_surface.geo when gmsh could not reparametrise the
# surface), wall time, k and its bias against the voxel route (k_gmsh / k_openfoam - 1).
# REFINE="1 2" runs every scene at each flow.refine (each voxel split into r³ flow cells for both
# solvers, the voxel geometry kept; default 1): cells is then the fluid cells of the split grid.
# The gmsh route meshes the surface, not the voxels, so GMSH=1 runs it at refine 1 only.
set -euo pipefail
cd "$(dirname "$0")/.."
sizes=("${@:-40}")
runs="${RUNS:-3}"
foam_runs="${FOAM_RUNS:-1}"
cargo build --release --quiet
work=$(mktemp -d /tmp/poretrap-bench-flow.XXXXXX)
# A private copy, so a rebuild during a long benchmark cannot swap the binary under it.
cp "${CARGO_TARGET_DIR:-target}/release/poretrap" "$work/poretrap"
bin="$work/poretrap"
berea="${PORETRAP_SHARED_DATA:-$PWD/../shared/data}/berea/berea_200_crop.raw.gz"

median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
field() { python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }
# Seconds until the flow rate stays within 0.5 % of its final value, from a convergence table.
time_to_half_percent() {
  python3 - "$1" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
q = [float(r["flow_rate_m3_s"]) for r in rows]
t = [float(r["elapsed_s"]) for r in rows]
first = len(q) - 1
while first > 0 and abs(q[first - 1] / q[-1] - 1) <= 0.005:
    first -= 1
print(t[first])
PY
}

# scene NAME IMAGE-SECTION SIDES
run_scene() {
  local name=$1 image=$2 sides=$3 refine=${4:-1}
  local dir="$work/$name"   # OpenFOAM refuses paths with spaces or special characters
  mkdir -p "$dir"
  for solver in native openfoam; do
    printf 'version: 1\nname: %s\nimage: %s\nflow:\n  solver: %s\n  sides: %s\n  refine: %s\n' \
      "$name" "$image" "$solver" "$sides" "$refine" > "$dir/$solver.yaml"
  done
  printf 'version: 1\nname: %s\nimage: %s\nflow:\n  solver: openfoam\n  mesh: gmsh\n  sides: %s\n' \
    "$name" "$image" "$sides" > "$dir/gmsh.yaml"
  local t_native=() t_foam=() h_native=() h_foam=()
  for i in $(seq "$runs"); do
    local s=$(date +%s.%N)
    "$bin" run "$dir/native.yaml" --out "$dir/native-$i" -q > /dev/null
    t_native+=("$(python3 -c "import sys,time; print(time.time() - float(sys.argv[1]))" "$s")")
    h_native+=("$(time_to_half_percent "$dir/native-$i/tables/flow_convergence_x.csv")")
  done
  for i in $(seq "$foam_runs"); do
    local s=$(date +%s.%N)
    "$bin" run "$dir/openfoam.yaml" --out "$dir/openfoam-$i" -q > /dev/null
    t_foam+=("$(python3 -c "import sys,time; print(time.time() - float(sys.argv[1]))" "$s")")
    h_foam+=("$(time_to_half_percent "$dir/openfoam-$i/tables/flow_convergence_x.csv")")
  done
  local tn tf hn hf kn kf cells gmsh_cols=""
  tn=$(printf '%s\n' "${t_native[@]}" | median)
  tf=$(printf '%s\n' "${t_foam[@]}" | median)
  hn=$(printf '%s\n' "${h_native[@]}" | median)
  hf=$(printf '%s\n' "${h_foam[@]}" | median)
  kn=$(field "$dir/native-1/results.json" "r['permeability']['k_m2']")
  kf=$(field "$dir/openfoam-1/results.json" "r['permeability']['k_m2']")
  cells=$(field "$dir/native-1/results.json" "r['flow'][0]['fluid_voxels']")
  if [ "${GMSH:-0}" = 1 ] && [ "$refine" = 1 ]; then
    local s=$(date +%s.%N) tg kg tets
    "$bin" run "$dir/gmsh.yaml" --out "$dir/gmsh-1" -q > /dev/null
    tg=$(python3 -c "import sys,time; print(time.time() - float(sys.argv[1]))" "$s")
    kg=$(field "$dir/gmsh-1/results.json" "r['permeability']['k_m2']")
    tets=$(field "$dir/gmsh-1/results.json" "r['flow'][0]['mesh']['check_mesh']['cells']")
    script=$(field "$dir/gmsh-1/results.json" "r['flow'][0]['mesh']['gmsh_script']")
    gmsh_cols=$(python3 -c "import sys; t,s,tg,kg,kf=sys.argv[1:]; tg,kg,kf=map(float,(tg,kg,kf)); print(f' {t:>9} {s:>22} {tg:10.2f} {kg:13.6e} {100*(kg/kf-1):+8.3f}%')" "$tets" "$script" "$tg" "$kg" "$kf")
  fi
  python3 -c "import sys; n,c,tn,tf,hn,hf,kn,kf=sys.argv[1:]; tn,tf,hn,hf,kn,kf=map(float,(tn,tf,hn,hf,kn,kf)); print(f'{n:<26} {c:>9} {tn:9.3f} {tf:9.2f} {tf/tn:7.1f} {hn:9.3f} {hf:9.2f} {hf/hn:7.1f} {kn:12.5e} {kf:12.5e} {100*(kn/kf-1):+7.2f}%', end='')" \
    "$name" "$cells" "$tn" "$tf" "$hn" "$hf" "$kn" "$kf"
  echo "$gmsh_cols"
}

printf '%-26s %9s %9s %9s %7s %9s %9s %7s %12s %12s %8s' geometry cells run_nat_s run_of_s \
  ratio k05_nat_s k05_of_s ratio k_native_m2 k_openfoam_m2 diff
if [ "${GMSH:-0}" = 1 ]; then
  printf ' %9s %22s %10s %13s %9s' tets gmsh_script gmsh_s k_gmsh_m2 gmsh_bias
fi
echo
for n in "${sizes[@]}"; do
  for c in ${SC_FRACTIONS-0.216 0.125}; do
    "$bin" generate sc-array --solid-fraction "$c" --cell-voxels "$n" --voxel-size "10 um" \
      --out "$work/sc_${c}_$n.mhd" > /dev/null
    for r in ${REFINE:-1}; do
      run_scene "sc_c${c}_${n}cube_r$r" "{ path: $work/sc_${c}_$n.mhd }" symmetry "$r"
    done
  done
done
if [ -f "$berea" ]; then
  for n in ${BEREA_SIZES-40}; do
    o=$(( (200 - n) / 2 ))   # centred sub-volume of the 200³ crop
    for r in ${REFINE:-1}; do
      run_scene "berea_crop_${n}cube_at${o}_r$r" \
        "{ path: $berea, dims: [200, 200, 200], voxel_size: 5.345 um, crop: { origin: [$o, $o, $o], size: [$n, $n, $n] } }" wall "$r"
    done
  done
else
  echo "skipping Berea: $berea not found"
fi
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); $(date -u +%F)"
rm -rf "$work"
