"""Reading spmode snapshots (GADGET-layout HDF5) and their resolved case, for the plot scripts."""
import glob
import os
import tomllib

import h5py
import numpy as np


def snapshot_files(directory):
    return sorted(glob.glob(os.path.join(directory, "snap_[0-9]*.h5")))


def read(path):
    """Returns a dict: time, dim, case (the resolved case as a dict) and the /PartType0 arrays."""
    with h5py.File(path, "r") as f:
        header = f["Header"].attrs
        case = header["Case"]
        if isinstance(case, bytes):
            case = case.decode()
        out = {"time": float(header["Time"]), "dim": int(header["Dimension"]),
               "case": tomllib.loads(case)}
        for name, data in f["PartType0"].items():
            out[name] = np.array(data)
    return out


def pulse_exact(x, t, case):
    """d'Alembert solution v_x = [v0(x - c t) + v0(x + c t)] / 2 of the Iwasaki pulse."""
    scene, physics = case["scene"], case["physics"]
    lo, hi = scene["box_min"][0], scene["box_max"][0]
    length = hi - lo
    dx = length / scene["n"]
    width = scene["pulse"]["width"] * physics["hfact"] * dx
    amp, c = scene["pulse"]["amplitude"], physics["cs"]

    def v0(s):
        return sum(amp * np.exp(-((s + k * length) / width) ** 2) for k in range(-2, 3))

    return 0.5 * (v0(x - c * t) + v0(x + c * t))
