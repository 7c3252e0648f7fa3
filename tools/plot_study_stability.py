#!/usr/bin/env python3
"""Figure of study 2 (docs/results.md): stability of a uniform magnetised medium.

Reads DIR/stability.csv and DIR/stability_series.csv (build/study_stability --out DIR) and
draws FIG/study_stability.png: (a) measured growth rate of v_rms against the lattice
theory's max_k Im omega; (b) the stable/unstable map in (beta, xi) with the line
xi = (1 - beta)/2; (c) v_rms(t)/v_rms(0) at beta = 0.1 (M4, h = 1.2 dx).
Prints the agreement numbers as Markdown.
Usage: /usr/bin/python3 tools/plot_study_stability.py [DIR] [--fig FIGDIR]
"""
import os

from study_plot_common import load, plt, study_args


def main():
    a = study_args("out/study_stability")
    rows = load(os.path.join(a.dir, "stability.csv"))
    series = load(os.path.join(a.dir, "stability_series.csv"))
    kernels = []
    for r in rows:
        key = (r["kernel"], float(r["hfact"]), r.get("scheme", "spm"))
        if key not in kernels:
            kernels.append(key)
    colours = plt.rcParams["axes.prop_cycle"].by_key()["color"]
    fig, axes = plt.subplots(1, 3, figsize=(18, 5.2))
    ax = axes[0]
    lo, hi = 1e300, 0
    for i, key in enumerate(kernels):
        rs = [r for r in rows if (r["kernel"], float(r["hfact"]), r.get("scheme", "spm")) == key and float(r["growth_measured"]) > 0
              and float(r["growth_theory"]) > 0]
        x = [float(r["growth_theory"]) for r in rs]
        y = [float(r["growth_measured"]) for r in rs]
        if x:
            lo, hi = min(lo, *x, *y), max(hi, *x, *y)
        ax.loglog(x, y, "o", color=colours[i], mfc="none", label=f"{key[2]} {key[0]} h={key[1]:g}dx")
    if hi > 0:
        ax.loglog([lo / 2, hi * 2], [lo / 2, hi * 2], "k-", lw=0.6)
    ax.set_xlabel("lattice theory max_k Im omega  [c_s units, box = 1]")
    ax.set_ylabel("measured d ln v_rms / dt")
    ax.set_title("(a) growth rates (line: equality)")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)

    ax = axes[1]
    offsets = [1.0, 1.12, 0.89, 1.25]
    for i, key in enumerate(kernels):
        rs = [r for r in rows if (r["kernel"], float(r["hfact"]), r.get("scheme", "spm")) == key]
        for r in rs:
            unstable = r["unstable_measured"] == "1"
            agree = unstable == (r["unstable_theory"] == "1")
            ax.plot(float(r["beta"]) * offsets[i % 4], float(r["xi"]) + 0.015 * i, "o" if agree else "X",
                    color="tab:red" if unstable else "tab:blue", mfc=None if unstable else "none", ms=7)
    b = [10 ** (e / 20) for e in range(-70, 21)]
    ax.semilogx(b, [max(0.0, 0.5 * (1 - x)) for x in b], "k-", lw=1, label="xi = (1 - beta)/2")
    ax.plot([], [], "o", color="tab:red", label="unstable (measured)")
    ax.plot([], [], "o", color="tab:blue", mfc="none", label="stable (measured)")
    ax.plot([], [], "X", color="grey", label="disagrees with theory")
    ax.set_xlabel("beta")
    ax.set_ylabel("xi  (kernels offset slightly)")
    ax.set_title("(b) stability map")
    ax.legend(fontsize=8, loc="upper right")
    ax.grid(True, which="both", alpha=0.3)

    ax = axes[2]
    for xi in sorted({float(r["xi"]) for r in series}):
        rs = [r for r in series if float(r["xi"]) == xi]
        v0 = float(rs[0]["vrms"])
        dx = 1 / 64
        ax.semilogy([float(r["t"]) / dx for r in rs], [float(r["vrms"]) / v0 for r in rs], label=f"xi = {xi:g}")
    ax.set_xlabel("t / (dx / c_s)")
    ax.set_ylabel("v_rms / v_rms(0)")
    ax.set_title("(c) beta = 0.1, M4 h = 1.2 dx, 64 particles, noise 1e-8 c_s")
    ax.legend(fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    os.makedirs(a.fig, exist_ok=True)
    out = os.path.join(a.fig, "study_stability.png")
    fig.savefig(out, dpi=100)
    print("wrote", out)

    both = [r for r in rows if float(r["growth_measured"]) > 0 and float(r["growth_theory"]) > 0]
    ratios = [float(r["growth_measured"]) / float(r["growth_theory"]) for r in both]
    if ratios:
        print(f"growth measured/theory over {len(ratios)} unstable runs: min {min(ratios):.3f}, max {max(ratios):.3f},"
              f" mean {sum(ratios) / len(ratios):.3f}")
    dis = [r for r in rows if (r["unstable_measured"] == "1") != (r["unstable_theory"] == "1")]
    print(f"runs: {len(rows)}; measured stability disagrees with theory in {len(dis)}:")
    for r in dis:
        print(f"  {r.get('scheme', 'spm')} {r['kernel']} h={r['hfact']} beta={r['beta']} xi={r['xi']}: theory growth {float(r['growth_theory']):.3g}"
              f" x t_end {float(r['growth_theory']) * float(r['t_end']):.2f}, max growth {float(r['max_growth']):.3g}")
    half = [r for r in rows if float(r["xi"]) == 0.5]
    if half:
        print(f"xi = 1/2: {len(half)} runs of {half[0]['crossings']} crossing times, max v_rms/v_rms(0) = "
              f"{max(float(r['max_growth']) for r in half):.3f}")
    print("| scheme | kernel | h/dx | beta | xi | theory rate | measured rate | ratio |")
    print("|---|---|---|---|---|---|---|---|")
    for r in both:
        print(f"| {r.get('scheme', 'spm')} | {r['kernel']} | {r['hfact']} | {r['beta']} | {r['xi']} | {float(r['growth_theory']):.4g} |"
              f" {float(r['growth_measured']):.4g} ± {float(r['growth_err']):.1g} |"
              f" {float(r['growth_measured']) / float(r['growth_theory']):.3f} |")


if __name__ == "__main__":
    main()
