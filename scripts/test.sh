#!/usr/bin/env bash
# The test command (README): installs what the tests need when it is missing, then runs them.
# Run from anywhere; CI calls it through .ci/run on a fresh Debian 12 machine as root.
set -euo pipefail
cd "$(dirname "$0")/.."

log() { printf '[test.sh] %s\n' "$*"; }

# --- System packages the tests use. Installed only when missing (Debian 12, root). -----------
# Each entry: a command that must exist, and the Debian package that provides it.
need=()
want() { command -v "$1" >/dev/null 2>&1 || need+=("$2"); }
want_file() { [ -e "$1" ] || need+=("$2"); }
want cc gcc
want_file /usr/share/fonts/truetype/dejavu/DejaVuSans.ttf fonts-dejavu-core   # plot labels
want simpleFoam openfoam       # external flow path (../shared/SOLVERS.md)
want mpirun openmpi-bin        # decomposed OpenFOAM runs
want gmsh gmsh                 # gmsh (tetrahedral) mesh route of OpenFOAM
want liggghts liggghts         # external particle path (../shared/SOLVERS.md)
want_file /usr/include/liggghts/library.h libliggghts-dev   # libliggghts.so.3 for the worker
# A real scheduler for tests/slurm.rs (scripts/slurm-local.sh): Debian 12 splits slurm-wlm into
# these; munge authenticates the daemons.
want munged munge
want slurmctld slurmctld
want slurmd slurmd
want sbatch slurm-client
if [ ${#need[@]} -gt 0 ]; then
  if [ "$(id -u)" = 0 ] && command -v apt-get >/dev/null; then
    log "installing: ${need[*]}"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need[@]}"
  else
    log "missing ${need[*]} and cannot install them (not root or no apt-get); some tests will skip"
  fi
fi

# --- Rust checks and tests. ----------------------------------------------------------------
log "cargo fmt --check"
cargo fmt --all -- --check
log "cargo clippy"
cargo clippy --all-targets --quiet -- -D warnings
log "cargo test"
# Examples are benchmarks: built by clippy above, not run here.
out=$(mktemp)
set +e
cargo test --no-fail-fast --lib --bins --tests 2>&1 | tee "$out"
status=${PIPESTATUS[0]}
set -e
# One closing line for the whole suite, summed over every test binary.
awk '/^test result:/ { p += $4; f += $6; i += $8 }
     END { printf "total: %d passed, %d failed, %d skipped\n", p, f, i }' "$out"
rm -f "$out"
exit "$status"
