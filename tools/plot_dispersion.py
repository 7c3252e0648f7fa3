#!/usr/bin/env python3
"""Paper-style dispersion figures of SPM (docs/dispersion.md).

Runs `spmode dispersion` (path as the first argument, default build/spmode) and draws
  docs/figures/dispersion_xi.png      slow-wave phase velocity / c_s along B against k dx
                                      for xi = 0, 1/2, 1 (beta = 0.1, M4, h = 1.2 dx),
                                      lattice theory (lines) and the linearised RHS (dots),
                                      growth rate where omega^2 < 0 (xi = 0);
  docs/figures/dispersion_kernels.png the same for xi = 1 and M4, M6, Gaussian at several
                                      h/dx, with the continuum limit dashed.
Usage: tools/plot_dispersion.py [SPMODE_BINARY] [--out DIR] [--csv DIR]
  --csv DIR   also keep every CSV the figures were drawn from in DIR.
"""
import argparse
import csv
import io
import os
import subprocess
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def run(binary, csv_dir, **flags):
    """One `spmode dispersion` call -> dict of numpy columns (strings kept for text)."""
    args = [binary, "dispersion"]
    for key, value in flags.items():
        args += ["--" + key.replace("_", "-"), str(value)]
    out = subprocess.run(args, check=True, capture_output=True, text=True).stdout
    if csv_dir:
        name = "_".join(f"{k}{v}" for k, v in flags.items()).replace(",", "+")
        with open(os.path.join(csv_dir, f"dispersion_{name}.csv"), "w") as f:
            f.write(out)
    rows = list(csv.DictReader(io.StringIO(out)))
    table = {}
    for key in rows[0]:
        vals = [r[key] for r in rows]
        try:
            table[key] = np.array([float(v) for v in vals])
        except ValueError:
            table[key] = np.array(vals)
    return table


def select(table, method, branch):
    m = (table["method"] == method) & (table["branch"] == branch)
    return table["kdx"][m], table["vphase"][m], table["im_omega"][m]


def figure_xi(binary, out_dir, csv_dir):
    fig, (ax, axg) = plt.subplots(1, 2, figsize=(10, 4))
    colors = {"0": "C3", "0.5": "C0", "1": "C2"}
    for xi in ("0", "0.5", "1"):
        t = run(binary, csv_dir, dim=1, kernel="cubic", hfact=1.2, xi=xi, beta=0.1, nk=64,
                method="theory")
        j = run(binary, csv_dir, dim=1, kernel="cubic", hfact=1.2, xi=xi, beta=0.1, nk=16,
                method="jacobian")
        k, v, g = select(t, "theory", "slow")
        ax.plot(k, v, color=colors[xi], label=rf"$\xi = {xi}$ (lattice theory)")
        kj, vj, gj = select(j, "jacobian", "slow")
        ax.plot(kj, vj, "o", color=colors[xi], ms=4, mfc="none", label=rf"$\xi = {xi}$ (linearised RHS)")
        if np.any(g > 0):
            axg.plot(k, g, color=colors[xi], label=rf"$\xi = {xi}$ theory")
            axg.plot(kj, gj, "o", color=colors[xi], ms=4, mfc="none", label=rf"$\xi = {xi}$ RHS")
    ax.axhline(1.0, color="k", lw=0.5, ls=":")
    ax.set_xlim(0, np.pi)
    ax.set_xlabel(r"$k\Delta$")
    ax.set_ylabel(r"$\omega / (k c_s)$, slow wave along $B$")
    ax.set_title(r"SPM, M4, $h = 1.2\Delta$, $\beta = 0.1$ (1D chain)")
    ax.legend(fontsize=7)
    axg.set_xlim(0, np.pi)
    axg.set_xlabel(r"$k\Delta$")
    axg.set_ylabel(r"growth rate $\sqrt{-\omega^2}\;\Delta / c_s$")
    axg.set_title(r"tensile instability where $\omega^2 < 0$")
    axg.legend(fontsize=7)
    fig.tight_layout()
    path = os.path.join(out_dir, "dispersion_xi.png")
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def figure_kernels(binary, out_dir, csv_dir):
    kernels = [("cubic", "M4", (1.0, 1.2, 1.5, 2.0)),
               ("quintic", "M6", (1.0, 1.2, 1.5)),
               ("gaussian", "Gaussian (3h)", (1.0, 1.2, 1.5))]
    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex=True)
    for row, xi in enumerate(("1", "0.5")):
        for col, (name, label, hfacts) in enumerate(kernels):
            ax = axes[row, col]
            for i, hfact in enumerate(hfacts):
                t = run(binary, csv_dir, dim=1, kernel=name, hfact=hfact, xi=xi, beta=0.1, nk=64,
                        method="theory,continuum")
                k, v, _ = select(t, "theory", "slow")
                ax.plot(k, v, color=f"C{i}", label=rf"$h = {hfact}\Delta$")
                kc, vc, _ = select(t, "continuum", "slow")
                ax.plot(kc, vc, color=f"C{i}", ls="--", lw=0.8)
            ax.axhline(1.0, color="k", lw=0.5, ls=":")
            ax.set_xlim(0, np.pi)
            ax.set_title(rf"{label}, $\xi = {xi}$, $\beta = 0.1$")
            if row == 1:
                ax.set_xlabel(r"$k\Delta$")
            if col == 0:
                ax.set_ylabel(r"$\omega / (k c_s)$, slow wave along $B$")
            ax.legend(fontsize=7, title="solid: lattice, dashed: continuum", title_fontsize=7)
    fig.tight_layout()
    path = os.path.join(out_dir, "dispersion_kernels.png")
    fig.savefig(path, dpi=130)
    plt.close(fig)
    return path


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("binary", nargs="?", default="build/spmode", help="the spmode program")
    parser.add_argument("--out", default="docs/figures", help="where the PNGs go")
    parser.add_argument("--csv", default=None, help="also keep the CSVs in this directory")
    a = parser.parse_args()
    if not os.path.exists(a.binary):
        sys.exit(f"plot_dispersion.py: no spmode binary at '{a.binary}' (build it, or pass its path)")
    os.makedirs(a.out, exist_ok=True)
    if a.csv:
        os.makedirs(a.csv, exist_ok=True)
    for path in (figure_xi(a.binary, a.out, a.csv), figure_kernels(a.binary, a.out, a.csv)):
        print("wrote", path)


if __name__ == "__main__":
    main()
