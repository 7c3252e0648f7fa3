#!/usr/bin/env python3
"""Same answers on 1, 2 and 3 MPI ranks (docs/parallel.md, "Same answers"): small runs of
spmode under mpirun, their final snapshots compared particle by particle (matched by
ParticleIDs), every per-particle dataset, relative to the dataset's largest |value|.

    python3 tests/mpi_same_answers.py SPMODE MPIEXEC

One rank is the serial run (spmode takes the serial path for -np 1). Prints one line per
comparison and "mpi same answers ok" when every check passes; exits 1 otherwise."""
import os
import shutil
import subprocess
import sys
import tempfile
import zlib

import h5py
import numpy as np

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
# Orszag-Tang at 48^2 (periodic 2D, variable h, adiabatic, viscosity and resistivity on)
# and the Brio-Wu tube with GSPM's cubic interpolation in a closed box (1D, open edges).
OT = [os.path.join(ROOT, "cases/orszag_tang.toml"), "--set", "scene.n=48", "--set", "scene.t_end=0.05"]
BW = [os.path.join(ROOT, "cases/briowu.toml"), "--set", "scene.n=800", "--set", "scene.t_end=0.02",
      "--set", "scene.periodic=false", "--set", "physics.gspm_interpolation=cubic"]
# The divergence-cleaning test (the psi block) at 32^2.
DP = [os.path.join(ROOT, "cases/divb_peak.toml"), "--set", "scene.n=32", "--set", "scene.t_end=0.02"]
# The 2D blast at 32 x 48: beta = 0.2 outside the hot disc, so B^2/2 > P there and
# max_stress's sigma (the largest B^2/2 - P over all particles) is positive throughout.
BL = [os.path.join(ROOT, "cases/blast.toml"), "--set", "scene.n=32", "--set", "scene.t_end=0.01"]
MAX_STRESS = ("--set", 'physics.stress_fix="max_stress"')
# Round-off: the leapfrog and fixed-step ERK take the same steps on any K, and each
# particle's pair sums run over the same neighbours in the same (ascending) order; the
# AVX-512 loops add a list in lanes, so where two ranks rebuilt their lists at different
# evaluations (other skin candidates, adding exact zeros at other places) the grouping
# differs in the last bits (measured up to ~5e-13 on Orszag-Tang; 0 on the portable loops).
ROUND_OFF = 1e-11
# On the portable loops (SPMODE_PORTABLE_SIMD=1, the suite's second pass in tools/test.sh)
# each sum runs in list order, where the exact zeros change nothing: bitwise the same.
SAME_STEPS = 0.0 if os.environ.get("SPMODE_PORTABLE_SIMD") == "1" else ROUND_OFF
# Adaptive ERK and CVODE: the global norms add the ranks' partial sums in another order,
# so each step size differs in its last bits; the solutions then differ by round-off
# amplified over the steps, far inside the integration tolerance rtol = 1e-4 (measured
# up to ~1.3e-12). A bound of rtol / 100 still catches a missing ghost or a local-only norm.
ADAPTIVE = 1e-6
# The time series' sums (energies, momentum, the mean of h|div B|/|B|, the rms of v) are
# reduced over the ranks: each rank sums its own particles, then the ranks' partial sums
# are added, so a column differs from one rank's by the reordering of its sum even where
# the states are bitwise the same: at most about N eps of the sum of |terms| (2304
# particles: 2.6e-13; measured up to 3.4e-14, the thermal energy of Orszag-Tang at 48^2
# on 2 ranks, and 6.0e-14 in the max_stress blast's), to which the states' own
# difference (the snapshots' bound) adds.
SUM_ORDER = 1e-12

failures = []


def run(spmode, mpiexec, ranks, case, out, *extra, status=0):
    cmd = [mpiexec, "--allow-run-as-root", "--oversubscribe", "-np", str(ranks),
           "-x", "OMP_NUM_THREADS=1", "-x", "OMP_WAIT_POLICY=passive", spmode, "run", *case,
           "--out", out, "--no-progress", *extra]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    if r.returncode != status:
        print(" ".join(cmd), "\n", r.stdout, r.stderr)
        sys.exit(1)
    if status != 0:
        return r.stderr
    stats = [line for line in r.stdout.splitlines() if line.startswith("stats:")]
    if len(stats) != 1 or f"ranks={ranks}" not in stats[0]:
        failures.append(f"{out}: expected one stats line with ranks={ranks}, got {stats}")
    halo = [line for line in r.stdout.splitlines() if line.startswith(f"halo: ranks={ranks} ")]
    if ranks > 1 and not halo:
        failures.append(f"{out}: no halo line")
    # Written collectively, an output gathers nothing on rank 0: the diagnostics are reduced
    # over the ranks (docs/parallel.md, "Output").
    if halo and "snapshot_write=collective" in halo[0] and not halo[0].endswith(" output_gather_bytes=0"):
        failures.append(f"{out}: rank 0 gathered for the outputs: {halo[0]}")
    return r.stdout


def particles(path):
    with h5py.File(path, "r") as f:
        g = f["PartType0"]
        ids = np.array(g["ParticleIDs"])
        order = np.argsort(ids)
        data = {k: np.array(g[k])[order] for k in g if k != "ParticleIDs"}
        data["Restart/State"] = np.array(f["Restart/State"])  # global order (by particle)
        return ids[order], data


def compare(label, a_path, b_path, tol):
    ids_a, a = particles(a_path)
    ids_b, b = particles(b_path)
    if not np.array_equal(ids_a, ids_b) or not np.array_equal(ids_a, np.arange(1, len(ids_a) + 1)):
        failures.append(f"{label}: the ParticleIDs differ or are not 1..N")
        return
    if a.keys() != b.keys():
        failures.append(f"{label}: datasets {sorted(a)} vs {sorted(b)}")
        return
    worst, where, bitwise = 0.0, "", True
    for k in a:
        bitwise = bitwise and a[k].tobytes() == b[k].tobytes()
        scale = float(np.max(np.abs(a[k]))) or 1.0
        d = float(np.max(np.abs(a[k] - b[k]))) / scale if a[k].size else 0.0
        if not np.isfinite(d) or d > worst:
            worst, where = d, k
    print(f"{label}: largest difference / largest |value| = {worst:.3g} ({where or 'none'})"
          f"{', bitwise' if bitwise else ''}; bound {tol:g}")
    if not worst <= tol:
        failures.append(f"{label}: {worst:.3g} > {tol:g} in {where}")


COUNTERS = ("steps", "rhs_evals", "error_estimate")


def compare_timeseries(label, a_dir, b_dir, tol, counters=True):
    """Every row and column of two time series, each column relative to its largest |value|
    in a's rows (momentum: to sqrt(2 M E_kin), which bounds sum m |v|, M the total mass);
    steps exactly. Left out: rhs_evals (the same steps on 3 ranks took one or two
    evaluations more in Orszag-Tang, with ERK, before the diagnostics were reduced too)
    and, without `counters`, every integrator count (COUNTERS: a restarted run's count
    from its restart)."""
    a, b = (np.genfromtxt(os.path.join(d, "timeseries.csv"), delimiter=",", names=True) for d in (a_dir, b_dir))
    if a.dtype.names != b.dtype.names or a.shape != b.shape:
        failures.append(f"{label}: time series columns or rows differ: {a.dtype.names} {a.shape} vs {b.shape}")
        return
    with h5py.File(os.path.join(a_dir, "snap_0000.h5"), "r") as f:
        mass = float(np.sum(f["PartType0/Masses"]))
    bound = max(tol, SUM_ORDER)
    worst, where = 0.0, ""
    for k in a.dtype.names:
        if (k in COUNTERS and not counters) or k == "rhs_evals":
            continue
        if k == "steps":
            if not np.array_equal(a[k], b[k]):
                failures.append(f"{label}: time series {k} differ: {a[k]} vs {b[k]}")
            continue
        # NaN in both is the same entry (fixed-step ERK writes no error estimate).
        diff = np.where(np.isnan(a[k]) & np.isnan(b[k]), 0.0, np.abs(a[k] - b[k]))
        values = np.abs(a[k][~np.isnan(a[k])])
        scale = np.sqrt(2 * mass * np.max(a["ekin"])) if k in ("px", "py", "pz") else np.max(values, initial=0.0)
        d = float(np.max(diff)) / (scale if scale > 0 else 1.0)
        if not np.isfinite(d) or d > worst:
            worst, where = d, k
    print(f"{label}, time series: largest difference / scale = {worst:.3g} ({where or 'none'}); bound {bound:g}")
    if not worst <= bound:
        failures.append(f"{label}: time series {worst:.3g} > {bound:g} in {where}")


def datasets(path):
    """Every dataset of a file by name, in file order, with its CRC32 attribute and chunks."""
    out = {}
    with h5py.File(path, "r") as f:
        def visit(name, obj):
            if isinstance(obj, h5py.Dataset):
                out[name] = (np.array(obj), obj.attrs.get("CRC32"), obj.chunks, obj.fletcher32)
        f.visititems(visit)
        out["Header/NumPart_Total"] = (np.array(f["Header"].attrs["NumPart_Total"]), None, None, None)
    return out


def same_file(label, a_path, b_path, bitwise):
    # A K-rank snapshot is written collectively, each rank's particles at their global
    # rows (docs/parallel.md, "Output"): the same datasets, shapes, chunks and checksum
    # filter as one rank's, ParticleIDs 1..N in file order, each CRC32 attribute (combined
    # over the ranks) zlib's CRC-32 of the dataset's bytes; where the run is bitwise the
    # same (the portable loops), every dataset's bytes in file order are one rank's.
    a, b = datasets(a_path), datasets(b_path)
    if a.keys() != b.keys():
        failures.append(f"{label}: datasets {sorted(a)} vs {sorted(b)}")
        return
    ids = b["PartType0/ParticleIDs"][0]
    if not np.array_equal(ids, np.arange(1, len(ids) + 1)):
        failures.append(f"{label}: ParticleIDs not 1..N in file order")
    differ = []
    for k, (data, crc, chunks, fletcher) in b.items():
        if crc is not None and int(crc) != zlib.crc32(data.astype(data.dtype.newbyteorder("<")).tobytes()):
            failures.append(f"{label}: {k}: CRC32 attribute {int(crc)} is not the CRC-32 of its bytes")
        if (data.shape, data.dtype, chunks, fletcher) != (a[k][0].shape, a[k][0].dtype, a[k][2], a[k][3]):
            failures.append(f"{label}: {k}: shape, type, chunks or filter differ from one rank's")
        elif data.tobytes() != a[k][0].tobytes():
            differ.append(k)
    if bitwise and differ:
        failures.append(f"{label}: datasets not byte for byte one rank's: {differ}")
    print(f"{label}: same layout, ParticleIDs and CRC-32s; "
          f"{'byte for byte the same datasets' if not differ else 'bytes differ in ' + str(len(differ)) + ' datasets'}"
          f"{' (asserted)' if bitwise else ''}")


def same_on_ranks(spmode, mpiexec, tmp, name, case, tol, *extra, ranks=(1, 2, 3)):
    for k in ranks:
        run(spmode, mpiexec, k, case, os.path.join(tmp, f"{name}{k}"), "--set", "output.count=1", *extra)
    for k in ranks[1:]:
        compare(f"{name} 1 vs {k} ranks", os.path.join(tmp, f"{name}1/snap_0001.h5"),
                os.path.join(tmp, f"{name}{k}/snap_0001.h5"), tol)
        compare_timeseries(f"{name} 1 vs {k} ranks", os.path.join(tmp, f"{name}1"), os.path.join(tmp, f"{name}{k}"),
                           tol)
        if tol == SAME_STEPS:
            same_file(f"{name} 1 vs {k} ranks, file", os.path.join(tmp, f"{name}1/snap_0001.h5"),
                      os.path.join(tmp, f"{name}{k}/snap_0001.h5"), SAME_STEPS == 0.0)


def restart_on_other_ranks(spmode, mpiexec, tmp):
    # 2 ranks to the first of two outputs, then 3 ranks and 1 rank from that snapshot on:
    # the same final state and time series as one rank straight through (the leapfrog
    # resumes from its cache). On 3 ranks each reads the positions and then a third of the
    # rows of the state and the cache (docs/parallel.md, "Restart").
    straight, split = os.path.join(tmp, "rs1"), os.path.join(tmp, "rs2")
    lf = ("--set", "integrator.method=leapfrog", "--set", "output.count=2")
    run(spmode, mpiexec, 1, OT, straight, *lf)
    run(spmode, mpiexec, 2, OT, split, *lf)
    os.remove(os.path.join(split, "snap_0002.h5"))
    for k in (3, 1):
        out = os.path.join(tmp, f"rs2to{k}")
        shutil.copytree(split, out)
        run(spmode, mpiexec, k, OT, out, *lf, "--restart", os.path.join(out, "snap_0001.h5"))
        compare(f"restart 2 -> {k} ranks vs 1 rank", os.path.join(straight, "snap_0002.h5"),
                os.path.join(out, "snap_0002.h5"), ROUND_OFF)
        compare_timeseries(f"restart 2 -> {k} ranks vs 1 rank", straight, out, ROUND_OFF, counters=False)
    damaged_restart(spmode, mpiexec, tmp, os.path.join(split, "snap_0001.h5"))


def damaged_restart(spmode, mpiexec, tmp, snapshot):
    # One velocity of the last particle changed in a copy, its chunk's Fletcher-32
    # rewritten by HDF5 but not the dataset's CRC32 attribute: the ranks' checksum shares
    # of /Restart/State no longer add up, so a restart on 2 ranks is refused, naming the
    # dataset; the rank that read the row (the last, in index order) alone could not tell.
    out = os.path.join(tmp, "rs_damaged")
    os.makedirs(out)
    copy = os.path.join(out, "snap_0001.h5")
    shutil.copy(snapshot, copy)
    with h5py.File(copy, "r+") as f:
        n = 48 * 48
        f["Restart/State"][2 * n + 3 * n - 1] += 1e-3  # 2D: positions (2n), then velocities (3n)
    err = run(spmode, mpiexec, 2, OT, out, "--set", "integrator.method=leapfrog", "--set", "output.count=2",
              "--restart", copy, status=1)
    if "dataset /Restart/State: checksum mismatch" not in err:
        failures.append(f"damaged restart on 2 ranks: no checksum mismatch named: {err[-2000:]}")
    else:
        print("damaged restart on 2 ranks: refused, /Restart/State's checksum mismatch named")


def failure_on_ranks(spmode, mpiexec, tmp):
    # A fixed step above the Courant limit fails at the first step on every rank alike:
    # exit status 1, the reason once (rank 0), and last_good.h5 with every particle, with
    # the output's snapshot (copied) and without (written from the gathered state).
    for snapshots in ("true", "false"):
        out = os.path.join(tmp, f"fail_{snapshots}")
        err = run(spmode, mpiexec, 3, OT, out, "--set", "integrator.method=leapfrog", "--set",
                  "integrator.fixed_dt=0.05", "--set", "output.count=1", "--set", f"output.snapshots={snapshots}",
                  status=1)
        if err.count("STEP_ABOVE_COURANT_LIMIT") != 1:
            failures.append(f"failure (snapshots={snapshots}): the reason is not printed once: {err}")
        ids, _ = particles(os.path.join(out, "last_good.h5"))
        if not np.array_equal(ids, np.arange(1, 48 * 48 + 1)):
            failures.append(f"failure (snapshots={snapshots}): last_good.h5 lacks particles")


def failed_write_on_ranks(spmode, mpiexec, tmp):
    # A snapshot write that fails (the file size limit, RLIMIT_FSIZE with SIGXFSZ ignored,
    # plays a full disk; set in each rank only, below the second snapshot's size, above
    # the first's) ends the run with status 1 and a message naming the file; the first
    # snapshot stays whole (its CRC-32s right) and nothing of the second remains, not even
    # its temporary. TCP between the ranks: the limit would also refuse Open MPI's
    # shared-memory segment files.
    sizes = [os.path.getsize(os.path.join(tmp, f"leapfrog1/snap_000{i}.h5")) for i in (0, 1)]
    limit_kib = (sizes[0] + sizes[1]) // 2 // 1024
    out = os.path.join(tmp, "full_disk")
    args = " ".join([spmode, "run", *OT, "--set", "integrator.method=leapfrog", "--set", "output.count=1",
                     "--out", out, "--no-progress"])
    cmd = [mpiexec, "--allow-run-as-root", "--oversubscribe", "--mca", "btl", "self,tcp", "-np", "2",
           "-x", "OMP_NUM_THREADS=1", "-x", "OMP_WAIT_POLICY=passive", "bash", "-c",
           f"trap '' XFSZ; ulimit -f {limit_kib}; exec {args}"]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    files = sorted(os.listdir(out)) if os.path.isdir(out) else []
    if r.returncode == 0 or "snap_0001.h5" not in r.stderr:
        failures.append(f"failed write: status {r.returncode}, no message naming snap_0001.h5: {r.stderr[-2000:]}")
    if "snap_0001.h5" in files or "snap_0001.h5.tmp" in files or "snap_0000.h5" not in files:
        failures.append(f"failed write: the folder holds {files}")
        return
    before = len(failures)
    same_file("failed write: the first snapshot", os.path.join(tmp, "leapfrog1/snap_0000.h5"),
              os.path.join(out, "snap_0000.h5"), False)
    if len(failures) == before:
        print(f"failed write on 2 ranks (limit {limit_kib} KiB): status {r.returncode}, folder {files}")


def largest_tensile_stress(path):
    # max over the particles of B^2/2 - P (the gas pressure): sigma where it is positive.
    with h5py.File(path, "r") as f:
        b, p = np.array(f["PartType0/MagneticField"]), np.array(f["PartType0/Pressure"])
    return float(np.max(0.5 * np.sum(b * b, axis=1) - p))


def max_stress_on_ranks(spmode, mpiexec, tmp):
    # max_stress's sigma, the largest tensile stress over all particles, is reduced over
    # the ranks between SPM's two stages (docs/parallel.md, "Halo"): the same answers as
    # one rank. sigma > 0 is reached: B^2/2 - P of the snapshots (the fields of an
    # evaluation at their states) is positive somewhere at the start and at the end, and
    # the run differs from one without the fix.
    lf = ("--set", "integrator.method=leapfrog")
    same_on_ranks(spmode, mpiexec, tmp, "max_stress_leapfrog", BL, SAME_STEPS, *lf, *MAX_STRESS, ranks=(1, 2))
    run(spmode, mpiexec, 1, BL, os.path.join(tmp, "no_stress_fix"), "--set", "output.count=1", *lf)
    fixed = os.path.join(tmp, "max_stress_leapfrog1")
    sigma = [largest_tensile_stress(os.path.join(fixed, f"snap_000{i}.h5")) for i in (0, 1)]
    _, a = particles(os.path.join(fixed, "snap_0001.h5"))
    _, b = particles(os.path.join(tmp, "no_stress_fix", "snap_0001.h5"))
    changed = float(np.max(np.abs(a["Velocities"] - b["Velocities"])))
    print(f"max_stress: largest B^2/2 - P = {sigma[0]:.6g} at the start, {sigma[1]:.6g} at the end; "
          f"largest |v| change against no fix {changed:.3g}")
    if not (sigma[0] > 0 and sigma[1] > 0 and changed > 0):
        failures.append(f"max_stress: sigma not reached or without effect: {sigma}, {changed}")
    # The resistivity switch's one-stage halo cannot reduce it: refused on 2 ranks, once, by name.
    err = run(spmode, mpiexec, 2, OT, os.path.join(tmp, "max_stress_switch"), *MAX_STRESS, "--set",
              "physics.resistivity_switch=true", status=1)
    if err.count('physics.stress_fix = "max_stress" with physics.resistivity_switch = true is not available on 2 '
                 'MPI ranks') != 1:
        failures.append(f"max_stress with the switch on 2 ranks: not refused once by name: {err}")


def main(spmode, mpiexec):
    with tempfile.TemporaryDirectory() as tmp:
        same_on_ranks(spmode, mpiexec, tmp, "leapfrog", OT, SAME_STEPS, "--set", "integrator.method=leapfrog")
        same_on_ranks(spmode, mpiexec, tmp, "erk_fixed", OT, SAME_STEPS, "--set", "integrator.fixed_dt=0.002")
        same_on_ranks(spmode, mpiexec, tmp, "erk", OT, ADAPTIVE)
        same_on_ranks(spmode, mpiexec, tmp, "cvode", OT, ADAPTIVE, "--set", "integrator.method=cvode",
                      ranks=(1, 2))
        same_on_ranks(spmode, mpiexec, tmp, "gspm_leapfrog", BW, SAME_STEPS, "--set", "integrator.method=leapfrog")
        # The resistivity switch reads its neighbours' B = (B/rho) rho: a third support of halo.
        same_on_ranks(spmode, mpiexec, tmp, "switch_leapfrog", OT, SAME_STEPS, "--set", "integrator.method=leapfrog",
                      "--set", "physics.resistivity_switch=true", ranks=(1, 2))
        same_on_ranks(spmode, mpiexec, tmp, "cleaning_leapfrog", DP, SAME_STEPS, "--set", "integrator.method=leapfrog",
                      ranks=(1, 3))
        # A cleaning wave faster than the signal speed (c_h = 3 c_f) sets the Courant limit.
        same_on_ranks(spmode, mpiexec, tmp, "fast_cleaning_leapfrog", DP, SAME_STEPS, "--set",
                      "integrator.method=leapfrog", "--set", "physics.cleaning_speed=3", ranks=(1, 2))
        # The viscosity switch's alpha is a state block: the ghosts' come in their derived records.
        same_on_ranks(spmode, mpiexec, tmp, "viscosity_switch_leapfrog", OT, SAME_STEPS, "--set",
                      "integrator.method=leapfrog", "--set", "physics.viscosity_switch=true", ranks=(1, 2))
        # The halo's second stage overlapped with the forces of the particles with no ghost
        # neighbour (non-blocking messages to each of 2 peers).
        same_on_ranks(spmode, mpiexec, tmp, "overlap_leapfrog", OT, SAME_STEPS, "--set", "integrator.method=leapfrog",
                      "--set", "parallel.overlap=true", ranks=(1, 3))
        restart_on_other_ranks(spmode, mpiexec, tmp)
        failure_on_ranks(spmode, mpiexec, tmp)
        failed_write_on_ranks(spmode, mpiexec, tmp)
        max_stress_on_ranks(spmode, mpiexec, tmp)
    return report("mpi same answers ok")


def report(ok_line):
    """Prints the failures, or ok_line when there are none; returns the exit status."""
    for f in failures:
        print("FAILED:", f)
    if failures:
        return 1
    print(ok_line)
    return 0


def command_line(main, doc):
    """Runs main(SPMODE, MPIEXEC) from the command line, or prints doc."""
    if len(sys.argv) != 3:
        print(doc)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))


if __name__ == "__main__":
    command_line(main, __doc__)
