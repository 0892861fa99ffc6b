#!/usr/bin/python3
"""The size-effect table and plot (README.md) from the sweeps of geometrically similar beams.

    /usr/bin/python3 examples/size-effect/collect.py OUTDIR WEIBULL_DIR SWEEP_DIR [SWEEP_DIR ...]

WEIBULL_DIR is the sweep whose weibull.json gives the Weibull modulus m (the 30 reference beams
of examples/fracture/weibull-static.toml); each SWEEP_DIR is a `flexdem sweep` (or a single
`flexdem bend` output directory) of one beam size. For each size: the beam's nominal volume
between the lower supports V = L w h, its effective volume in 3-point bending
V_eff = V / (2 (m + 1)^2) (Weibull's weakest link for a rectangular beam; ASTM C1683), and the
flexural strengths of its runs. Weibull's prediction, sigma_f proportional to V_eff^(-1/m), is
drawn through the mean strength of the smallest size. Writes OUTDIR/size_effect.md and
OUTDIR/size_effect.png.
"""
import csv
import json
import math
import os
import sys


def results_of(path):
    """The result.json dicts of a sweep directory (its cases) or of one bend directory."""
    one = os.path.join(path, "result.json")
    if os.path.exists(one):
        return [json.load(open(one))]
    out = []
    sweep = os.path.join(path, "sweep.csv")
    if not os.path.exists(sweep):
        sys.exit(f"collect.py: {path} holds neither result.json nor sweep.csv")
    for row in csv.DictReader(open(sweep)):
        if row.get("status", "ok") != "ok":
            continue
        r = os.path.join(path, row["dir"], "result.json")
        if os.path.exists(r):
            out.append(json.load(open(r)))
    return out


def main():
    if len(sys.argv) < 4:
        sys.exit(__doc__)
    out_dir, weibull_dir, sweeps = sys.argv[1], sys.argv[2], sys.argv[3:]
    wpath = os.path.join(weibull_dir, "weibull.json")
    if not os.path.exists(wpath):
        sys.exit(f"collect.py: {wpath} is missing: give the sweep whose Weibull fit sets m "
                 "(flexdem sweep examples/fracture/weibull-static.toml -o DIR writes it)")
    w = json.load(open(wpath))
    m = w["m"]
    rows = []
    for path in sweeps:
        res = [r for r in results_of(path) if r.get("flexural_strength_Pa") is not None]
        if not res:
            sys.exit(f"collect.py: no fracture results in {path}")
        V = res[0]["span_m"] * res[0]["w_m"] * res[0]["h_m"]
        s = [r["flexural_strength_Pa"] for r in res]
        mean = sum(s) / len(s)
        sd = math.sqrt(sum((x - mean) ** 2 for x in s) / (len(s) - 1)) if len(s) > 1 else float("nan")
        rows.append({"dir": path, "n": len(s), "V": V, "V_eff": V / (2 * (m + 1) ** 2),
                     "mean": mean, "sd": sd, "strengths": s,
                     "broken": sum(r["n_broken_bonds"] for r in res) / len(res)})
    rows.sort(key=lambda r: r["V"])
    ref = rows[0]
    os.makedirs(out_dir, exist_ok=True)
    lines = ["# Size effect in 3-point bending", "",
             f"Weibull modulus m = {m:.3g} (from {weibull_dir}, {w['n']} specimens); "
             "V = L w h between the lower supports, V_eff = V / (2 (m + 1)^2); prediction "
             "sigma_f(V_eff) = sigma_f,ref (V_eff / V_eff,ref)^(-1/m) through the smallest size.", "",
             "| sweep | runs | V (mm³) | V_eff (mm³) | σ_f mean (MPa) | σ_f sd (MPa) | Weibull prediction (MPa) | broken bonds (mean) |",
             "| --- | --- | --- | --- | --- | --- | --- | --- |"]
    for r in rows:
        pred = ref["mean"] * (r["V_eff"] / ref["V_eff"]) ** (-1.0 / m)
        r["pred"] = pred
        lines.append(f"| {r['dir']} | {r['n']} | {r['V'] * 1e9:.4g} | {r['V_eff'] * 1e9:.4g} | "
                     f"{r['mean'] * 1e-6:.4g} | {r['sd'] * 1e-6:.3g} | {pred * 1e-6:.4g} | {r['broken']:.0f} |")
    if len({r["V"] for r in rows}) >= 2:
        # The exponent the data show: a least-squares line of log sigma_f against log V_eff.
        xs = [math.log(r["V_eff"]) for r in rows]
        ys = [math.log(r["mean"]) for r in rows]
        xm, ym = sum(xs) / len(xs), sum(ys) / len(ys)
        slope = sum((x - xm) * (y - ym) for x, y in zip(xs, ys)) / sum((x - xm) ** 2 for x in xs)
        lines += ["", f"Fitted: sigma_f proportional to V_eff^{slope:.4g} over the sizes "
                      f"(Weibull's weakest link: -1/m = {-1.0 / m:.4g})."]
    open(os.path.join(out_dir, "size_effect.md"), "w").write("\n".join(lines) + "\n")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        sys.exit("collect.py: matplotlib is needed for the plot (scripts/install-deps installs it)")
    fig, ax = plt.subplots(figsize=(6, 4))
    for r in rows:
        ax.plot([r["V_eff"] * 1e9] * r["n"], [x * 1e-6 for x in r["strengths"]], ".", color="0.6", ms=4)
    ax.errorbar([r["V_eff"] * 1e9 for r in rows], [r["mean"] * 1e-6 for r in rows],
                yerr=[r["sd"] * 1e-6 if r["n"] > 1 else 0 for r in rows], fmt="o", color="tab:blue",
                capsize=3, label="flexural strength, mean ± sd")
    vs = [rows[0]["V_eff"] * 1e9 * 0.8, rows[-1]["V_eff"] * 1e9 * 1.25]
    ax.plot(vs, [ref["mean"] * 1e-6 * (v / (ref["V_eff"] * 1e9)) ** (-1.0 / m) for v in vs], "r--",
            label=f"Weibull weakest link, m = {m:.3g}")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel(r"effective volume $V_\mathrm{eff}$ [mm³]")
    ax.set_ylabel(r"flexural strength $\sigma_f$ [MPa]")
    ax.set_title("size effect, 3-point bending, static fracture")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=9)
    fig.tight_layout()
    fig.savefig(os.path.join(out_dir, "size_effect.png"), dpi=150)
    print(f"collect.py: wrote {out_dir}/size_effect.md and size_effect.png")


if __name__ == "__main__":
    main()
