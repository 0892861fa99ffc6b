#!/usr/bin/env bash
# The structure study of README.md: the reference specimen under each generation procedure and
# knob, five seeds of the default, and the reference 3-point E of the main variants.
#   bash examples/structure-study/run_study.sh [OUT_DIR]      # default runs/structure-study
# About 15 min of generation and 85 min of bending (9 bends) on 2 cores; what is done is skipped.
# Then: /usr/bin/python3 examples/structure-study/collect.py OUT_DIR
set -euo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
bin="${FLEXDEM:-$root/build/release/flexdem}"
spec="$root/examples/reference-study/specimen.toml"
bend="$root/examples/reference-study/three-point.toml"
out="${1:-runs/structure-study}"
mkdir -p "$out"

variants=(
  "soft_shells|"
  "shell_1e6|--set generation.shell_modulus=1e6"
  "shell_1e8|--set generation.shell_modulus=1e8"
  "shell_1e8_core_1e10|--set generation.shell_modulus=1e8 --set generation.core_modulus=1e10"
  "sigma_0.05|--set psd.sigma_ln=0.05"
  "sigma_0.15|--set psd.sigma_ln=0.15"
  "strain_0.002|--set generation.stage_strain=0.002"
  "strain_0.008|--set generation.stage_strain=0.008"
  "walls_contact|--set generation.walls=contact"
  "dynamic|--set generation.procedure=dynamic"
  "dynamic_walls_contact|--set generation.procedure=dynamic --set generation.walls=contact"
  "target_63281|--set bond.target_bonds=63281"
)
for s in 2 3 4 5; do variants+=("seed_$s|--set seed=$s"); done
for v in "${variants[@]}"; do
  name="${v%%|*}"; args="${v#*|}"
  [ -f "$out/$name/summary.json" ] && continue
  # shellcheck disable=SC2086
  "$bin" generate "$spec" -o "$out/$name" --force $args > "$out/$name.log" 2>&1 ||
    echo "run_study: $name exited with $? (see $out/$name.log)"
done
for name in soft_shells target_63281 dynamic sigma_0.05 walls_contact seed_2 seed_3 seed_4 seed_5; do
  [ -f "$out/bend_$name/result.json" ] && continue
  "$bin" bend "$bend" -o "$out/bend_$name" --force --set run.dt=auto \
    --set specimen.source=file --set "specimen.file=$(cd "$out/$name" && pwd)/specimen.state" \
    --set output.plots=false > "$out/bend_$name.log" 2>&1 ||
    echo "run_study: bend $name exited with $? (see $out/bend_$name.log)"
done
/usr/bin/python3 "$root/examples/structure-study/collect.py" "$out"
