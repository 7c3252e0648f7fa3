#!/usr/bin/env python3
"""RMS of each velocity component in every snapshot of a run: shows motion the initial
condition did not have (e.g. v_y growing under a planar pulse along x, a lattice
instability; docs/dispersion.md "3D lattices").
Usage: /usr/bin/python3 tools/velocity_rms.py DIR
"""
import sys

import numpy as np

from snapshots import read, snapshot_files


def main():
    if len(sys.argv) != 2:
        sys.exit(__doc__)
    files = snapshot_files(sys.argv[1])
    if not files:
        sys.exit(f"velocity_rms: no snap_NNNN.h5 in {sys.argv[1]}")
    print("time,rms_vx,rms_vy,rms_vz")
    for path in files:
        s = read(path)
        rms = np.sqrt((s["Velocities"] ** 2).mean(axis=0))
        print(f"{s['time']:.6g},{rms[0]:.4g},{rms[1]:.4g},{rms[2]:.4g}")


if __name__ == "__main__":
    main()
