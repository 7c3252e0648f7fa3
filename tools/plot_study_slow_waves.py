#!/usr/bin/env python3
"""Figures of study 1 (docs/results.md): slow waves along B and the Iwasaki pulse.

Reads DIR/slow_waves.csv, DIR/pulse.csv, DIR/pulse_series.csv (build/study_slow_waves
--out DIR) and draws
  FIG/study_slow_waves.png  measured phase speed omega/k (markers) against the lattice
                            theory (lines), beta = 0.1 and 0.01, xi = 1/2 and 1, per kernel
                            and h/dx; below, |measured/theory - 1| with the fit's error;
  FIG/study_pulse.png       max |v| against time for xi = 0, 1/2, 1 (1D and 3D).
Prints summary numbers (largest deviation, pulse table) as Markdown.
Usage: /usr/bin/python3 tools/plot_study_slow_waves.py [DIR] [--fig FIGDIR]
"""
import os

from study_plot_common import load, plt, study_args


def main():
    a = study_args("out/study_slow_waves")
    os.makedirs(a.fig, exist_ok=True)
    all_rows = load(os.path.join(a.dir, "slow_waves.csv"))
    # Where the lattice theory has omega^2 < 0 (M4 h = 1.5 dx at xi = 1, small k) there is no
    # oscillation to fit: those runs are listed, not drawn.
    rows = [r for r in all_rows if float(r["omega_theory"]) > 0]
    for r in all_rows:
        if float(r["omega_theory"]) <= 0:
            print(f"theory unstable (omega^2 < 0): {r['kernel']} h={r['hfact']} beta={r['beta']} xi={r['xi']}"
                  f" k dx={float(r['k_dx']):.3f}: growth rate {float(r['omega_theory_im']):.4g}, run amplitude grew to"
                  f" {float(r['amplitude']):.3g} (from {1e-4 / (2 * 3.141592653589793 * int(r['mode'])):.2g})")
    betas = sorted({float(r["beta"]) for r in rows}, reverse=True)
    kernels = []
    for r in rows:
        key = (r["kernel"], float(r["hfact"]))
        if key not in kernels:
            kernels.append(key)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axes = plt.subplots(2, len(betas), figsize=(6.5 * len(betas), 9), squeeze=False,
                             gridspec_kw={"height_ratios": [2, 1]})
    for j, beta in enumerate(betas):
        top, bottom = axes[0][j], axes[1][j]
        for i, key in enumerate(kernels):
            for xi, marker in ((0.5, "o"), (1.0, "s")):
                rs = [r for r in rows if (r["kernel"], float(r["hfact"])) == key and float(r["beta"]) == beta
                      and float(r["xi"]) == xi]
                rs.sort(key=lambda r: float(r["k_dx"]))
                if not rs:
                    continue
                k = [float(r["k_dx"]) for r in rs]
                label = f"{key[0]} h={key[1]:g}dx" if xi == 0.5 else None
                top.plot(k, [float(r["phase_speed_theory"]) for r in rs], "-", color=colours[i % 10], lw=1,
                         label=label)
                top.plot(k, [float(r["phase_speed_measured"]) for r in rs], marker, color=colours[i % 10],
                         mfc="none", ms=6)
                bottom.errorbar(k, [abs(float(r["rel_diff"])) for r in rs],
                                yerr=[float(r["omega_err"]) / float(r["omega_theory"]) for r in rs],
                                fmt=marker, color=colours[i % 10], mfc="none", ms=5)
        top.axhline(1.0, color="k", lw=0.6, ls=":")
        top.set_title(f"beta = {beta:g}: circles xi = 1/2, squares xi = 1 (lines: lattice theory)")
        top.set_ylabel("phase speed omega / (c_s k)")
        top.legend(fontsize=8)
        bottom.set_yscale("log")
        bottom.set_xlabel("k dx")
        bottom.set_ylabel("|omega_measured / omega_theory - 1|")
        for ax in (top, bottom):
            ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("Slow waves along B: 1D standing wave, 64 particles, fit over 4 periods, against (★)")
    fig.tight_layout()
    out = os.path.join(a.fig, "study_slow_waves.png")
    fig.savefig(out, dpi=100)
    print("wrote", out)
    worst = max(rows, key=lambda r: abs(float(r["rel_diff"])))
    print(f"largest |measured/theory - 1| = {abs(float(worst['rel_diff'])):.2e} ({worst['kernel']} h={worst['hfact']} "
          f"beta={worst['beta']} xi={worst['xi']} k dx={float(worst['k_dx']):.3f}); runs: {len(rows)}")
    for xi in (0.5, 1.0):
        for beta in betas:
            rs = [r for r in rows if float(r["xi"]) == xi and float(r["beta"]) == beta]
            if not rs:
                continue
            print(f"xi={xi:g} beta={beta:g}: phase speed / c_s from {min(float(r['phase_speed_measured']) for r in rs):.3f}"
                  f" to {max(float(r['phase_speed_measured']) for r in rs):.3f};"
                  f" max |rel diff| {max(abs(float(r['rel_diff'])) for r in rs):.1e}")

    gpath = os.path.join(a.dir, "slow_waves_gspm.csv")
    if os.path.exists(gpath):
        g = load(gpath)
        print(f"GSPM: {len(g)} runs; max |omega/theory - 1| = {max(abs(float(r['rel_diff'])) for r in g):.1e},"
              f" max |gamma/theory - 1| = {max(abs(float(r['damping_rel_diff'])) for r in g):.1e}")
        print("| beta | xi | k dx | omega (theory) | measured | gamma (theory) | measured | phase speed / c_s |")
        print("|---|---|---|---|---|---|---|---|")
        for r in g:
            print(f"| {r['beta']} | {r['xi']} | {float(r['k_dx']):.3f} | {float(r['omega_theory']):.5g} | {float(r['omega_measured']):.5g} |"
                  f" {-float(r['omega_theory_im']):.4g} | {float(r['damping_measured']):.4g} | {float(r['phase_speed_measured']):.3f} |")

    # The pulse.
    pulse = load(os.path.join(a.dir, "pulse.csv"))
    series = load(os.path.join(a.dir, "pulse_series.csv"))
    dims = sorted({int(r["dim"]) for r in series})
    fig, axes = plt.subplots(1, len(dims), figsize=(6 * len(dims), 4.5), squeeze=False)
    for j, dim in enumerate(dims):
        ax = axes[0][j]
        for xi in (0.0, 0.5, 1.0):
            for scheme, style in (("spm", "-o"), ("gspm", "--s")):
                rs = [r for r in series if int(r["dim"]) == dim and float(r["xi"]) == xi and r.get("scheme", "spm") == scheme]
                if rs:
                    ax.semilogy([float(r["t"]) for r in rs], [float(r["vmax"]) for r in rs], style, ms=2,
                                label=f"{scheme} xi = {xi:g}")
        ax.axhline(0.01, color="k", lw=0.6, ls=":")
        ax.set_xlabel("t")
        ax.set_ylabel("max |v|")
        p = [r for r in pulse if int(r["dim"]) == dim and r.get("scheme", "spm") == "spm"][0]
        ax.set_title(f"Iwasaki pulse {dim}D, beta = 0.1, {p['particles']} particles (dotted: initial amplitude)")
        ax.legend(fontsize=8)
        ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    out = os.path.join(a.fig, "study_pulse.png")
    fig.savefig(out, dpi=100)
    print("wrote", out)
    print("| scheme | dim | particles | xi | t reached | peak speed / c_s | peak amplitude | L1 error | blow-up (max v > 2x amplitude) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in pulse:
        blow = f"t = {float(r['blowup_time']):.3g}" if r["blew_up"] == "1" else "no"
        print(f"| {r.get('scheme', 'spm')} | {r['dim']} | {r['particles']} | {float(r['xi']):g} | {float(r['t']):.3g} | {float(r['peak_speed']):.3f} |"
              f" {float(r['peak_amplitude']):.4g} | {float(r['l1_error']):.3g} | {blow} |")


if __name__ == "__main__":
    main()
