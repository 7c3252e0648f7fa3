#!/usr/bin/env python3
"""Plateau values of shock-tube particle profiles in windows clear of the waves.

docs/gspm.md §7. The plateaus are those of the grid reference (build/reference_shocktube
--out REF.csv): runs of cells where rho, B_y or P stays within --tol (relative) of the
run's first cell, at least --min-length long. Each is shrunk at both ends by --k smoothing
lengths h = hfact m/rho of the particles (m/rho: their mean spacing in the window), so that
the window excludes the particles inside the waves' SPH transition; the median of the
particles in what is left is compared with the reference value.

    tools/plateau_windows.py --ref REF.csv [--k 3] [--hfact 1.2] LABEL=PROFILE.csv ...

PROFILE.csv: bench/gspm_shocktube --profile (columns x, rho, vx, vy, bx, by, p). Prints,
per plateau and profile, the window, the particles in it, the median's error in %, and
the range of B_x over all particles of the profile.
"""
import argparse
import os
import sys

import numpy as np


def plateaus(x, q, tol, min_length):
    out, start = [], 0
    for i in range(1, len(x) + 1):
        if i < len(x) and abs(q[i] - q[start]) <= tol * abs(q[start]):
            continue
        if x[i - 1] - x[start] >= min_length:
            out.append((x[start], x[i - 1], q[(start + i - 1) // 2]))
        start = i
    return out


def window(px, x0, x1, k, hfact):
    """The plateau [x0, x1] less k h at each end, h = hfact (mean particle spacing in it)."""
    inside = np.sort(px[(px > x0) & (px < x1)])
    if len(inside) < 2:
        return None
    h = hfact * (inside[-1] - inside[0]) / (len(inside) - 1)
    return x0 + k * h, x1 - k * h


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--ref", required=True)
    ap.add_argument("--k", type=float, default=3.0, help="smoothing lengths cut at each end")
    ap.add_argument("--hfact", type=float, default=1.2)
    ap.add_argument("--tol", type=float, default=1e-4)
    ap.add_argument("--min-length", type=float, default=0.02)
    ap.add_argument("profiles", nargs="+", metavar="LABEL=FILE")
    a = ap.parse_args()
    if not os.path.isfile(a.ref):
        sys.exit(f"plateau_windows.py: reference '{a.ref}' does not exist")
    ref = np.genfromtxt(a.ref, delimiter=",", names=True, skip_header=1)  # line 1: the grid comment
    runs = []
    for item in a.profiles:
        if "=" not in item:
            sys.exit(f"plateau_windows.py: '{item}' is not LABEL=FILE")
        label, path = item.split("=", 1)
        if not os.path.isfile(path):
            sys.exit(f"plateau_windows.py: profile '{path}' (label '{label}') does not exist")
        d = np.genfromtxt(path, delimiter=",", names=True)
        runs.append((label, d))
        print(f"{label}: B_x in [{d['bx'].min():.4f}, {d['bx'].max():.4f}]")
    for name, col in (("rho", "rho"), ("B_y", "by"), ("P", "p")):
        for x0, x1, value in plateaus(ref["x"], ref[col], a.tol, a.min_length):
            print(f"plateau {name} [{x0:+.3f}, {x1:+.3f}] ref {value:.4f}")
            for label, d in runs:
                w = window(d["x"], x0, x1, a.k, a.hfact)
                sel = d[col][(d["x"] > w[0]) & (d["x"] < w[1])] if w is not None and w[1] > w[0] else []
                if len(sel) == 0:
                    print(f"  {label:24s} no particle {a.k:g} h clear of both waves")
                    continue
                err = 100.0 * (np.median(sel) / value - 1.0)
                print(f"  {label:24s} [{w[0]:+.3f}, {w[1]:+.3f}] {len(sel):4d} particles  median {np.median(sel):.4f}"
                      f" ({err:+.2f} %)  range {100 * (sel.min() / value - 1):+.2f} .. {100 * (sel.max() / value - 1):+.2f} %")


if __name__ == "__main__":
    main()
