#!/usr/bin/env bash
# Which kernel and h/dx give a linearly stable 3D cubic lattice? For each kernel and hfact:
# the largest growth rate Im omega (units c_s/dx) of the lattice theory (★) over k dx in
# (0, pi] along x (8 points), B0 along k (angle 0) and across it (angle pi/2), xi = 0.5,
# in hydrodynamics (beta = 1e8) and at beta = 0.1. 0 means every mode scanned is stable.
# (docs/dispersion.md, "3D lattices".)
#
#   tools/scan_3d_stability.sh [BUILD_DIR]
set -euo pipefail
spmode="${1:-build}/spmode"
[[ -x "$spmode" ]] || { echo "scan_3d_stability: no $spmode (build first)" >&2; exit 1; }
max_growth() {  # kernel hfact beta -> max Im omega over both angles
  local best=0 v
  for angle in 0 1.5707963267948966; do
    v=$("$spmode" dispersion --dim 3 --kernel "$1" --hfact "$2" --xi 0.5 --beta "$3" --angle "$angle" --nk 8 |
        awk -F, 'NR > 1 && $13 > m { m = $13 } END { printf "%.3f", m + 0 }')
    best=$(awk -v a="$best" -v b="$v" 'BEGIN { printf "%.3f", (b > a ? b : a) }')
  done
  echo "$best"
}
echo "| kernel | h/dx | max Im omega, hydro | max Im omega, beta = 0.1 |"
echo "|---|---|---:|---:|"
for kernel in cubic quintic wendland2 wendland4; do
  for hfact in 1.0 1.2 1.4 1.6 2.0; do
    echo "| $kernel | $hfact | $(max_growth "$kernel" "$hfact" 1e8) | $(max_growth "$kernel" "$hfact" 0.1) |"
  done
done
