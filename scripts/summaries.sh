#!/usr/bin/env bash
# summaries.sh BIN OUT: the summary.json of the default and the three example patients, both
# methods (pinn, classical) and both inverse modes (clinical, validation), made by the hemopinn
# binary BIN into OUT/<patient>-<mode>-<method>/ (16 runs). Compare two such folders with
# scripts/same_summaries.py: a refactor must leave every value as it was.
set -euo pipefail
BIN=$(realpath "$1")
OUT=$2
cd "$(dirname "$0")/.."
mkdir -p "$OUT"
for patient in default elderly_hypertensive high_hr young_low_hr; do
  for mode in clinical validation; do
    for method in classical pinn; do
      dir="$OUT/$patient-$mode-$method"
      rm -rf "$dir"
      start=$(date +%s)
      "$BIN" invert --patient "models/patients/$patient.toml" --mode "$mode" --method "$method" --out "$dir" \
        > "$dir.log" 2>&1
      echo "$patient $mode $method: $(($(date +%s) - start)) s"
    done
  done
done
