#!/usr/bin/env bash
# Peak memory per particle of a 3D MHD run (the 3D pulse of the performance anchor,
# cases/pulse3d_close_packed.toml: isothermal, beta = 0.1, xi = 0.5, M4 h = 1.2 dx,
# close-packed lattice) for each integrator, as the
# slope of the whole process's peak RSS between two lattice sizes: the slope removes the
# fixed cost (binary, HDF5, SUNDIALS, C++ runtime) that a single RSS / N would charge to
# the particles. Each run is short (t_end = 0.01) with one output, with and without the
# snapshot writes (a snapshot holds a copy of the particle fields while it is written).
# CVODE runs longer (t_end = 0.1 x 34 / n): its Adams history vectors are touched only as
# the order rises over the first steps (at t_end = 0.01 its slope reads ~80 B lower).
# The pulse builds its neighbour lists once, at the first output; the last row rebuilds
# them during the integration (random velocities of amplitude c_s, t_end = 0.03 x 34 / n,
# so that both sizes move by the same fraction of dx), where the integrator's vectors and
# the run's last-good copy of the state are alive during the builds. Its disordered
# lattice lists ~74 neighbours per particle instead of 68.
#
#   tools/memory_per_particle.sh [BUILD_DIR] [N_SMALL] [N_LARGE]     (defaults: build 34 68)
#
# Prints a markdown table: integrator, snapshots, particles, peak RSS (KiB) at each size,
# and the slope in bytes per particle.
set -euo pipefail
build=${1:-build}
n_small=${2:-34}
n_large=${3:-68}
spmode="$build/spmode"
[[ -x "$spmode" ]] || { echo "memory_per_particle: no $spmode (build first)" >&2; exit 1; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT

# One run; prints "particles rss_kib".
measure() {
  local n=$1 snapshots=$2 t_end=$3
  shift 3
  local log="$tmp/log"
  /usr/bin/time -f "maxrss_kB %M" "$spmode" run cases/pulse3d_close_packed.toml --quiet --no-progress \
    --out "$tmp/out" --set scene.n="$n" --set scene.t_end="$t_end" --set output.count=1 \
    --set output.snapshots="$snapshots" --overwrite "$@" > "$log" 2>&1 || { cat "$log" >&2; exit 1; }
  local particles rss
  particles=$(sed -n 's/.*stats: particles=\([0-9]*\).*/\1/p' "$log")
  rss=$(sed -n 's/^maxrss_kB \([0-9]*\)$/\1/p' "$log")
  echo "$particles $rss"
}

echo "| integrator | snapshots | N small | RSS small KiB | N large | RSS large KiB | bytes / particle (slope) |"
echo "|---|---|---:|---:|---:|---:|---:|"
while IFS='|' read -r name t_end args; do
  for snapshots in false true; do
    # t_end scaled by n_small / n (a fixed t_end for the pulse rows, where it does not matter)
    ts=$(awk -v t="$t_end" 'BEGIN { printf "%.6g", t }')
    tl=$(awk -v t="$t_end" -v a="$n_small" -v b="$n_large" 'BEGIN { printf "%.6g", t * a / b }')
    # shellcheck disable=SC2086
    read -r ns rs < <(measure "$n_small" "$snapshots" "$ts" $args)
    # shellcheck disable=SC2086
    read -r nl rl < <(measure "$n_large" "$snapshots" "$tl" $args)
    slope=$(( (rl - rs) * 1024 / (nl - ns) ))
    echo "| $name | $snapshots | $ns | $rs | $nl | $rl | $slope |"
  done
done <<'EOF'
erk dormand_prince|0.01|--set integrator.method="erk" --set integrator.table="dormand_prince"
erk bogacki_shampine|0.01|--set integrator.method="erk" --set integrator.table="bogacki_shampine"
cvode adams|0.1|--set integrator.method="cvode"
leapfrog|0.01|--set integrator.method="leapfrog"
leapfrog, lists rebuilt in the run|0.03|--set integrator.method="leapfrog" --set scene.ic="noise" --set scene.noise.amplitude=1.0
EOF
