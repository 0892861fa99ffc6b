#!/usr/bin/python3
"""Tables and plots of the structure study (examples/structure-study/README.md).

Usage: /usr/bin/python3 examples/structure-study/collect.py STUDY_DIR [OUT_DIR]

STUDY_DIR holds one folder per variant, each written by `flexdem generate` (summary.json), and,
for the variants that were bent, a folder bend_<variant> written by `flexdem bend`
(result.json); run_study.sh makes them. Writes into OUT_DIR (default: STUDY_DIR):
  structure_table.md   one row per variant: bonds, CN overall/inner/surface, bulk and overall
                       density, fabric, largest overlap, generation time, E_voigt and E
  e_vs_structure.png   E against n_bonds and against the inner CN, with least-squares lines
and prints the fits (E per 1,000 bonds, E per unit of inner CN) over the quasi-static runs.
"""

import json
import os
import sys

PROG = "collect.py"


def fail(msg):
    print(f"{PROG}: error: {msg}", file=sys.stderr)
    sys.exit(1)


def load(path):
    try:
        with open(path, encoding="utf-8") as f:
            return json.load(f)
    except OSError as e:
        fail(f"{path}: cannot read: {e.strerror}")
    except json.JSONDecodeError as e:
        fail(f"{path}: not JSON: {e}")


def voigt_from_info(state):
    """E_voigt along x [Pa] as `flexdem info` prints it, for summaries written before
    summary.json carried E_voigt_x_Pa (the binary: $FLEXDEM or build/release/flexdem)."""
    import re
    import subprocess
    here = os.path.dirname(os.path.abspath(__file__))
    binary = os.environ.get("FLEXDEM", os.path.join(here, "..", "..", "build", "release",
                                                    "flexdem"))
    try:
        out = subprocess.run([binary, "info", state], capture_output=True, text=True,
                             check=True).stdout
    except (OSError, subprocess.CalledProcessError):
        return None
    m = re.search(r"E_voigt = ([0-9.eE+-]+) GPa", out)
    return float(m.group(1)) * 1e9 if m else None


def fit(xs, ys):
    """Least-squares line y = a + b x: (a, b, standard error of b)."""
    n = len(xs)
    mx, my = sum(xs) / n, sum(ys) / n
    sxx = sum((x - mx) ** 2 for x in xs)
    sxy = sum((x - mx) * (y - my) for x, y in zip(xs, ys))
    b = sxy / sxx
    a = my - b * mx
    res = sum((y - a - b * x) ** 2 for x, y in zip(xs, ys))
    se = (res / (n - 2) / sxx) ** 0.5 if n > 2 else float("nan")
    return a, b, se


def main():
    if len(sys.argv) not in (2, 3):
        fail("usage: collect.py STUDY_DIR [OUT_DIR]")
    study = sys.argv[1]
    out = sys.argv[2] if len(sys.argv) == 3 else study
    if not os.path.isdir(study):
        fail(f"{study}: not a directory")
    rows = []
    for name in sorted(os.listdir(study)):
        s_path = os.path.join(study, name, "summary.json")
        if name.startswith("bend_") or not os.path.isfile(s_path):
            continue
        s = load(s_path)
        r_path = os.path.join(study, "bend_" + name, "result.json")
        r = load(r_path) if os.path.isfile(r_path) else None
        rows.append((name, s, r))
    if not rows:
        fail(f"{study}: no variant folder with a summary.json")

    lines = ["| variant | procedure | walls | bonds | CN | CN inner | CN surface | bulk density "
             "| overall | fabric xx, yy, zz | max overlap / r | bonding gap [um] "
             "| stage A: shell pairs, overlap / r, wall / r | time [s] | E_voigt [GPa] "
             "| E [GPa] |",
             "| --- | --- | --- | ---: | ---: | ---: | ---: | ---: | ---: | --- | ---: | ---: "
             "| --- | ---: | ---: | ---: |"]
    for name, s, r in rows:
        fab = ", ".join(f"{v:.3f}" for v in s["fabric_xx_yy_zz"])
        ev_pa = r["E_voigt_Pa"] if r else s.get("E_voigt_x_Pa")
        if ev_pa is None:
            ev_pa = voigt_from_info(os.path.join(study, name, "specimen.state"))
        ev = f"{ev_pa * 1e-9:.2f}" if ev_pa else ""
        e = f"{r['E_Pa'] * 1e-9:.2f} ± {r['E_std_err_Pa'] * 1e-9:.2f}" if r else ""
        sa = (f"{s['stage_a_contact_pairs']:,}, {s['stage_a_max_overlap_rel']:.2f}, "
              f"{s['stage_a_max_wall_penetration_rel']:.2f}"
              if s.get("stage_a_contact_pairs", 0) > 0 else "")
        lines.append(
            f"| {name} | {s.get('procedure', '')} | {s.get('walls', '')} | {s['n_bonds']:,} | "
            f"{s['coordination_number']:.2f} | {s['coordination_number_inner']:.2f} | "
            f"{s['coordination_number_surface']:.2f} | {s['packing_density_bulk']:.4f} | "
            f"{s['packing_density_overall']:.4f} | {fab} | {s['max_physical_overlap_rel']:.1e} | "
            f"{s.get('bond_max_gap_m', 12e-6) * 1e6:.2f} | {sa} | {s['wall_time_s']:.0f} | {ev} | "
            f"{e} |")
    table = "\n".join(lines) + "\n"
    with open(os.path.join(out, "structure_table.md"), "w", encoding="utf-8") as f:
        f.write(table)
    print(table)

    # The fits use the quasi-static runs only (result.json "quasi_static": kinetic/elastic below
    # 0.01 over the fit window, docs/bending.md); the others are plotted as open circles.
    bent_all = [(n, s, r) for n, s, r in rows if r]
    bent = [(n, s, r) for n, s, r in bent_all if r.get("quasi_static", True)]
    others = [(n, s, r) for n, s, r in bent_all if not r.get("quasi_static", True)]
    if others:
        print("not quasi-static, left out of the fits: " + ", ".join(
            f"{n} (kinetic/elastic {r['kinetic_to_elastic_max']:.3g})" for n, _, r in others))
    if len(bent) < 2:
        print(f"{PROG}: fewer than two quasi-static bent variants: no fit, no plot")
        return
    nb = [s["n_bonds"] / 1000 for _, s, _ in bent]
    cn = [s["coordination_number_inner"] for _, s, _ in bent]
    e = [r["E_Pa"] * 1e-9 for _, _, r in bent]
    a1, b1, se1 = fit(nb, e)
    a2, b2, se2 = fit(cn, e)
    print(f"over {len(bent)} quasi-static bent specimens:")
    print(f"E = {a1:.2f} GPa + {b1:.3f} GPa per 1,000 bonds (standard error {se1:.3f})")
    print(f"E = {a2:.2f} GPa + {b2:.3f} GPa per unit of inner CN (standard error {se2:.3f})")

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(1, 2, figsize=(9, 3.6), constrained_layout=True)
    for k, (xs, a, b, lab) in enumerate(((nb, a1, b1, "bonds [thousands]"),
                                          (cn, a2, b2, "inner coordination number"))):
        ax[k].plot(xs, e, "o", color="C0", label="quasi-static")
        for (name, _, _), x, y in zip(bent, xs, e):
            ax[k].annotate(name, (x, y), textcoords="offset points", xytext=(4, 4), fontsize=7)
        if others:
            key = "n_bonds" if k == 0 else "coordination_number_inner"
            scale = 1e-3 if k == 0 else 1.0
            ox = [s[key] * scale for _, s, _ in others]
            oy = [r["E_Pa"] * 1e-9 for _, _, r in others]
            ax[k].plot(ox, oy, "o", mfc="none", color="C3", label="not quasi-static (not fitted)")
            for (name, _, _), x, y in zip(others, ox, oy):
                ax[k].annotate(name, (x, y), textcoords="offset points", xytext=(4, -10),
                               fontsize=7, color="C3")
        lo, hi = min(xs), max(xs)
        ax[k].plot([lo, hi], [a + b * lo, a + b * hi], "-", color="C1",
                   label=f"fit: {b:.3g} GPa per unit")
        ax[k].set_xlabel(lab)
        ax[k].set_ylabel("E, 3-point bending [GPa]")
        ax[k].legend(fontsize=8)
        ax[k].grid(alpha=0.3)
        ax[k].margins(x=0.15, y=0.1)
    fig.suptitle("Reference specimen variants: modulus against structure")
    fig.savefig(os.path.join(out, "e_vs_structure.png"), dpi=200)


if __name__ == "__main__":
    main()
