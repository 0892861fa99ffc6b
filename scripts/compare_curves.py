#!/usr/bin/python3
"""Compares the force-displacement curves of two `flexdem bend` runs of the same beam, typically
an explicit run (many noisy records) and a quasi-static one (few exact increments).

    /usr/bin/python3 scripts/compare_curves.py EXPLICIT_DIR STATIC_DIR [--halfwidth 0.25e-6]

For every record of the second run inside its fit window (result.json's fit_window_m), the first run's records within +-halfwidth of that displacement are fitted by a
straight line (which averages out the explicit run's ringing) and evaluated there. Prints one line
per point with the relative difference, then the largest |difference| / F, and E of both runs.
"""
import argparse
import csv
import json
import sys

import numpy as np


def curve(run_dir):
    with open(f"{run_dir}/force_displacement.csv") as f:
        rows = list(csv.DictReader(f))
    return np.array([(float(r["dz_m"]), float(r["F_upper_N"])) for r in rows])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("reference", help="run whose records are fitted locally (the explicit run)")
    ap.add_argument("other", help="run whose records are compared (the static run)")
    ap.add_argument("--halfwidth", type=float, default=0.25e-6,
                    help="half-width of the local fit window [m] (default 0.25e-6)")
    a = ap.parse_args()
    res_ref = json.load(open(f"{a.reference}/result.json"))
    res = json.load(open(f"{a.other}/result.json"))
    ref, oth = curve(a.reference), curve(a.other)
    dz_max = max(oth[:, 0])
    lo, hi = res.get("fit_window_m", [0.3 * dz_max, dz_max])
    worst = 0.0
    for dz, f in oth:
        if dz < lo * (1 - 1e-9) or dz > hi * (1 + 1e-9):
            continue
        near = np.abs(ref[:, 0] - dz) < a.halfwidth
        if near.sum() < 3:
            print(f"dz {dz * 1e6:.4g} um: fewer than 3 records of {a.reference} within "
                  f"{a.halfwidth:g} m", file=sys.stderr)
            return 1
        c = np.polyfit(ref[near, 0], ref[near, 1], 1)
        f_ref = np.polyval(c, dz)
        d = (f - f_ref) / f_ref
        worst = max(worst, abs(d))
        print(f"dz {dz * 1e6:8.4f} um  F {f * 1e3:9.4f} mN  reference (local fit) "
              f"{f_ref * 1e3:9.4f} mN  difference {d * 100:+.3f} %")
    print(f"largest |difference| / F: {worst * 100:.3f} %")
    print(f"E: {res_ref['E_Pa'] / 1e9:.5g} GPa ({a.reference}), {res['E_Pa'] / 1e9:.5g} GPa "
          f"({a.other}), ratio {res['E_Pa'] / res_ref['E_Pa']:.5f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
