#!/usr/bin/env bash
# Benchmark: native Stokes solver against OpenFOAM's voxel route (blockMesh + subsetMesh +
# simpleFoam, SIMPLEC + GAMG, stopped on flow-rate stagnation) on the same voxels, in one run.
# Prints one table: geometry, fluid cells, native time (median of $RUNS), OpenFOAM time (median
# of $FOAM_RUNS), ratio, both k and their difference.
# Usage: scripts/bench-flow.sh [sizes...]   (cells per SC cell; default "40"; 80 takes ~30 min
# for simpleFoam on this 2-core machine)
# GMSH=1 adds OpenFOAM's gmsh (tetrahedral) route on the same geometry: its time, k and its bias
# against the voxel route (k_gmsh / k_openfoam - 1).
set -euo pipefail
cd "$(dirname "$0")/.."
sizes=("${@:-40}")
runs="${RUNS:-3}"
foam_runs="${FOAM_RUNS:-1}"
cargo build --release --quiet
bin="$PWD/target/release/poretrap"
work=$(mktemp -d /tmp/poretrap-bench-flow.XXXXXX)
berea="${PORETRAP_SHARED_DATA:-$PWD/../shared/data}/berea/berea_200_crop.raw.gz"

median() { sort -g | awk '{a[NR]=$1} END {print a[int((NR+1)/2)]}'; }
field() { python3 -c "import json,sys; r=json.load(open(sys.argv[1])); print(eval(sys.argv[2]))" "$@"; }

# scene NAME IMAGE-SECTION SIDES
run_scene() {
  local name=$1 image=$2 sides=$3
  local dir="$work/$name"   # OpenFOAM refuses paths with spaces or special characters
  mkdir -p "$dir"
  for solver in native openfoam; do
    printf 'version: 1\nname: %s\nimage: %s\nflow:\n  solver: %s\n  sides: %s\n' \
      "$name" "$image" "$solver" "$sides" > "$dir/$solver.yaml"
  done
  printf 'version: 1\nname: %s\nimage: %s\nflow:\n  solver: openfoam\n  mesh: gmsh\n  sides: %s\n' \
    "$name" "$image" "$sides" > "$dir/gmsh.yaml"
  local t_native=() t_foam=()
  for i in $(seq "$runs"); do
    local s=$(date +%s.%N)
    "$bin" run "$dir/native.yaml" --out "$dir/native-$i" -q > /dev/null
    t_native+=("$(python3 -c "import sys,time; print(time.time() - float(sys.argv[1]))" "$s")")
  done
  for i in $(seq "$foam_runs"); do
    local s=$(date +%s.%N)
    "$bin" run "$dir/openfoam.yaml" --out "$dir/openfoam-$i" -q > /dev/null
    t_foam+=("$(python3 -c "import sys,time; print(time.time() - float(sys.argv[1]))" "$s")")
  done
  local tn tf kn kf cells gmsh_cols=""
  tn=$(printf '%s\n' "${t_native[@]}" | median)
  tf=$(printf '%s\n' "${t_foam[@]}" | median)
  kn=$(field "$dir/native-1/results.json" "r['permeability']['k_m2']")
  kf=$(field "$dir/openfoam-1/results.json" "r['permeability']['k_m2']")
  cells=$(field "$dir/native-1/results.json" "r['flow'][0]['fluid_voxels']")
  if [ "${GMSH:-0}" = 1 ]; then
    local s=$(date +%s.%N) tg kg tets
    "$bin" run "$dir/gmsh.yaml" --out "$dir/gmsh-1" -q > /dev/null
    tg=$(python3 -c "import sys,time; print(time.time() - float(sys.argv[1]))" "$s")
    kg=$(field "$dir/gmsh-1/results.json" "r['permeability']['k_m2']")
    tets=$(field "$dir/gmsh-1/results.json" "r['flow'][0]['mesh']['check_mesh']['cells']")
    gmsh_cols=$(python3 -c "import sys; t,tg,kg,kf=sys.argv[1:]; tg,kg,kf=map(float,(tg,kg,kf)); print(f' {t:>9} {tg:10.2f} {kg:13.6e} {100*(kg/kf-1):+8.3f}%')" "$tets" "$tg" "$kg" "$kf")
  fi
  python3 -c "import sys; n,c,tn,tf,kn,kf=sys.argv[1:]; tn,tf,kn,kf=map(float,(tn,tf,kn,kf)); print(f'{n:<26} {c:>9} {tn:10.3f} {tf:12.2f} {tf/tn:8.1f} {kn:13.6e} {kf:13.6e} {100*(kn/kf-1):+8.3f}%', end='')" \
    "$name" "$cells" "$tn" "$tf" "$kn" "$kf"
  echo "$gmsh_cols"
}

printf '%-26s %9s %10s %12s %8s %13s %13s %9s' geometry cells native_s openfoam_s ratio \
  k_native_m2 k_openfoam_m2 diff
if [ "${GMSH:-0}" = 1 ]; then
  printf ' %9s %10s %13s %9s' tets gmsh_s k_gmsh_m2 gmsh_bias
fi
echo
for n in "${sizes[@]}"; do
  for c in 0.216 0.125; do
    "$bin" generate sc-array --solid-fraction "$c" --cell-voxels "$n" --voxel-size "10 um" \
      --out "$work/sc_${c}_$n.mhd" > /dev/null
    run_scene "sc_c${c}_${n}cube" "{ path: $work/sc_${c}_$n.mhd }" symmetry
  done
done
if [ -f "$berea" ]; then
  run_scene "berea_crop_40cube_at80" \
    "{ path: $berea, dims: [200, 200, 200], voxel_size: 5.345 um, crop: { origin: [80, 80, 80], size: [40, 40, 40] } }" wall
else
  echo "skipping Berea: $berea not found"
fi
echo "machine: $(nproc) cores, load $(cut -d' ' -f1-3 /proc/loadavg); $(date -u +%F)"
rm -rf "$work"
