#!/usr/bin/python3
"""Plot of a `flexdem compress` run (docs/compression.md).

Usage: /usr/bin/python3 scripts/plot_compression.py DIR

Reads DIR/result.json and DIR/stress_strain.csv and writes DIR/stress_strain.png: the stress
against the extensometer (gauge) strain and against the nominal (grip) strain, with the fitted
line over the fit window and E in the legend.
"""
import json
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import plot_common  # noqa: E402  (scripts/plot_common.py)


def fail(msg):
    plot_common.fail("plot_compression.py", msg)


def main(argv):
    if len(argv) != 2:
        fail("usage: plot_compression.py DIR")
    d = argv[1]
    csv_path, res_path = os.path.join(d, "stress_strain.csv"), os.path.join(d, "result.json")
    for p in (csv_path, res_path):
        if not os.path.exists(p):
            fail(f"missing {p}")
    data = np.genfromtxt(csv_path, delimiter=",", names=True)
    if data.size < 2:
        fail(f"{csv_path}: fewer than two recorded points")
    with open(res_path, encoding="utf-8") as f:
        res = json.load(f)
    eps_g, eps_n, sig = data["strain_gauge"], data["strain_nominal"], data["stress_Pa"]
    lo, hi = res["fit_window"]
    smax = res["strain_max"]
    inside = (eps_n >= lo * smax * (1 - 1e-9)) & (eps_n <= hi * smax * (1 + 1e-9))
    fig, ax = plt.subplots(figsize=(6, 4.2))
    ax.plot(eps_g * 1e3, sig * 1e-6, "-", color="C0", label="gauge (extensometer) strain")
    ax.plot(eps_n * 1e3, sig * 1e-6, "--", color="C1", label="nominal (grip) strain")
    if res.get("E_Pa") is not None and inside.sum() >= 2:
        E = res["E_Pa"]
        x = eps_g[inside]
        b = np.mean(sig[inside] - E * x)
        xs = np.array([x.min(), x.max()])
        ax.plot(xs * 1e3, (E * xs + b) * 1e-6, "k-", lw=2.5, alpha=0.35,
                label=f"fit: E = {E * 1e-9:.4g} GPa (r² = {res['fit_r2']:.5f})")
    ax.set_xlabel(f"{res['test']} strain [‰]")
    ax.set_ylabel(f"{res['test']} stress [MPa]")
    ax.set_title(f"uniaxial {res['test']} along x")
    ax.grid(alpha=0.3)
    ax.legend(loc="upper left", fontsize=8)
    fig.tight_layout()
    out = os.path.join(d, "stress_strain.png")
    fig.savefig(out, dpi=150)
    print(f"plot_compression.py: wrote {out}")


if __name__ == "__main__":
    main(sys.argv)
