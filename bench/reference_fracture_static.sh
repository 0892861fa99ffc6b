#!/usr/bin/env bash
# The static fracture benchmark (bench/README.md, "Reference case to fracture, static"): runs
# examples/fracture/three-point.toml with test.solver = "static" (the reference specimen, the
# example strengths sigma_c = tau_c = 30 MPa with a 10 % normal spread) until the beam breaks
# through, and prints the wall time, the figures of the fracture and what the solve did. The run
# generates the reference specimen first (included in the wall time) unless --set
# specimen.source=file --set specimen.file=... is passed. Run it on a quiet machine.
#   bash bench/reference_fracture_static.sh [OUTDIR] [--threads N] [--set key=value ...]
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-runs/bench-fracture-static}"
shift || true
bin=./build/release/flexdem
[ -x "$bin" ] || bin=./build/ci/flexdem
[ -x "$bin" ] || { echo "build first: cmake --preset release && cmake --build --preset release"; exit 1; }
mkdir -p "$out"
/usr/bin/time -f "%e s wall, %M KiB peak memory" "$bin" bend examples/fracture/three-point.toml \
  -o "$out/run" --force --set test.solver=static --set output.plots=false "$@" > "$out/run.log" 2>&1
tail -1 "$out/run.log"
/usr/bin/python3 - "$out" <<'PY'
import json, sys
r = json.load(open(f"{sys.argv[1]}/run/result.json"))
E = "n/a" if r["E_Pa"] is None else f"{r['E_Pa'] * 1e-9:.3f} GPa"
fb = "none" if r["first_break_m"] is None else f"{r['first_break_m'] * 1e6:.3f} um"
print(f"wall {r['wall_time_s']:.1f} s (solve {r['solve_wall_time_s']:.1f} s) on {r['processes']} "
      f"process(es); E = {E}; F_max = {r['F_max_N']:.6g} N at dz = {r['dz_at_F_max_m'] * 1e6:.4f} um; "
      f"sigma_f = {r['flexural_strength_Pa'] * 1e-6:.3f} MPa; first break at {fb}; "
      f"{r['n_broken_bonds']} bonds broken in {r['break_events']} events; {r['equilibria']} equilibria, "
      f"{r['newton_iterations']} Newton and {r['linear_iterations']} linear iterations "
      f"({r['linear_solver']}); work of fracture {r['work_of_fracture_J_per_m2']:.4g} J/m^2; "
      f"stopped by {r['stopped_by']}; state hash {r['state_hash']}")
PY
