#!/usr/bin/python3
"""Shock tube figure: the last snapshot of one or more runs against the grid reference CSV.

    /usr/bin/python3 tools/plot_shocktube.py --ref ref.csv --run GSPM=out/bw_gspm \
        --run SPM=out/bw_spm --title "Brio-Wu" --out docs/figures/shocktube_briowu.png

Panels: rho, v_x, v_y, B_y, p (p = (gamma - 1) rho u, or the snapshot's Pressure) on
x in [--xmin, --xmax] (default [-0.5, 0.5], the reference's domain). The L1 errors
(1/L) sum |q_a - q_ref(x_a)| dx_a, dx_a = m_a/rho_a, over the particles in the window are
printed for rho, v_x, B_y.
"""
import argparse
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import snapshots  # noqa: E402


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--ref", required=True)
    ap.add_argument("--run", action="append", default=[], help="LABEL=snapshot_dir")
    ap.add_argument("--title", default="")
    ap.add_argument("--out", required=True)
    ap.add_argument("--xmin", type=float, default=-0.5)
    ap.add_argument("--xmax", type=float, default=0.5)
    a = ap.parse_args()
    with open(a.ref) as f:  # a '#' comment line, then the header x,rho,vx,vy,vz,by,bz,p
        lines = [line for line in f if not line.startswith("#")]
    ref = np.genfromtxt(lines, delimiter=",", names=True)
    names = [("rho", "Density", None), ("vx", "Velocities", 0), ("vy", "Velocities", 1),
             ("by", "MagneticField", 1), ("p", "Pressure", None)]
    fig, axes = plt.subplots(1, len(names), figsize=(4 * len(names), 3.4))
    for ax, (key, _, _) in zip(axes, names):
        ax.plot(ref["x"], ref[key], "k-", lw=1.2, label="grid HLLD")
        ax.set_title(key)
        ax.set_xlim(a.xmin, a.xmax)
    for spec, colour in zip(a.run, ["tab:red", "tab:blue", "tab:green", "tab:orange"]):
        label, directory = spec.split("=", 1)
        snap = snapshots.read(snapshots.snapshot_files(directory)[-1])
        x = snap["Coordinates"][:, 0] if snap["Coordinates"].ndim > 1 else snap["Coordinates"]
        inside = (x >= a.xmin) & (x <= a.xmax)
        dx = snap["Masses"] / snap["Density"]
        errors = []
        for ax, (key, field, comp) in zip(axes, names):
            q = snap[field] if comp is None else snap[field][:, comp]
            ax.plot(x[inside], q[inside], ".", ms=2.5, color=colour, label=label)
            if key in ("rho", "vx", "by"):
                qref = np.interp(x[inside], ref["x"], ref[key])
                errors.append(f"L1({key}) = {np.sum(np.abs(q[inside] - qref) * dx[inside]) / (a.xmax - a.xmin):.4g}")
        print(f"{label} ({directory}, t = {snap['time']:.4g}): " + ", ".join(errors))
    axes[0].legend(fontsize=8)
    fig.suptitle(a.title)
    fig.tight_layout()
    fig.savefig(a.out, dpi=110)


if __name__ == "__main__":
    main()
