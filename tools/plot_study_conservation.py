#!/usr/bin/env python3
"""Figure of study 4 (docs/results.md): energy and momentum conservation.

Reads DIR/conservation.csv, DIR/conservation_series.csv and DIR/conservation_long.csv
(build/study_conservation --out DIR) and draws FIG/study_conservation.png:
(a) |dE|/E_kin(0) against time at xi = 0; (b) max |dE|/E_kin(0) against rtol (ERK, CVODE)
with the leapfrog as horizontal lines; (c) |dP| / sum m|v| against time at xi = 0
(round-off) and xi = 1; (d) xi = 1: measured momentum change against the integrated
-xi B (div B) prediction; (e) long runs (t = 10) at beta = 2 and beta = 1e8 (B ~ 0).
Prints the summary table as Markdown.
Usage: /usr/bin/python3 tools/plot_study_conservation.py [DIR] [--fig FIGDIR]
"""
import os

from study_plot_common import load, plt, study_args


def main():
    a = study_args("out/study_conservation")
    summary = load(os.path.join(a.dir, "conservation.csv"))
    series = load(os.path.join(a.dir, "conservation_series.csv"))
    long = load(os.path.join(a.dir, "conservation_long.csv"))
    fig, axes = plt.subplots(2, 3, figsize=(18, 10))
    runs = []
    for r in series:
        key = (r["family"], r["parameter"], r["xi"])
        if key not in runs:
            runs.append(key)

    def pick(key):
        return [r for r in series if (r["family"], r["parameter"], r["xi"]) == key]

    ax = axes[0][0]
    for key in runs:
        if float(key[2]) != 0:
            continue
        rs = pick(key)
        ax.semilogy([float(r["t"]) for r in rs], [max(abs(float(r["energy_error"])), 1e-17) for r in rs],
                    "--" if key[0].startswith("leapfrog") else "-", label=f"{key[0]} {float(key[1]):g}")
    ax.set_title("(a) xi = 0: |E(t) - E(0)| / E_kin(0)")
    ax.set_xlabel("t")
    ax.legend(fontsize=7)

    ax = axes[0][1]
    for fam, m in (("erk", "o-"), ("cvode", "s-")):
        rs = sorted([r for r in summary if r["family"] == fam and float(r["xi"]) == 0], key=lambda r: float(r["parameter"]))
        ax.loglog([float(r["parameter"]) for r in rs], [float(r["energy_error_max"]) for r in rs], m, label=fam)
    for r in summary:
        if r["family"].startswith("leapfrog") and float(r["xi"]) == 0:
            ax.axhline(float(r["energy_error_max"]), ls="--", lw=0.8, color="grey")
            what = "dt" if r["family"] == "leapfrog_dt" else "cfl"
            ax.text(1e-10, float(r["energy_error_max"]) * 1.2, f"leapfrog {what} {float(r['parameter']):g}", fontsize=7)
    ax.set_xlabel("rtol")
    ax.set_title("(b) xi = 0: max |dE| / E_kin(0) over t in [0, 1]")
    ax.legend(fontsize=8)

    ax = axes[0][2]
    for key in runs:
        rs = pick(key)
        if float(key[2]) not in (0.0, 1.0):
            continue
        ax.semilogy([float(r["t"]) for r in rs], [max(float(r["momentum_error"]), 1e-18) for r in rs],
                    "-" if float(key[2]) == 1 else ":", lw=0.8, label=f"xi={float(key[2]):g} {key[0]} {float(key[1]):g}")
    ax.set_title("(c) |P(t) - P(0)| / sum m|v|  (dotted: xi = 0, solid: xi = 1)")
    ax.set_xlabel("t")
    ax.legend(fontsize=6, ncol=2)

    ax = axes[1][0]
    key = ("erk", [k[1] for k in runs if k[0] == "erk"][-1], [k[2] for k in runs if float(k[2]) == 1.0][0])
    rs = pick(key)
    t = [float(r["t"]) for r in rs]
    for comp, c in (("x", "tab:blue"), ("y", "tab:orange")):
        ax.plot(t, [float(r[f"dp{comp}"]) for r in rs], "-", color=c, label=f"measured P_{comp}(t) - P_{comp}(0)")
        ax.plot(t[::6], [float(r[f"dp{comp}_predicted"]) for r in rs][::6], "o", color=c, mfc="none",
                label=f"integral of -xi sum m B_{comp} D")
    ax.set_title(f"(d) xi = 1, ERK rtol {float(key[1]):g}: momentum change vs prediction")
    ax.set_xlabel("t")
    ax.legend(fontsize=8)

    ax = axes[1][1]
    rs = pick(key)
    ax.plot(t, [float(r["dE"]) for r in rs], "-", label="measured E(t) - E(0)")
    ax.plot(t[::6], [float(r["dE_predicted"]) for r in rs][::6], "o", mfc="none", label="integral of -xi sum m (v.B) D")
    ax.set_title("(e) xi = 1: energy change vs prediction")
    ax.set_xlabel("t")
    ax.legend(fontsize=8)

    ax = axes[1][2]
    lkeys = []
    for r in long:
        k = (r["beta"], r["family"], r["parameter"])
        if k not in lkeys:
            lkeys.append(k)
    for k in lkeys:
        rs = [r for r in long if (r["beta"], r["family"], r["parameter"]) == k]
        ax.semilogy([float(r["t"]) for r in rs], [max(abs(float(r["energy_error"])), 1e-17) for r in rs],
                    "-" if float(k[0]) < 10 else "--", label=f"beta {float(k[0]):g} {k[1]} {float(k[2]):g}")
    ax.set_title("(f) xi = 0 long runs: |dE| / E_kin(0)  (dashed: beta = 1e8, B ~ 0)")
    ax.set_xlabel("t")
    ax.legend(fontsize=7)
    for row in axes:
        for ax in row:
            ax.grid(True, which="both", alpha=0.3)
    fig.suptitle("Conservation: 2D 16x16 periodic, M4 h = 1.2 dx, beta = 2, B0 at 30 deg, velocity noise 0.01 c_s")
    fig.tight_layout()
    os.makedirs(a.fig, exist_ok=True)
    out = os.path.join(a.fig, "study_conservation.png")
    fig.savefig(out, dpi=95)
    print("wrote", out)
    print("| integrator | parameter | xi | max dE/E_kin0 | max dP/sum m|v| | dP vs prediction | dE vs prediction | rate vs prediction | RHS evals |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in summary:
        print(f"| {r['family']} | {float(r['parameter']):g} | {float(r['xi']):g} | {float(r['energy_error_max']):.2e} |"
              f" {float(r['momentum_error_max']):.1e} | {float(r['momentum_prediction_mismatch']):.1e} |"
              f" {float(r['energy_prediction_mismatch']):.1e} | {float(r['rate_mismatch_max']):.1e} | {r['rhs_evals']} |")
    for k in lkeys:
        rs = [r for r in long if (r["beta"], r["family"], r["parameter"]) == k]
        e = [abs(float(r["energy_error"])) for r in rs]
        half = len(e) // 2
        print(f"long beta={float(k[0]):g} {k[1]} {float(k[2]):g}: max |dE|/Ekin0 first half {max(e[:half]):.2e},"
              f" second half {max(e[half:]):.2e}, final {e[-1]:.2e}")


if __name__ == "__main__":
    main()
