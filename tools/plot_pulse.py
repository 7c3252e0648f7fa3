#!/usr/bin/env python3
"""Draws the Iwasaki pulse of `spmode demo`: v_x against x at the last snapshot for each
xi run under DIR (DIR/xi_*), over the d'Alembert solution. Writes DIR/pulse_profiles.png.

usage: python3 tools/plot_pulse.py [DIR]   (default out/demo)
"""
import glob
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import snapshots  # noqa: E402


def main():
    directory = sys.argv[1] if len(sys.argv) > 1 else "out/demo"
    runs = sorted(glob.glob(os.path.join(directory, "xi_*")))
    if not runs:
        sys.exit(f"plot_pulse.py: no runs (xi_*) under {directory}")
    fig, ax = plt.subplots(figsize=(7, 4))
    snap = None
    for run in runs:
        files = snapshots.snapshot_files(run)
        if not files:
            sys.exit(f"plot_pulse.py: no snapshots in {run}")
        snap = snapshots.read(files[-1])
        x, vx = snap["Coordinates"][:, 0], snap["Velocities"][:, 0]
        order = np.argsort(x)
        xi = snap["case"]["physics"]["xi"]
        ax.plot(x[order], vx[order], lw=1.2, label=f"SPM, xi = {xi:g}")
    xs = np.linspace(snap["case"]["scene"]["box_min"][0], snap["case"]["scene"]["box_max"][0], 2000)
    ax.plot(xs, snapshots.pulse_exact(xs, snap["time"], snap["case"]), "k--", lw=1, label="d'Alembert")
    physics = snap["case"]["physics"]
    ax.set_title(f"Iwasaki pulse, t = {snap['time']:g}, beta = {physics['beta']:g}, "
                 f"{physics['kernel']} h/dx = {physics['hfact']:g}")
    ax.set_xlabel("x")
    ax.set_ylabel("v_x")
    ax.legend()
    fig.tight_layout()
    out = os.path.join(directory, "pulse_profiles.png")
    fig.savefig(out, dpi=120)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
