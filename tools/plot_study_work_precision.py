#!/usr/bin/env python3
"""Work-precision figure of study 3 (docs/results.md).

Reads DIR/work_precision.csv (written by build/study_work_precision --out DIR) and draws
FIG/study_work_precision.png: time-integration error against wall time and against RHS
evaluations, one line per integrator. Prints, for a few target errors, the cheapest run
of each integrator that reaches it (RHS evaluations and wall time) as a Markdown table.
Usage: /usr/bin/python3 tools/plot_study_work_precision.py [DIR] [--fig FIGDIR]
"""
import os

from study_plot_common import load, plt, study_args


def main():
    a = study_args("out/study_work_precision")
    rows = load(os.path.join(a.dir, "work_precision.csv"))
    ref = [r for r in rows if r["family"] == "reference"][0]
    runs = {}
    for r in rows:
        if r["family"] == "reference" or r["failed"] == "1":
            continue
        runs.setdefault(r["integrator"], []).append(r)
    fig, axes = plt.subplots(1, 2, figsize=(12, 5))
    for name, rs in runs.items():
        rs.sort(key=lambda r: float(r["rhs_evals"]))
        err = [float(r["error"]) for r in rs]
        style = "--" if rs[0]["family"] == "leapfrog" else "-"
        axes[0].loglog([float(r["wall_s"]) for r in rs], err, style, marker="o", ms=3, label=name)
        axes[1].loglog([float(r["rhs_evals"]) for r in rs], err, style, marker="o", ms=3, label=name)
    for ax, xl in zip(axes, ["wall time [s] (shared machine: noisy)", "RHS evaluations"]):
        ax.axhline(float(ref["error"]), color="grey", lw=0.8, ls=":")
        ax.set_xlabel(xl)
        ax.set_ylabel("error vs verner rtol 1e-13 (rms, relative to the mode)")
        ax.grid(True, which="both", alpha=0.3)
    axes[0].text(0.02, 0.02, "dotted: reference's own error bound", transform=axes[0].transAxes, fontsize=8)
    axes[1].legend(fontsize=8)
    fig.suptitle("Work-precision: 1D standing slow wave, 512 particles, M4 h=1.2dx, beta=0.1, xi=1/2, 2 periods")
    fig.tight_layout()
    os.makedirs(a.fig, exist_ok=True)
    out = os.path.join(a.fig, "study_work_precision.png")
    fig.savefig(out, dpi=110)
    print("wrote", out)
    targets = [1e-2, 1e-4, 1e-6, 1e-8]
    print("| integrator | " + " | ".join(f"error <= {t:g}: evals (wall ms)" for t in targets) + " |")
    print("|---" * (len(targets) + 1) + "|")
    for name, rs in runs.items():
        cells = []
        for t in targets:
            ok = [r for r in rs if float(r["error"]) <= t]
            if ok:
                best = min(ok, key=lambda r: float(r["rhs_evals"]))
                cells.append(f"{int(best['rhs_evals'])} ({1e3 * float(best['wall_s']):.0f})")
            else:
                cells.append("—")
        print(f"| {name} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
