#!/usr/bin/env bash
# The fracture benchmark (bench/README.md, "Reference 3-point case to fracture"): runs
# examples/fracture/three-point.toml (the reference specimen and test, example strengths
# sigma_c = tau_c = 30 MPa with a 10 % normal spread, dt = auto) until the beam breaks through,
# and prints wall time, steps/s, E, the peak force, the flexural strength and where the time went.
# The run generates the reference specimen first (~20 s, included in the wall time). Run it on a
# quiet machine.
#   bash bench/reference_fracture.sh [OUTDIR] [--threads N]
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-runs/bench-fracture}"
shift || true
bin=./build/release/flexdem
[ -x "$bin" ] || { echo "build first: cmake --preset release && cmake --build --preset release"; exit 1; }
mkdir -p "$out"
/usr/bin/time -f "%e s wall, %M KiB peak memory" "$bin" bend examples/fracture/three-point.toml \
  -o "$out/run" --force "$@" > "$out/run.log" 2>&1
tail -1 "$out/run.log"
/usr/bin/python3 - "$out" <<'PY'
import json, sys
r = json.load(open(f"{sys.argv[1]}/run/result.json"))
st = r["stage_seconds"]; tot = r["steps_wall_time_s"]
stages = ", ".join(f"{k} {100 * s / tot:.0f} %" for k, s in st.items())
E = "n/a" if r["E_Pa"] is None else f"{r['E_Pa'] * 1e-9:.3f} GPa"
fb = "none" if r["first_break_m"] is None else f"{r['first_break_m'] * 1e6:.3f} um"
print(f"dt {r['dt_s']:.4g} s, {r['steps']} steps, wall {r['wall_time_s']:.1f} s, "
      f"{r['steps_per_s']:.0f} steps/s on {r['threads']} thread(s); E = {E}; "
      f"F_max = {r['F_max_N']:.4g} N at dz = {r['dz_at_F_max_m'] * 1e6:.3f} um; "
      f"sigma_f = {r['flexural_strength_Pa'] * 1e-6:.2f} MPa; first break at {fb}; "
      f"{r['n_broken_bonds']} bonds broken; work of fracture {r['work_of_fracture_J_per_m2']:.3g} J/m^2; "
      f"stopped by {r['stopped_by']}; kinetic/elastic (fit window) {r['kinetic_to_elastic_max']:.2g}, "
      f"to the end {r['kinetic_to_elastic_max_to_end']:.2g}")
print(f"time per stage: {stages}")
PY
