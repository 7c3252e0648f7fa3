#!/usr/bin/env python3
"""Profiles of the snapshots of a run and its time series.

usage: python3 tools/plot_snapshots.py DIR [--field Velocities:0] [--every N]
Writes DIR/profiles.png (the field against x for the snapshots) and DIR/timeseries.png
(energies and div B error against t, from DIR/timeseries.csv).
"""
import argparse
import csv
import os
import sys

import matplotlib
matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import snapshots  # noqa: E402


def main():
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("dir")
    p.add_argument("--field", default="Velocities:0", help="dataset[:column], e.g. Density or MagneticField:1")
    p.add_argument("--every", type=int, default=1, help="plot every N-th snapshot")
    a = p.parse_args()
    files = snapshots.snapshot_files(a.dir)[:: a.every]
    if not files:
        sys.exit(f"plot_snapshots.py: no snapshots in {a.dir}")
    name, _, col = a.field.partition(":")
    fig, ax = plt.subplots(figsize=(7, 4))
    for path in files:
        s = snapshots.read(path)
        if name not in s:
            sys.exit(f"plot_snapshots.py: {path} has no dataset {name}")
        x = s["Coordinates"][:, 0]
        y = s[name] if s[name].ndim == 1 else s[name][:, int(col or 0)]
        order = np.argsort(x)
        ax.plot(x[order], y[order], lw=1, label=f"t = {s['time']:.3g}")
    ax.set_xlabel("x")
    ax.set_ylabel(a.field)
    if len(files) <= 12:
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(os.path.join(a.dir, "profiles.png"), dpi=120)
    ts = os.path.join(a.dir, "timeseries.csv")
    if os.path.exists(ts):
        with open(ts) as f:
            rows = list(csv.DictReader(f))
        t = np.array([float(r["time"]) for r in rows])
        fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 6), sharex=True)
        for key in ("ekin", "etherm", "emag", "etot"):
            if key in rows[0]:
                e = np.array([float(r[key]) for r in rows])
                ax1.plot(t, e - e[0], label=f"{key} - {key}(0)")
        ax1.set_ylabel("energy change")
        ax1.legend(fontsize=8)
        for key in ("divb_err_mean", "divb_err_max"):
            if key in rows[0]:
                ax2.plot(t, [float(r[key]) for r in rows], label=key)
        ax2.set_ylabel("h |div B| / |B|")
        ax2.set_xlabel("t")
        ax2.legend(fontsize=8)
        fig.tight_layout()
        fig.savefig(os.path.join(a.dir, "timeseries.png"), dpi=120)
    print(f"wrote {a.dir}/profiles.png" + (" and timeseries.png" if os.path.exists(ts) else ""))


if __name__ == "__main__":
    main()
