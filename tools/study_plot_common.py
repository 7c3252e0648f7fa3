"""What the study figure scripts (tools/plot_study_*.py) share: the non-interactive
matplotlib backend, CSV rows as dicts, and the arguments DIR (the study's output folder)
and --fig FIGDIR (where the PNG goes)."""
import argparse
import csv

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402,F401  (re-exported for the scripts)


def load(path):
    with open(path) as f:
        return list(csv.DictReader(f))


def study_args(default_dir):
    ap = argparse.ArgumentParser()
    ap.add_argument("dir", nargs="?", default=default_dir)
    ap.add_argument("--fig", default="docs/figures")
    return ap.parse_args()
