#!/usr/bin/python3
"""Plots of a generated specimen: size distribution and size segregation.

Usage: /usr/bin/python3 scripts/plot_specimen.py DIR

DIR must contain `specimen.state` (flexdem state file, docs/file-formats.md) and may contain
`summary.json`. Writes into DIR:
  psd.png            cumulative number and mass distributions Q0(d), Q3(d), d10,3/d50,3/d90,3
  diameter_vs_z.png  particle diameter against height z, with a running mean
  diameter_vs_x.png  particle diameter against length x, with a running mean
See docs/specimen-plots.md. Exits with status 1 and a message on stderr when an input is missing
or malformed.
"""

import json
import math
import os

import plot_common  # scripts/plot_common.py

PROG = "plot_specimen.py"
PARTICLE_COLUMNS = ("id x y z vx vy vz wx wy wz qw qx qy qz radius contact_radius inv_mass "
                    "inv_inertia material motion").split()

InputError = plot_common.InputError


def read_particles(path):
    """Returns (x, y, z, radius) lists in m from the particles section of a state file."""
    try:
        with open(path, "r", encoding="utf-8") as f:
            lines = f.read().split("\n")
    except OSError as e:
        raise InputError(f"{path}: cannot read: {e.strerror}")
    except UnicodeDecodeError:
        raise InputError(f"{path}: not a text file")

    def where(i):
        return f"{path}:{i + 1}"

    if not lines or not lines[0].rstrip("\r").strip().startswith("flexdem-state"):
        raise InputError(f"{path}:1: not a flexdem state file (first line must be "
                         f"'flexdem-state <version>')")
    magic = lines[0].split()
    # Versions 1 to 3 differ in the bond sections only (docs/file-formats.md), which are not read.
    if len(magic) != 2 or magic[1] not in ("1", "2", "3"):
        raise InputError(f"{path}:1: unsupported state file version "
                         f"'{' '.join(magic[1:])}' (this script reads versions 1 to 3)")
    i = 1
    n = None
    while i < len(lines):
        s = lines[i].strip()
        if s and not s.startswith("#") and s.split()[0] == "particles":
            parts = s.split()
            if len(parts) != 2 or not parts[1].isdigit():
                raise InputError(f"{where(i)}: malformed 'particles <N>' line: {s!r}")
            n = int(parts[1])
            i += 1
            break
        i += 1
    if n is None:
        raise InputError(f"{path}: no 'particles <N>' section")

    def next_content(i):
        while i < len(lines):
            s = lines[i].strip()
            if s and not s.startswith("#"):
                return i, s
            i += 1
        return i, None

    i, header = next_content(i)
    if header is None:
        raise InputError(f"{path}: unexpected end of file: expected the particle header row")
    cols = header.split()
    if cols != PARTICLE_COLUMNS:
        raise InputError(f"{where(i)}: particle header row must be '{' '.join(PARTICLE_COLUMNS)}', "
                         f"got '{header}'")
    ix, iy, iz, ir = (cols.index(c) for c in ("x", "y", "z", "radius"))
    x, y, z, r = [], [], [], []
    i += 1
    for k in range(n):
        i, row = next_content(i)
        if row is None:
            raise InputError(f"{path}:{i}: unexpected end of file (truncated?): expected {n} "
                             f"particle rows, found {k}")
        f = row.split()
        if len(f) != len(cols):
            raise InputError(f"{where(i)}: particle row has {len(f)} columns, expected {len(cols)}")
        try:
            vals = [float(f[j]) for j in (ix, iy, iz, ir)]
        except ValueError:
            raise InputError(f"{where(i)}: malformed number in particle row: {row!r}")
        if not all(math.isfinite(v) for v in vals):
            raise InputError(f"{where(i)}: non-finite number in particle row")
        if vals[3] <= 0:
            raise InputError(f"{where(i)}: radius must be positive, got {f[ir]}")
        x.append(vals[0])
        y.append(vals[1])
        z.append(vals[2])
        r.append(vals[3])
        i += 1
    i, nxt = next_content(i)
    if nxt is None or nxt.split()[0] != "bonds":
        raise InputError(f"{path}:{i + 1}: expected 'bonds <M>' after {n} particle rows "
                         f"(count does not match the rows?)")
    if n == 0:
        raise InputError(f"{path}: the state holds no particles")
    return x, y, z, r


def read_summary(path):
    if not os.path.exists(path):
        return {}
    try:
        with open(path, "r", encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, ValueError) as e:
        raise InputError(f"{path}: not valid JSON: {e}")
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object at the top level")
    return data


def weighted_quantile(d_sorted, w, q):
    """Same convention as flexdem::specimen::mass_quantile: particle i at (W_<i + w_i/2) / W,
    linear interpolation between, clamped outside."""
    import numpy as np
    cum = np.cumsum(w)
    pos = (cum - 0.5 * w) / cum[-1]
    return float(np.interp(q, pos, d_sorted))


def running_mean(pos, val, window):
    """Centred running mean of val over `window` consecutive particles sorted by pos."""
    import numpy as np
    order = np.argsort(pos, kind="stable")
    p, v = pos[order], val[order]
    window = max(1, min(window, len(p)))
    kernel = np.ones(window) / window
    return (np.convolve(p, kernel, mode="valid"), np.convolve(v, kernel, mode="valid"))


def main(argv):
    out_dir = plot_common.dir_argument(argv, __doc__)
    if out_dir is None:
        return 2
    state_path = os.path.join(out_dir, "specimen.state")
    if not os.path.exists(state_path):
        raise InputError(f"{state_path}: missing (the specimen state file)")
    x, y, z, r = read_particles(state_path)
    summary = read_summary(os.path.join(out_dir, "summary.json"))

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    plot_common.paper_style(plt)
    um = 1e6
    d = 2 * np.asarray(r) * um  # diameters [µm]
    x, z = np.asarray(x), np.asarray(z)
    n = len(d)

    order = np.argsort(d, kind="stable")
    ds = d[order]
    w3 = ds ** 3
    q10, q50, q90 = (weighted_quantile(ds, w3, q) for q in (0.1, 0.5, 0.9))
    d50_0 = weighted_quantile(ds, np.ones(n), 0.5)
    title = f"N = {n}"
    if "n_particles" in summary and summary["n_particles"] != n:
        title += f" (summary.json says {summary['n_particles']})"

    # ---- psd.png: cumulative distributions as step functions of the sorted diameters ----
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    Q0 = np.arange(1, n + 1) / n
    Q3 = np.cumsum(w3) / w3.sum()
    ax.step(np.r_[ds[0], ds], np.r_[0, Q0], where="post", lw=1.8, color="tab:blue",
            label=r"$Q_0(d)$ by number")
    ax.step(np.r_[ds[0], ds], np.r_[0, Q3], where="post", lw=1.8, color="tab:red",
            label=r"$Q_3(d)$ by mass")
    for q, dq, name in ((0.1, q10, "10"), (0.5, q50, "50"), (0.9, q90, "90")):
        ax.plot([dq, dq], [0, q], ls="--", lw=1, color="0.35")
        ax.plot(dq, q, "o", ms=5, color="tab:red", zorder=5)
        ax.annotate(rf"$d_{{{name},3}}$ = {dq:.2f} µm", (dq, q), xytext=(6, -12),
                    textcoords="offset points", fontsize=9)
    span = ds[-1] - ds[0]
    pad = 0.03 * span if span > 0 else 0.05 * ds[0]
    ax.set_xlim(ds[0] - pad, ds[-1] + pad)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel(r"particle diameter $d$ [µm]")
    ax.set_ylabel("cumulative fraction [–]")
    ax.set_title(f"Particle size distribution, {title}, "
                 rf"$d_{{50,0}}$ = {d50_0:.2f} µm")
    ax.legend(loc="upper left")
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "psd.png"))
    plt.close(fig)

    # ---- diameter against position ----
    window = int(min(500, max(5, n // 20)))
    d_mean = float(d.mean())

    def scatter(pos_m, axis, fname):
        extent = float(pos_m.max() - pos_m.min())
        scale, unit = (1e3, "mm") if extent >= 1e-3 else (um, "µm")
        pos = pos_m * scale
        fig, ax = plt.subplots(figsize=(6.4, 4.4))
        ax.scatter(pos, d, s=3, alpha=0.5, lw=0, color="tab:blue", label="particles",
                   rasterized=n > 20000)
        mp, md = running_mean(pos, d, window)
        ax.plot(mp, md, color="tab:red", lw=2,
                label=f"running mean ({window} particles)")
        ax.axhline(d_mean, color="0.3", ls="--", lw=1,
                   label=f"mean of all particles = {d_mean:.2f} µm")
        lo, hi = float(d.min()), float(d.max())
        span = hi - lo if hi > lo else 0.1 * hi
        ax.set_ylim(lo - 0.05 * span, hi + 0.35 * span)  # headroom for the legend
        ax.set_xlabel(f"{axis} [{unit}]")
        ax.set_ylabel(r"particle diameter $d$ [µm]")
        ax.set_title(f"Diameter against {axis}, {title}")
        ax.legend(loc="upper center", ncol=2, markerscale=3, fontsize=9)
        fig.tight_layout()
        fig.savefig(os.path.join(out_dir, fname))
        plt.close(fig)

    scatter(z, "height z", "diameter_vs_z.png")
    scatter(x, "length x", "diameter_vs_x.png")
    print(f"{PROG}: wrote psd.png, diameter_vs_z.png, diameter_vs_x.png in {out_dir} "
          f"(N = {n}, d10,3 = {q10:.3f} µm, d50,3 = {q50:.3f} µm, d90,3 = {q90:.3f} µm)")
    return 0


if __name__ == "__main__":
    plot_common.run(PROG, main)
