#!/usr/bin/python3
"""Plots of a `flexdem sweep` run (docs/sweep.md).

Usage: /usr/bin/python3 scripts/plot_sweep.py DIR

Reads DIR/sweep.csv and the force_displacement.csv of every case that finished, and writes into
DIR:
  force_displacement_all.png  F_tot against dz, one curve per case
  E_vs_<key>.png              E (with the fit's standard error) against each swept key; with two
                              or more swept keys, one line per combination of the others. For a
                              single numeric key the least-squares line is drawn too.
  weibull.png                 with bond failure on (DIR/weibull.json): the Weibull probability
                              plot of the flexural strengths, ln ln(1/(1 - P_f)) against ln sigma_f
                              with P_f = (rank - 0.5)/N, and the maximum-likelihood line
"""
import json
import csv
import math
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import plot_common  # noqa: E402  (scripts/plot_common.py)

FIXED = {"case", "dir", "E_Pa", "E_std_err_Pa", "E_voigt_Pa", "fit_r2", "slope_N_per_m",
         "kinetic_to_elastic_max", "quasi_static", "test", "a_over_L", "v_load_m_per_s",
         "kn_N_per_m3", "kt_N_per_m3", "dt_s", "density_scale", "steps", "wall_time_s", "status",
         "F_max_N", "flexural_strength_Pa", "strain_at_peak", "n_broken_bonds",
         "work_of_fracture_J_per_m2"}

# How a swept key reads on an axis: label, factor from SI.
AXES = {"bond.kn": ("bond stiffness $k_n$ (N/m$^3$)", 1.0),
        "test.a": ("support distance $a$ (mm)", 1e3),
        "test.v_load": ("loading speed $v$ (mm/s)", 1e3),
        "bond.radius": ("bond radius $r_b$ (µm)", 1e6),
        "test.span": ("span $L$ (mm)", 1e3),
        "test.dz_max": ("final displacement (µm)", 1e6)}


def fail(msg):
    plot_common.fail("plot_sweep.py", msg)


def read_rows(d):
    path = os.path.join(d, "sweep.csv")
    if not os.path.exists(path):
        fail(f"missing {path} (is this a flexdem sweep output directory?)")
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows:
        fail(f"{path} holds no cases")
    keys = [k for k in rows[0].keys() if k not in FIXED and not k.endswith("_SI")]
    return rows, keys


def label(row, keys):
    return ", ".join(f"{k.split('.')[-1]} = {row[k]}" for k in keys)


style = plot_common.style


def main():
    if len(sys.argv) != 2:
        fail("usage: plot_sweep.py DIR")
    d = sys.argv[1]
    rows, keys = read_rows(d)
    ok = [r for r in rows if r["status"] == "ok"]
    if not ok:
        fail("no case of the sweep has finished yet")
    plt.rcParams.update({"font.size": 11, "figure.dpi": 200})

    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    for r in ok:
        fd = os.path.join(d, r["dir"], "force_displacement.csv")
        if not os.path.exists(fd):
            continue
        data = np.atleast_1d(np.genfromtxt(fd, delimiter=",", names=True))
        ax.plot(data["dz_m"] * 1e6, data["F_upper_N"], lw=1.3, label=label(r, keys))
    style(ax, "displacement of the upper support(s) $d_z$ (µm)", "force $F_{tot}$ (N)",
          "Force against displacement, every case")
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = os.path.join(d, "force_displacement_all.png")
    fig.savefig(out)
    plt.close(fig)
    print(f"wrote {out}")

    for key in keys:
        others = [k for k in keys if k != key]
        groups = {}
        for r in ok:
            groups.setdefault(tuple(r[k] for k in others), []).append(r)
        axis_label, factor = AXES.get(key, (key, 1.0))
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        numeric = all(r[key + "_SI"] not in ("", "nan") and math.isfinite(float(r[key + "_SI"]))
                      for r in ok)
        for g, members in groups.items():
            if numeric:
                x = np.array([float(r[key + "_SI"]) for r in members]) * factor
            else:
                x = np.arange(len(members))
            e = np.array([float(r["E_Pa"]) for r in members]) * 1e-9
            err = np.array([float(r["E_std_err_Pa"]) for r in members]) * 1e-9
            order = np.argsort(x)
            name = ", ".join(f"{k.split('.')[-1]} = {v}" for k, v in zip(others, g)) or "flexdem"
            ax.errorbar(x[order], e[order], yerr=err[order], marker="o", capsize=3, lw=1.3,
                        label=name)
            if not numeric:
                ax.set_xticks(x, [members[i][key] for i in range(len(members))])
            if numeric and not others and len(x) >= 2 and np.ptp(x) > 0:
                p = np.polyfit(x, e, 1)
                xs = np.linspace(x.min(), x.max(), 50)
                ax.plot(xs, np.polyval(p, xs), "k--", lw=0.9,
                        label=f"least squares: E = {p[0]:.4g}·x + {p[1]:.3g} GPa")
        style(ax, axis_label, "modulus of elasticity $E$ (GPa)", f"E against {key}")
        if key == "bond.kn":
            ax.ticklabel_format(axis="x", style="sci", scilimits=(0, 0))
        lows = [float(r["E_Pa"]) * 1e-9 for r in ok]
        ax.set_ylim(bottom=min(0.0, 1.1 * min(lows)))  # from zero, unless a case went negative
        ax.legend(fontsize=8)
        fig.tight_layout()
        out = os.path.join(d, "E_vs_" + key.replace(".", "_").replace("[", "").replace("]", "")
                           + ".png")
        fig.savefig(out)
        plt.close(fig)
        print(f"wrote {out}")
    weibull_plot(d)


def weibull_plot(d):
    path = os.path.join(d, "weibull.json")
    if not os.path.exists(path):
        return
    with open(path) as f:
        w = json.load(f)
    s = np.sort(np.array(w["strengths_Pa"]))
    if s.size < 2:
        return
    n = s.size
    p = (np.arange(1, n + 1) - 0.5) / n
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    ax.plot(np.log(s * 1e-6), np.log(np.log(1 / (1 - p))), "o", label=f"{n} specimens")
    if "m" in w:
        m, s0 = w["m"], w["sigma0_Pa"] * 1e-6
        xs = np.linspace(np.log(s.min() * 1e-6) - 0.05, np.log(s.max() * 1e-6) + 0.05, 50)
        ax.plot(xs, m * (xs - np.log(s0)), "k--", lw=1,
                label=(f"ML fit: m = {m:.3g} [{w['m_lower']:.3g}, {w['m_upper']:.3g}], "
                       f"$\\sigma_0$ = {s0:.4g} MPa [{w['sigma0_lower_Pa'] * 1e-6:.4g}, "
                       f"{w['sigma0_upper_Pa'] * 1e-6:.4g}]"))
    style(ax, r"ln($\sigma_f$ / MPa)", r"ln ln(1/(1 $-$ $P_f$))",
          "Weibull plot of the flexural strength (90 % bounds)")
    ax.legend(fontsize=8)
    fig.tight_layout()
    out = os.path.join(d, "weibull.png")
    fig.savefig(out)
    plt.close(fig)
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
