#!/usr/bin/env python3
"""The cost model of docs/parallel.md ("A model at 1e9 particles"): a 3D run of N particles
on P ranks, each rank a cube of N/P particles on a lattice of spacing 1 (h = hfact), the
halo a shell `margin` spacings thick around it (the margin of src/parallel/
mpi_distributed_rhs.cpp: hops x support x hfact x (1 + skin)). Prints, per scheme of the
exchange, the ghosts per rank and their fraction, the bytes a rank receives per RHS
evaluation (a state row of 10 doubles: x, v, B, u; with two stages also h, rho, Omega), the
peers each rank talks to, and the replicated memory of the current start-up (every rank
builds the whole scene: the state row, mass and h0 of every particle) and of a restart
(every rank reads every position). An output replicates nothing: its diagnostics are
reduced over the ranks and its snapshot written collectively. The exchanges: one stage of
whole rows, 2 supports and a skin of half that (SPM before the two stages), 3 supports
(GSPM, the resistivity switch); two stages (SPM now): 1 support and a skin of one.

    python3 tools/parallel_model.py [N] [P]        defaults 1e9 1000"""
import sys

N = float(sys.argv[1]) if len(sys.argv) > 1 else 1e9
P = float(sys.argv[2]) if len(sys.argv) > 2 else 1000
support, hfact = 2.0, 1.2
side = (N / P) ** (1 / 3)  # particles along a rank's cube
print(f"N = {N:.3g} particles on P = {P:.0f} ranks: {N / P:.3g} per rank, a cube {side:.1f} spacings wide")
print("exchange                               margin  ghosts/rank  ghost fraction  MB/RHS/rank  peers")
# name, hops, skin (a fraction of the reach), doubles a ghost per evaluation
exchanges = (("one stage, 2 supports (SPM before)", 2, 0.5, 10),
             ("one stage, 3 supports (GSPM, switch)", 3, 0.5, 10),
             ("now: two stages, 1 support (SPM)", 1, 1.0, 13),
             ("two stages, a skin of half a support", 1, 0.5, 13))
for name, hops, skin, doubles in exchanges:
    m = hops * support * hfact * (1 + skin)
    ghosts = (side + 2 * m) ** 3 - side ** 3
    print(f"{name:38s} {m:6.2f}  {ghosts:11.3g}  {ghosts / side ** 3:14.3f}  {ghosts * doubles * 8 / 1e6:11.1f}  {26:5d}")
row_bytes = 10 * 8
scene_bytes = row_bytes + 2 * 8  # the state row, mass and h0
print(f"replicated at start (the whole scene on every rank): {N * scene_bytes / 1e9:.0f} GB per rank")
print(f"restart: every position on every rank {N * 3 * 8 / 1e9:.0f} GB, then its share of the rows of the state and "
      f"two derivatives {3 * N / P * row_bytes / 1e6:.0f} MB")
