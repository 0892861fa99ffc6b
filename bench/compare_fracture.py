#!/usr/bin/env python3
"""Compares a static run to fracture with an explicit one of the same beam (issue 33's check:
the same first bond, first_break_m within 1 %, F_max within 2 %, the bonds broken at the peak
within 10 %), from their output directories:

    /usr/bin/python3 bench/compare_fracture.py STATIC_DIR EXPLICIT_DIR

The explicit run's peak is read where it is quasi-static: up to the run-through, the first record
after the first break whose kinetic energy exceeds 0.01 of the elastic (docs/bending.md's bound
for a quasi-static record), and from the force on the lower supports. Those stand still; the
upper one is driven at constant speed, and the beam under it answers a break with an inertial
spike of the upper force (with local damping, which resists every acceleration, by up to 15 %),
which the lower supports do not see. The upper force's largest value before the run-through is
printed beside it.
"""
import csv
import json
import sys


def rows(path):
    with open(path) as f:
        return list(csv.DictReader(line for line in f if not line.startswith("#")))


def main(static_dir, explicit_dir):
    st, ex = rows(f"{static_dir}/force_displacement.csv"), rows(f"{explicit_dir}/force_displacement.csv")
    sb, eb = rows(f"{static_dir}/breaks.csv"), rows(f"{explicit_dir}/breaks.csv")
    sr = json.load(open(f"{static_dir}/result.json"))

    # Static: every row is an equilibrium, the upper and lower forces are the same.
    fs = [float(r["F_upper_N"]) for r in st]
    k = max(range(len(fs)), key=fs.__getitem__)
    s_peak, s_dz, s_nb = fs[k], float(st[k]["dz_m"]), int(float(st[k]["broken_bonds"]))

    lower = [c for c in ex[0] if c.startswith("lower") and c.endswith("_fz_N")]
    fl = [-sum(float(r[c]) for c in lower) for r in ex]
    fu = [float(r["F_upper_N"]) for r in ex]
    nb = [int(float(r["broken_bonds"])) for r in ex]
    ke = [float(r["kinetic_J"]) / float(r["elastic_J"]) if float(r["elastic_J"]) > 0 else 0 for r in ex]
    end = next((i for i in range(len(ex)) if nb[i] > 0 and ke[i] > 0.01), len(ex))
    j = max(range(end), key=fl.__getitem__)
    e_peak, e_dz, e_nb = fl[j], float(ex[j]["dz_m"]), nb[j]

    def pct(a, b):
        return 100.0 * (a / b - 1.0)

    s_first, e_first = (sb[0]["id_i"], sb[0]["id_j"]), (eb[0]["id_i"], eb[0]["id_j"])
    s_fb = sr["first_break_m"]
    e_fb = json.load(open(f"{explicit_dir}/result.json"))["first_break_m"]
    print(f"first broken bond: static {s_first[0]}-{s_first[1]} at {s_fb * 1e6:.4f} um, "
          f"explicit {e_first[0]}-{e_first[1]} at {e_fb * 1e6:.4f} um "
          f"({'the same bond' if s_first == e_first else 'NOT the same bond'}, {pct(e_fb, s_fb):+.3f} %)")
    print(f"peak: static {s_peak * 1e3:.3f} mN at {s_dz * 1e6:.4f} um with {s_nb} bonds broken; "
          f"explicit (lower supports, quasi-static part up to {float(ex[end - 1]['dz_m']) * 1e6:.4f} um) "
          f"{e_peak * 1e3:.3f} mN at {e_dz * 1e6:.4f} um with {e_nb} broken: F_max {pct(e_peak, s_peak):+.2f} %, "
          f"bonds at the peak {pct(e_nb, s_nb):+.1f} %")
    er = json.load(open(f"{explicit_dir}/result.json"))
    print(f"explicit upper-support force: largest recorded {max(fu[:end]) * 1e3:.3f} mN before the "
          f"run-through, {max(fu) * 1e3:.3f} mN in all; step by step {er['F_max_N'] * 1e3:.3f} mN "
          f"(result.json F_max_N)")
    common = {(r["id_i"], r["id_j"]) for r in sb[:s_nb]} & {(r["id_i"], r["id_j"]) for r in eb[:e_nb]}
    print(f"bonds broken by both up to their peaks: {len(common)} (static {s_nb}, explicit {e_nb})")
    print(f"at the end: static {sr['n_broken_bonds']} bonds broken, explicit {nb[-1]}")


if __name__ == "__main__":
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    main(sys.argv[1], sys.argv[2])
