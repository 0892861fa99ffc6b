#!/usr/bin/python3
"""Structure figures of a generated specimen: density profiles, g(r), bonded gaps.

Usage: /usr/bin/python3 scripts/plot_structure.py DIR

DIR must contain `structure.json`, written by `flexdem generate` (docs/generator.md). Writes
into DIR:
  density_profile.png  solid fraction in slabs across the width y and across the height z
  rdf.png              radial distribution function g(r) of the bulk against r / d50,3
  bond_gaps.png        histogram of the surface gaps of the bonded pairs, in µm
See docs/specimen-plots.md. Exits with status 1 and a message on stderr when the file is missing
or malformed.
"""

import json
import math
import os

import plot_common  # scripts/plot_common.py

PROG = "plot_structure.py"

InputError = plot_common.InputError


def read_structure(path):
    if not os.path.exists(path):
        raise InputError(f"{path}: missing (written by flexdem generate)")
    try:
        with open(path, "r", encoding="utf-8") as f:
            data = json.load(f)
    except (OSError, UnicodeDecodeError, ValueError) as e:
        raise InputError(f"{path}: not valid JSON: {e}")
    if not isinstance(data, dict):
        raise InputError(f"{path}: expected a JSON object at the top level")
    return data


def field(data, path, keys, kind=float, length=None):
    """data[keys[0]][keys[1]]...: a number (kind float or int) or, with kind list, a list of
    finite numbers (of the given length)."""
    v = data
    for k in keys:
        if not isinstance(v, dict) or k not in v:
            raise InputError(f"{path}: missing key '{'.'.join(keys)}'")
        v = v[k]
    name = ".".join(keys)
    if kind is list:
        if not isinstance(v, list) or not all(isinstance(x, (int, float)) and
                                               not isinstance(x, bool) and math.isfinite(x)
                                               for x in v):
            raise InputError(f"{path}: '{name}' must be a list of finite numbers")
        if length is not None and len(v) != length:
            raise InputError(f"{path}: '{name}' has {len(v)} entries, expected {length}")
        return v
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        raise InputError(f"{path}: '{name}' must be a finite number, got {v!r}")
    return kind(v)


def main(argv):
    out_dir = plot_common.dir_argument(argv, __doc__)
    if out_dir is None:
        return 2
    path = os.path.join(out_dir, "structure.json")
    data = read_structure(path)

    d50 = field(data, path, ["d50_3_m"])
    if d50 <= 0:
        raise InputError(f"{path}: 'd50_3_m' must be positive, got {d50}")
    box = field(data, path, ["box_m"], list, 3)
    n = field(data, path, ["n_particles"], int)
    profiles = []
    for axis in ("y", "z"):
        key = f"density_profile_{axis}"
        c = field(data, path, [key, "centre_m"], list)
        phi = field(data, path, [key, "solid_fraction"], list, len(c))
        if not c:
            raise InputError(f"{path}: '{key}.centre_m' is empty")
        profiles.append((axis, c, phi, field(data, path, [key, "slab_m"])))
    r_d50 = field(data, path, ["rdf", "r_d50"], list)
    g = field(data, path, ["rdf", "g"], list, len(r_d50))
    n_centres = field(data, path, ["rdf", "n_centres"], int)
    centre_margin = field(data, path, ["rdf", "centre_margin_m"])
    edges = field(data, path, ["bond_gaps", "edges_m"], list)
    counts = field(data, path, ["bond_gaps", "counts"], list)
    if len(edges) != len(counts) + 1 or not counts:
        raise InputError(f"{path}: 'bond_gaps.edges_m' must have one entry more than "
                         f"'bond_gaps.counts' ({len(edges)} and {len(counts)})")
    gap = {k: field(data, path, ["bond_gaps", k])
           for k in ("mean_m", "q10_m", "q50_m", "q90_m", "underflow", "overflow",
                     "overlapping")}
    n_bonds = field(data, path, ["n_bonds"], int)
    inner_margin = field(data, path, ["inner_margin_m"])
    cn_inner = field(data, path, ["coordination_number_inner"])
    cn_surface = field(data, path, ["coordination_number_surface"])

    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    plot_common.paper_style(plt)
    um = 1e6
    title = f"N = {n}, $d_{{50,3}}$ = {d50 * um:.2f} µm"

    # ---- density_profile.png: one panel per axis, positions from the wall in µm ----
    fig, axes = plt.subplots(1, 2, figsize=(10.5, 4.2), sharey=True)
    for ax, (axis, c, phi, slab), side in zip(axes, profiles, box[1:]):
        pos = (np.asarray(c) + 0.5 * side) * um  # distance from the lower wall
        ax.step(np.r_[pos - 0.5 * slab * um, pos[-1] + 0.5 * slab * um],
                np.r_[phi, phi[-1]], where="post", lw=1.6, color="tab:blue",
                label=f"slabs of {slab * um:.2f} µm")
        mean = float(np.mean(phi))
        ax.axhline(mean, color="0.3", ls="--", lw=1, label=f"mean = {mean:.3f}")
        for x in (inner_margin * um, (side - inner_margin) * um):
            ax.axvline(x, color="tab:red", ls=":", lw=1.2)
        ax.plot([], [], color="tab:red", ls=":", lw=1.2,
                label=f"inner region ({inner_margin / d50:.2g} $d_{{50,3}}$ from the walls)")
        ax.set_xlim(0, side * um)
        ax.set_ylim(0, 1)
        ax.set_xlabel(f"{axis} from the wall [µm]")
        ax.set_title(f"Solid fraction across {'the width' if axis == 'y' else 'the height'} "
                     f"{axis}")
        ax.legend(loc="lower center", fontsize=9)
    axes[0].set_ylabel("solid fraction [–]")
    fig.suptitle(f"Packing density profiles, {title}", fontsize=12)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "density_profile.png"))
    plt.close(fig)

    # ---- rdf.png ----
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    if n_centres > 0:
        ax.plot(r_d50, g, lw=1.4, color="tab:blue",
                label=f"{n_centres} centres ≥ {centre_margin * um:.1f} µm from every face")
        k = int(np.argmax(g))
        ax.plot(r_d50[k], g[k], "o", ms=5, color="tab:red", zorder=5,
                label=f"highest peak: g = {g[k]:.2f} at r = {r_d50[k]:.3f} $d_{{50,3}}$")
        ax.axhline(1.0, color="0.3", ls="--", lw=1)
        ax.legend(loc="upper right", fontsize=9)
    else:
        ax.text(0.5, 0.5, f"no particle lies {centre_margin * um:.1f} µm\nfrom every face: "
                "no g(r)", ha="center", va="center", transform=ax.transAxes)
    ax.set_xlim(0, r_d50[-1] + 0.5 * (r_d50[-1] - r_d50[-2]) if len(r_d50) > 1 else 1)
    ax.set_xlabel(r"centre distance $r / d_{50,3}$ [–]")
    ax.set_ylabel(r"radial distribution $g(r)$ [–]")
    ax.set_title(f"Radial distribution function of the bulk, {title}")
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "rdf.png"))
    plt.close(fig)

    # ---- bond_gaps.png ----
    fig, ax = plt.subplots(figsize=(6.4, 4.4))
    e = np.asarray(edges) * um
    ax.bar(e[:-1], counts, width=np.diff(e), align="edge", color="tab:blue", edgecolor="white",
           lw=0.5, label=f"{n_bonds} bonds")
    for q, ls, name in ((gap["q50_m"], "--", "median"), (gap["mean_m"], "-", "mean")):
        ax.axvline(q * um, color="tab:red", ls=ls, lw=1.2, label=f"{name} = {q * um:.2f} µm")
    extra = []
    if gap["underflow"] and e[0] != 0:  # with the range starting at 0: the overlapping ones
        extra.append(f"{int(gap['underflow'])} below {e[0]:.3g} µm")
    if gap["overflow"]:
        extra.append(f"{int(gap['overflow'])} above {e[-1]:.3g} µm")
    extra.append(f"{int(gap['overlapping'])} overlapping (gap < 0)")
    ax.plot([], [], " ", label=", ".join(extra))
    ax.set_xlim(e[0], e[-1])
    ax.set_xlabel(r"surface gap $|x_j - x_i| - r_i - r_j$ [µm]")
    ax.set_ylabel("bonds per bin [–]")
    ax.set_title(f"Surface gaps of the bonded pairs, {title}")
    ax.legend(loc="upper right", fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "bond_gaps.png"))
    plt.close(fig)

    print(f"{PROG}: wrote density_profile.png, rdf.png, bond_gaps.png in {out_dir} "
          f"(CN inner {cn_inner:.3f}, surface {cn_surface:.3f}; mean bonded gap "
          f"{gap['mean_m'] * um:.3f} µm)")
    return 0


if __name__ == "__main__":
    plot_common.run(PROG, main)
