#!/usr/bin/env bash
# The bending benchmark of the reference study (bench/README.md, "Reference 3-point case"):
# runs examples/reference-study/three-point.toml as shipped (dt = 3e-10 s), then with dt = auto,
# and prints wall time, steps/s, E and where the time went. Each run generates the reference
# specimen first (~20 s, included in the wall time). Run it on a quiet machine: about 45 min on
# 2 cores.
#   bash bench/reference_bending.sh [OUTDIR] [--threads N]
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-runs/bench-bending}"
shift || true
bin=./build/release/flexdem
[ -x "$bin" ] || { echo "build first: cmake --preset release && cmake --build --preset release"; exit 1; }
mkdir -p "$out"
for variant in reference auto; do
  extra=()
  [ "$variant" = auto ] && extra=(--set run.dt=auto)
  /usr/bin/time -f "%e s wall, %M KiB peak memory" "$bin" bend examples/reference-study/three-point.toml \
    -o "$out/$variant" --force --set output.plots=false "${extra[@]}" "$@" > "$out/$variant.log" 2>&1
  tail -1 "$out/$variant.log"
done
/usr/bin/python3 - "$out" <<'PY'
import json, sys
out = sys.argv[1]
print(f"{'run':<10} {'dt [s]':>10} {'steps':>9} {'wall [s]':>9} {'steps/s':>8} {'E [GPa]':>8} {'KE/el':>7}  time per stage [%]")
for v in ("reference", "auto"):
    r = json.load(open(f"{out}/{v}/result.json"))
    st = r["stage_seconds"]; tot = r["steps_wall_time_s"]
    stages = ", ".join(f"{k} {100 * s / tot:.0f}" for k, s in st.items())
    print(f"{v:<10} {r['dt_s']:>10.4g} {r['steps']:>9} {r['wall_time_s']:>9.1f} {r['steps_per_s']:>8.0f} "
          f"{r['E_Pa'] * 1e-9:>8.3f} {r['kinetic_to_elastic_max']:>7.2g}  {stages}")
PY
