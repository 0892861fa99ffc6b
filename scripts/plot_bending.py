#!/usr/bin/python3
"""Plots of a `flexdem bend` run (docs/bending.md).

Usage: /usr/bin/python3 scripts/plot_bending.py DIR [--magnify M]

Reads DIR/result.json, DIR/force_displacement.csv, DIR/force_network.csv and the last particle
snapshot of DIR/particles.pvd, and writes into DIR:
  force_displacement.png  F_tot against dz with the fitted line and its window
  stress_strain.png       flexural stress against flexural strain
  force_network.png       compressive force per cell along x for the three zones
  positions_xz.png        particle centres in the x-z plane before and during loading, the
                          displacement magnified M times (default: so the largest is 2 diameters)
  crack_path.png          with bond failure on (DIR/breaks.csv): the broken bonds in the x-z
                          plane, coloured by the step at which they broke (docs/failure.md), or
                          by the break event of a static run (docs/static-fracture.md)
With bond failure on, force_displacement.png also marks the peak force and the first break.
"""
import argparse
import json
import os
import sys
import xml.etree.ElementTree as ET

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import plot_common  # noqa: E402  (scripts/plot_common.py)


def fail(msg):
    plot_common.fail("plot_bending.py", msg)


def read_csv(path):
    if not os.path.exists(path):
        fail(f"missing {path}")
    data = np.genfromtxt(path, delimiter=",", names=True)
    if data.size == 0:
        fail(f"{path} holds no rows")
    return np.atleast_1d(data)


style = plot_common.style


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir")
    ap.add_argument("--magnify", type=float, default=0.0)
    args = ap.parse_args()
    d = args.dir
    rpath = os.path.join(d, "result.json")
    if not os.path.exists(rpath):
        fail(f"missing {rpath} (is this a flexdem bend output directory?)")
    with open(rpath) as f:
        res = json.load(f)
    plt.rcParams.update({"font.size": 11, "figure.dpi": 200})

    fd = read_csv(os.path.join(d, "force_displacement.csv"))
    dz = fd["dz_m"] * 1e6
    F = fd["F_upper_N"]
    lo, hi = (v * 1e6 for v in res["fit_window_m"])
    fig, ax = plt.subplots(figsize=(6, 4))
    static = res.get("solver") == "static"
    traced = static and "break_events" in fd.dtype.names
    if traced:
        # A static run to fracture (docs/static-fracture.md): the equilibrium path in the order it
        # was traced, the break events on it, and the snap-back branch apart.
        ax.plot(dz, F * 1e3, lw=1.0, color="tab:blue", label="equilibrium path")
        back = fd["snap_back"] > 0
        if back.any():
            ax.plot(dz[back], F[back] * 1e3, ".", ms=3, color="tab:purple",
                    label=f"snap-back branch ({int(back.sum())} points)")
        at = fd["point"] == 1
        if at.any():
            ax.plot(dz[at], F[at] * 1e3, "x", ms=3.5, color="tab:red", mew=0.8,
                    label=f"break events ({int(at.sum())})")
    else:
        ax.plot(dz, F * 1e3, lw=1.2, label="simulation")
    # The same least-squares line as flexdem's fit, over the same window.
    win = (dz >= lo * (1 - 1e-9)) & (dz <= hi * (1 + 1e-9))
    first_break = res.get("first_break_m")
    if first_break is not None:  # with failure on, E is fitted before the first break
        win &= dz < first_break * 1e6
        hi = min(hi, first_break * 1e6)
    if res.get("E_Pa") is not None and win.sum() >= 2:
        slope, intercept = np.polyfit(dz[win], F[win], 1)
        xs = np.array([max(lo, dz[win].min()), hi])
        ax.plot(xs, (slope * xs + intercept) * 1e3, "r--", lw=1.5,
                label=f"fit: E = {res['E_Pa'] * 1e-9:.3g} GPa, r$^2$ = {res['fit_r2']:.4f}")
        ax.axvspan(lo, hi, color="0.9", zorder=0, label="fit window")
    if "F_max_N" in res:
        ax.plot([res["dz_at_F_max_m"] * 1e6], [res["F_max_N"] * 1e3], "kv", ms=7,
                label=f"peak: {res['F_max_N'] * 1e3:.3g} mN, "
                      f"$\\sigma_f$ = {res['flexural_strength_Pa'] * 1e-6:.3g} MPa")
    if first_break is not None:
        ax.axvline(first_break * 1e6, color="tab:orange", lw=1, ls=":",
                   label=f"first break ({res['n_broken_bonds']} broken in all)")
    # A static solve has no loading speed: it says how it was solved instead.
    how = (f"quasi-static ({res.get('linear_solver', 'static')})" if static
           else f"v = {res['v_load_m_per_s'] * 1e3:g} mm/s")
    style(ax, r"displacement $dz$ [µm]", r"force $F_\mathrm{tot}$ [mN]",
          f"{res['test']} bending, {how}, kn = {res['kn_N_per_m3']:.3g} N/m³")
    ax.legend(fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "force_displacement.png"))
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 4))
    ax.plot(fd["flexural_strain"] * 1e3, fd["flexural_stress_Pa"] * 1e-6, lw=1.2)
    style(ax, r"flexural strain $\varepsilon$ [‰]", r"flexural stress $\sigma$ [MPa]",
          "flexural stress against strain")
    fig.tight_layout()
    fig.savefig(os.path.join(d, "stress_strain.png"))
    plt.close(fig)

    net = np.atleast_1d(np.genfromtxt(os.path.join(d, "force_network.csv"), delimiter=",",
                                      names=True))
    if net.size == 0:
        fail(f"{os.path.join(d, 'force_network.csv')} holds no rows")
    last = net["dz_m"].max()
    sel = net[net["dz_m"] == last]
    fig, ax = plt.subplots(figsize=(7, 4))
    for zone, colour in (("upper", "tab:red"), ("middle", "tab:gray"), ("lower", "tab:blue")):
        ax.plot(sel["x_centre_m"] * 1e3, sel[f"{zone}_N"] * 1e3, "o-", ms=3, color=colour,
                label=f"{zone} zone")
    ax.axhline(0, color="k", lw=0.6)
    style(ax, "x [mm]", "compressive force per cell [mN]",
          f"force network at dz = {last * 1e6:.3g} µm (compression > 0)")
    ax.legend(fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(d, "force_network.png"))
    plt.close(fig)

    pvd = os.path.join(d, "particles.pvd")
    if os.path.exists(pvd):
        try:
            import vtk
            from vtk.util.numpy_support import vtk_to_numpy
        except ImportError:
            fail("python3-vtk9 is needed for positions_xz.png (scripts/install-deps installs it)")
        files = [e.get("file") for e in ET.parse(pvd).getroot().iter("DataSet")]
        reader = vtk.vtkXMLPolyDataReader()
        reader.SetFileName(os.path.join(d, files[-1]))
        reader.Update()
        poly = reader.GetOutput()
        pts = vtk_to_numpy(poly.GetPoints().GetData())
        disp = vtk_to_numpy(poly.GetPointData().GetArray("displacement_xz_m"))
        rad = vtk_to_numpy(poly.GetPointData().GetArray("radius"))
        before = pts - disp
        umax = np.abs(disp).max()
        mag = args.magnify if args.magnify > 0 else (4 * rad.mean() / umax if umax > 0 else 1.0)
        during = before + mag * disp
        fig, ax = plt.subplots(figsize=(8, 3))
        ax.scatter(before[:, 0] * 1e3, before[:, 2] * 1e3, s=0.5, color="0.7", label="before")
        ax.scatter(during[:, 0] * 1e3, during[:, 2] * 1e3, s=0.5, color="tab:blue",
                   label=f"during, displacement x {mag:.3g}")
        ax.set_aspect("equal")
        style(ax, "x [mm]", "z [mm]", "particle centres in the x-z plane")
        ax.legend(fontsize=8, markerscale=10, loc="upper right")
        fig.tight_layout()
        fig.savefig(os.path.join(d, "positions_xz.png"))
        plt.close(fig)
    bpath = os.path.join(d, "breaks.csv")
    wrote_crack = False
    if os.path.exists(bpath):
        br = np.genfromtxt(bpath, delimiter=",", names=True, dtype=None, encoding="utf-8")
        br = np.atleast_1d(br)
        fig, ax = plt.subplots(figsize=(10, 3.6))
        L, h = res["span_m"] * 1e3, res["h_m"] * 1e3
        ax.plot([-L / 2, L / 2, L / 2, -L / 2, -L / 2], [-h / 2, -h / 2, h / 2, h / 2, -h / 2],
                color="0.6", lw=0.8, label="span x nominal height")
        if br.size > 0 and "x_m" in br.dtype.names:
            sc = None
            # A static run's breaks are ordered by their event (the load level can fall between
            # events, on the snap-back branch); an explicit run's by the step.
            key, what = ("event", "break event") if "event" in br.dtype.names else ("step", "step of the break")
            for mode, marker in (("tension", "o"), ("shear", "^")):
                sel = br[br["mode"] == mode]
                if sel.size == 0:
                    continue
                sc = ax.scatter(sel["x_m"] * 1e3, sel["z_m"] * 1e3, c=sel[key], s=10,
                                marker=marker, cmap="viridis", vmin=br[key].min(),
                                vmax=br[key].max(), label=f"{mode} ({sel.size})")
            if sc is not None:
                fig.colorbar(sc, ax=ax, label=what, fraction=0.04, pad=0.01)
        # True aspect for a short beam; a long one is stretched in z to show the crack.
        stretch = max(1.0, (L / h) / 4.0)
        ax.set_aspect(stretch)
        ax.set_ylim(-0.75 * h, 0.75 * h)
        title = f"broken bonds ({br.size}): the crack path"
        if stretch > 1:
            title += f" (z stretched {stretch:.1f} times)"
        style(ax, "x [mm]", "z [mm]", title)
        ax.legend(fontsize=8, loc="upper right", ncol=3)
        fig.tight_layout()
        fig.savefig(os.path.join(d, "crack_path.png"))
        plt.close(fig)
        wrote_crack = True
    print(f"plot_bending.py: wrote force_displacement.png, stress_strain.png, force_network.png"
          f"{', positions_xz.png' if os.path.exists(pvd) else ''}"
          f"{', crack_path.png' if wrote_crack else ''} in {d}")


if __name__ == "__main__":
    main()
