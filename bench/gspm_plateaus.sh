#!/usr/bin/env bash
# The adiabatic shock tubes' plateaus in windows clear of the waves (docs/gspm.md §7):
# for Brio-Wu, RJ2a and RJ1a, GSPM with the default induction (1D adiabatic:
# split_conjugate) and with the published one (the former default) at scene.n = 400, 800,
# 1600 (or the list given), and SPM at 800, tools/plateau_windows.py against the 3200-cell
# grid reference: each reference plateau less K smoothing lengths at both ends (K = 2,
# the cubic kernel's support: no particle left in the window has a neighbour across the
# wave), the particles in what is left, their median's error, and the range of B_x.
#   bench/gspm_plateaus.sh [400,800,1600] [K]
# Needs build/gspm_shocktube and build/reference_shocktube (cmake --build build); one
# thread, about 7 minutes of CPU in all (RJ1a at n = 1600 the most).
set -euo pipefail
cd "$(dirname "$0")/.."
ns=${1:-400,800,1600}
k=${2:-2}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
export OMP_NUM_THREADS=1 OMP_WAIT_POLICY=passive
for c in briowu rj2a rj1a; do
  build/reference_shocktube --problem "$c" --cells 3200 --out "$out/ref_$c.csv" >/dev/null
  build/gspm_shocktube --case "$c" --n "$ns" --profile "$out/default_$c" | grep -v plateau
  build/gspm_shocktube --case "$c" --n "$ns" --induction published --profile "$out/published_$c" | grep -v plateau
  build/gspm_shocktube --case "$c" --n 800 --scheme spm --profile "$out/spm_$c" | grep -v plateau
  profiles=()
  for n in ${ns//,/ }; do
    for v in default published; do
      if [ -f "$out/${v}_${c}_n$n.csv" ]; then profiles+=("${v}_n$n=$out/${v}_${c}_n$n.csv"); fi
    done
  done
  profiles+=("spm_n800=$out/spm_${c}_n800.csv")
  echo "== $c (windows: plateau less $k h at each end)"
  /usr/bin/python3 tools/plateau_windows.py --ref "$out/ref_$c.csv" --k "$k" "${profiles[@]}"
done
