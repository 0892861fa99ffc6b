#!/usr/bin/python3
"""Bonded coordination against the distance from the nearest face (the wall layers).

Usage: /usr/bin/python3 examples/structure-study/layers.py OUT.png LABEL=SPECIMEN.state ...

Each SPECIMEN.state is a flexdem state file with a `box_m` meta entry (as `flexdem generate`
writes it). For every particle the distance of its centre from the nearest of the six faces of
the nominal box is binned in quarters of d50,3; the mean number of bonds per particle of each bin
is plotted, with the particle count per bin, and printed as a table (the evidence of
examples/structure-study/README.md, "Why 63,281 bonds cannot be reached").
"""

import sys

import numpy as np


def read_state(path):
    """(positions [n, 3] m, radii [n] m, ids [n], bond id pairs [m, 2], box [3] m)."""
    try:
        with open(path, encoding="utf-8") as f:
            lines = f.read().split("\n")
    except OSError as e:
        sys.exit(f"layers.py: error: {path}: cannot read: {e.strerror}")
    box = None
    i = 0
    while i < len(lines) and not lines[i].startswith("particles "):
        if lines[i].startswith("meta box_m "):
            box = np.array([float(v) for v in lines[i].split()[2].split(",")])
        i += 1
    if box is None or i == len(lines):
        sys.exit(f"layers.py: error: {path}: no 'meta box_m' or no particles section")
    n = int(lines[i].split()[1])
    head = lines[i + 1].split()
    rows = np.array([[float(v) for v in l.split()] for l in lines[i + 2:i + 2 + n]])
    col = {h: k for k, h in enumerate(head)}
    x = rows[:, [col["x"], col["y"], col["z"]]]
    r = rows[:, col["radius"]]
    ids = rows[:, col["id"]].astype(np.int64)
    j = i + 2 + n
    while not lines[j].startswith("bonds "):
        j += 1
    m = int(lines[j].split()[1])
    bonds = np.array([[int(v) for v in l.split()[:2]] for l in lines[j + 2:j + 2 + m]],
                     dtype=np.int64).reshape(-1, 2)
    return x, r, ids, bonds, box


def main():
    if len(sys.argv) < 3 or any("=" not in a for a in sys.argv[2:]):
        sys.exit("usage: layers.py OUT.png LABEL=SPECIMEN.state ...")
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    fig, ax = plt.subplots(figsize=(6.5, 4), constrained_layout=True)
    for arg in sys.argv[2:]:
        label, path = arg.split("=", 1)
        x, r, ids, bonds, box = read_state(path)
        index = {v: k for k, v in enumerate(ids)}
        cn = np.zeros(len(r))
        for a, b in bonds:
            cn[index[a]] += 1
            cn[index[b]] += 1
        dist = np.min(0.5 * box[None, :] - np.abs(x), axis=1)
        d = 2 * r
        order = np.argsort(d)
        mass = np.cumsum(d[order] ** 3)
        d50 = d[order][np.searchsorted(mass, 0.5 * mass[-1])]
        edges = np.arange(0, dist.max() + 0.25 * d50, 0.25 * d50)
        k = np.digitize(dist, edges) - 1
        centres, means = [], []
        print(f"{label} ({path}): {len(r)} particles, {len(bonds)} bonds, d50,3 = "
              f"{d50 * 1e6:.2f} um")
        print("  distance from the nearest face [um] | particles | mean CN")
        for b in range(len(edges) - 1):
            sel = k == b
            if sel.sum() == 0:
                continue
            print(f"  {edges[b] * 1e6:6.1f}-{edges[b + 1] * 1e6:6.1f} | {sel.sum():5d} | "
                  f"{cn[sel].mean():.2f}")
            if sel.sum() >= 20:
                centres.append(0.5 * (edges[b] + edges[b + 1]) / d50)
                means.append(cn[sel].mean())
        ax.plot(centres, means, "o-", ms=3, label=f"{label}: CN {2 * len(bonds) / len(r):.2f}")
    ax.axhline(2 * 63281 / 9500, color="k", ls="--", lw=1, label="study: CN 13.32")
    ax.set_xlabel("distance of the centre from the nearest face / $d_{50,3}$ (bins of 1/4)")
    ax.set_ylabel("bonds per particle (CN)")
    ax.set_title("Bonded coordination across the wall layers")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.savefig(sys.argv[1], dpi=200)


if __name__ == "__main__":
    main()
