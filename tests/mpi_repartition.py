#!/usr/bin/env python3
"""Re-partitioning mid-run on 2 and 3 MPI ranks (docs/parallel.md, "Re-partitioning"): a
uniform flow carries the particles across the ranks' domains, so the split degrades and the
particles are re-split and migrated at step boundaries; the final snapshots must match the
1-rank run particle by particle (by ParticleIDs, every dataset), and re-partitions must
have happened.

    python3 tests/mpi_repartition.py SPMODE MPIEXEC

Prints one line per comparison and "mpi repartition ok" when every check passes; exits 1
otherwise."""
import os
import re
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import mpi_same_answers as same  # noqa: E402  (its run, compare and bounds)

# Field-loop advection at 32 x 16 particles, v = (2, 1) in a periodic 2 x 1 box, to
# t = 0.3: every particle moves by (0.6, 0.3), so about a third of them leave the Morton
# range of their rank (re-partition threshold: 10 %), across the periodic edges too.
# Variable h, adiabatic, viscosity on (idle in a uniform flow).
CL = [os.path.join(same.ROOT, "cases/current_loop.toml"), "--set", "scene.n=32", "--set", "scene.t_end=0.3"]
# In a uniform flow most fields are uniform too, so a row given to the wrong particle might
# not show. Orszag-Tang at 32^2 to t = 0.2 mixes the particles (1 to 3 re-partitions) with
# every state block present: x, v, B, u, psi (cleaning) and alpha (viscosity switch).
OT = [os.path.join(same.ROOT, "cases/orszag_tang.toml"), "--set", "scene.n=32", "--set", "scene.t_end=0.2"]
OT_ALL = OT + ["--set", "physics.cleaning=true", "--set", "physics.viscosity_switch=true"]


def repartitions(stdout):
    m = re.search(r"^halo: .* repartitions=(\d+) moved=(\d+) ", stdout, re.M)
    return (int(m.group(1)), int(m.group(2))) if m else (0, 0)


def case_on_ranks(spmode, mpiexec, tmp, name, case, tol, *extra, ranks=(1, 2, 3)):
    for k in ranks:
        out = same.run(spmode, mpiexec, k, case, os.path.join(tmp, f"{name}{k}"), "--set", "output.count=1", *extra)
        if k > 1:
            count, moved = repartitions(out)
            print(f"{name} on {k} ranks: {count} re-partitions, {moved} particles moved")
            # The flow moves a third of the particles out of their ranks' ranges: at least
            # one re-partition (each at 10 % of them misplaced), with particles moved.
            if count < 1 or moved < 1:
                same.failures.append(f"{name} on {k} ranks: no re-partition ({count}, {moved} moved)")
    for k in ranks[1:]:
        same.compare(f"{name} 1 vs {k} ranks", os.path.join(tmp, f"{name}1/snap_0001.h5"),
                     os.path.join(tmp, f"{name}{k}/snap_0001.h5"), tol)
        # The time series' physics too; not the integrator's counts: a re-partition changes
        # the leapfrog's error estimate and adaptive ERK's evaluations (docs/parallel.md).
        same.compare_timeseries(f"{name} 1 vs {k} ranks", os.path.join(tmp, f"{name}1"),
                                os.path.join(tmp, f"{name}{k}"), tol, counters=False)


def error_against(path, reference):
    """The largest difference to the reference over its datasets, relative to each one's
    largest |value| (the Masses excepted: they never change)."""
    _, a = same.particles(path)
    _, r = same.particles(reference)
    return max(float(same.np.max(same.np.abs(a[k] - r[k])) / same.np.max(same.np.abs(r[k])))
               for k in r if k != "Masses")


def cvode_within_its_accuracy(spmode, mpiexec, tmp):
    # CVODE made anew restarts at order 1 with its own first step: after one re-partition
    # Orszag-Tang differs from one rank's by 7e-3 (DivB; velocities 2e-3), more than rtol
    # = 1e-4, because CVODE's global error is that large: one rank's own answer differs
    # from a reference (ERK, rtol = 1e-8) by 1.5e-2. The re-partitioned run must be as
    # accurate: within 1.5 times one rank's error of the reference (measured: 0.76 times).
    ref = os.path.join(tmp, "cvode_reference")
    same.run(spmode, mpiexec, 1, OT, ref, "--set", "output.count=1", "--set", "integrator.rtol=1e-8")
    errors = []
    for k in (1, 2):
        out = same.run(spmode, mpiexec, k, OT, os.path.join(tmp, f"cvode{k}"), "--set", "output.count=1",
                       "--set", "integrator.method=cvode")
        if k > 1 and repartitions(out)[0] < 1:
            same.failures.append("cvode on 2 ranks: no re-partition")
        errors.append(error_against(os.path.join(tmp, f"cvode{k}/snap_0001.h5"), os.path.join(ref, "snap_0001.h5")))
    print(f"cvode error against the reference: {errors[0]:.3g} (1 rank), {errors[1]:.3g} (2 ranks, re-partitioned);"
          f" bound 1.5 x {errors[0]:.3g}")
    if not errors[1] <= 1.5 * errors[0]:
        same.failures.append(f"cvode on 2 ranks: error {errors[1]:.3g} > 1.5 x one rank's {errors[0]:.3g}")


def main(spmode, mpiexec):
    with tempfile.TemporaryDirectory() as tmp:
        # The leapfrog resumes from its migrated cache and fixed-step ERK restarts at the
        # step boundary with the same steps: the answers of one rank to round-off (bitwise
        # on the portable loops), as without re-partitions (mpi_same_answers.py, SAME_STEPS).
        case_on_ranks(spmode, mpiexec, tmp, "repartition_leapfrog", CL, same.SAME_STEPS,
                      "--set", "integrator.method=leapfrog")
        case_on_ranks(spmode, mpiexec, tmp, "repartition_erk_fixed", CL, same.SAME_STEPS,
                      "--set", "integrator.fixed_dt=0.005")
        # Without the migrated cache (a leapfrog started afresh from (t, y)) this differs
        # by 6e-3 in DivB on 2 ranks: the comparison sees a re-partition's mistakes.
        case_on_ranks(spmode, mpiexec, tmp, "repartition_all_blocks_leapfrog", OT_ALL, same.SAME_STEPS,
                      "--set", "integrator.method=leapfrog")
        # Adaptive ERK is made anew at each re-partition: its error controller's history
        # restarts, so the steps differ from one rank's; the answers agree to the
        # integration tolerance (rtol = 1e-5 in the case; the bound is 1e-4 relative to
        # the dataset's largest value, ten local tolerances).
        case_on_ranks(spmode, mpiexec, tmp, "repartition_erk", CL, 1e-4)
        cvode_within_its_accuracy(spmode, mpiexec, tmp)
        off = same.run(spmode, mpiexec, 2, CL, os.path.join(tmp, "rebalance_off"), "--set", "output.count=1",
                       "--set", "integrator.method=leapfrog", "--set", "parallel.rebalance=false")
        if repartitions(off) != (0, 0):
            same.failures.append(f"parallel.rebalance = false: {repartitions(off)} re-partitions, moved")
        same.compare("rebalance off 1 vs 2 ranks", os.path.join(tmp, "repartition_leapfrog1/snap_0001.h5"),
                     os.path.join(tmp, "rebalance_off/snap_0001.h5"), same.SAME_STEPS)
    return same.report("mpi repartition ok")


if __name__ == "__main__":
    same.command_line(main, __doc__)
