#!/usr/bin/env python3
"""Compares two spmode output directories dataset by dataset: every numeric dataset of every
.h5 file (snapshots, last_good.h5, restart blocks), matched by file and dataset name.

    python3 tools/compare_snapshots.py DIR_A DIR_B

Prints how many files and datasets were compared, how many differ, and the largest
difference relative to the dataset's largest |value| (with the dataset it is in): 0 means
bit for bit the same. Exits 1 if the two directories do not hold the same files, datasets
and shapes."""
import glob
import os
import sys

import h5py
import numpy as np


def datasets(path):
    out = {}
    with h5py.File(path, "r") as f:
        f.visititems(lambda name, obj: out.__setitem__(name, np.array(obj))
                     if isinstance(obj, h5py.Dataset) and obj.dtype.kind in "fiu" else None)
    return out


def main(a_dir, b_dir):
    names = sorted(os.path.basename(p) for p in glob.glob(os.path.join(a_dir, "*.h5")))
    if not names or names != sorted(os.path.basename(p) for p in glob.glob(os.path.join(b_dir, "*.h5"))):
        print(f"compare_snapshots: {a_dir} and {b_dir} do not hold the same .h5 files")
        return 1
    compared = differing = 0
    worst, where = 0.0, ""
    for name in names:
        a, b = datasets(os.path.join(a_dir, name)), datasets(os.path.join(b_dir, name))
        if a.keys() != b.keys():
            print(f"compare_snapshots: {name}: the datasets differ")
            return 1
        for key in sorted(a):
            x, y = a[key], b[key]
            if x.shape != y.shape:
                print(f"compare_snapshots: {name}:{key}: shapes {x.shape} and {y.shape}")
                return 1
            compared += 1
            if x.dtype == y.dtype and x.tobytes() == y.tobytes():  # bitwise: NaN and -0 too
                continue
            differing += 1
            xf, yf = x.astype(float), y.astype(float)
            both_nan = np.isnan(xf) & np.isnan(yf)
            diff = np.where(both_nan, 0.0, np.abs(xf - yf))  # NaN where only one is NaN
            scale = float(np.nanmax(np.abs(xf))) if xf.size and not np.all(np.isnan(xf)) else 1.0
            rel = float("inf") if np.any(np.isnan(diff)) else float(np.max(diff)) / (scale or 1.0)
            if rel > worst:
                worst, where = rel, f"{name}:{key}"
    print(f"{len(names)} files, {compared} datasets, {differing} differ; "
          f"largest difference / largest |value|: {worst:.3g}" + (f" ({where})" if where else ""))
    return 0


if __name__ == "__main__":
    if len(sys.argv) != 3:
        print(__doc__)
        sys.exit(2)
    sys.exit(main(sys.argv[1], sys.argv[2]))
