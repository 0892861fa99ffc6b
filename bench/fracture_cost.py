#!/usr/bin/env python3
"""What a static fracture costs, per run directory (result.json, force_displacement.csv): the particles, the
break events in all and up to the peak force, the equilibria solved, the solve's wall time, and
that time per equilibrium and per event. Issue 33's question for the beams beyond reach: how the
cost per event and the events to the peak grow with N.

    /usr/bin/python3 bench/fracture_cost.py RUN_DIR [RUN_DIR ...]

A sweep's directory stands for its cases (every case*/ in it). Prints one Markdown table row per
run, with the mean of each size (by particle count) below.
"""
import csv
import glob
import json
import os
import sys


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def run_dirs(args):
    out = []
    for a in args:
        cases = sorted(glob.glob(os.path.join(a, "case*", "result.json")))
        out += [os.path.dirname(c) for c in cases] if cases else [a]
    return out


def cost(d):
    r = json.load(open(os.path.join(d, "result.json")))
    if "break_events" not in r:
        raise SystemExit(f"{d}/result.json: not a static run with bond failure (no break_events)")
    # The events before the peak on the traced path: the break_events column of the first
    # equilibrium at the peak force (force_displacement.csv is in the order traced).
    fd = rows(os.path.join(d, "force_displacement.csv"))
    f = [float(x["F_upper_N"]) for x in fd]
    to_peak = int(fd[f.index(max(f))]["break_events"])
    n = r["particles_held_max"] if r.get("processes", 1) == 1 else None
    wall = r["solve_wall_time_s"]
    eq = r["equilibria"]
    ev = r["break_events"]
    return {
        "dir": d, "N": n, "events": ev, "to_peak": to_peak, "equilibria": eq,
        "reused": r.get("equilibria_reused", 0), "wall": wall, "newton": r["newton_iterations"],
        "per_eq": wall / eq if eq else float("nan"), "per_event": wall / ev if ev else float("nan"),
        "sigma_f": r["flexural_strength_Pa"] * 1e-6, "processes": r.get("processes", 1),
    }


def main(args):
    cs = [cost(d) for d in run_dirs(args)]
    print("| run | particles | processes | events | events to the peak | equilibria | Newton | "
          "solve wall (s) | s per equilibrium | s per event | sigma_f (MPa) |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for c in cs:
        print(f"| {c['dir']} | {c['N'] or '?'} | {c['processes']} | {c['events']} | {c['to_peak']} | "
              f"{c['equilibria']} | {c['newton']} | {c['wall']:.1f} | {c['per_eq']:.3f} | "
              f"{c['per_event']:.2f} | {c['sigma_f']:.2f} |")
    sizes = sorted({c["N"] for c in cs if c["N"]})
    if len(cs) > 1:
        print()
        print("| particles | runs | mean events to the peak | mean s per equilibrium | mean s per event |")
        print("| --- | --- | --- | --- | --- |")
        for n in sizes:
            g = [c for c in cs if c["N"] == n]
            m = lambda k: sum(c[k] for c in g) / len(g)
            print(f"| {n} | {len(g)} | {m('to_peak'):.1f} | {m('per_eq'):.3f} | {m('per_event'):.2f} |")


if __name__ == "__main__":
    if len(sys.argv) < 2:
        raise SystemExit(__doc__)
    main(sys.argv[1:])
