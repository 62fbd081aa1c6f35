#!/usr/bin/env bash
# The hidden-target calibration from lab files on a scene of ASTM proportions with a sieve
# table (issue 29): a "lab" line made by yadecal at friction 20 deg and cohesion 1e5 Pa,
# written as a lab sheet, then a calibration that knows only the sheet and the sieve table.
# NAME lab_density is the same with each sample poured and consolidated at its own friction and
# the lab sheet's bulk densities as a target too (configs/lab_density_*.toml).
# Results (copied as they finish) in benchmarks/results/NAME_*.
#     benchmarks/lab_astm.sh [NAME [WORKDIR]]   # NAME lab_astm (default) or lab_density;
#                                               # about 1-2 hours on 2 cores
set -euo pipefail
cd "$(dirname "$0")/.."
name=${1:-lab_astm}
work=${2:-/work/$name}
results=benchmarks/results
yadecal=${YADECAL:-yadecal}
sheet_options=()
if [ "$name" = lab_density ]; then sheet_options=(--density); fi
start=$(date +%s)
# Resumable across machines: a committed lab sheet is not made again, and a committed journal
# seeds the calibration, which replays its lines instead of running them.
if [ ! -f "$results/${name}_lab.csv" ]; then
  $yadecal shear "benchmarks/configs/${name}_truth.toml" --out "$work/truth" --jobs 2
  cp "$work/truth/failure_line.json" "$results/${name}_truth_line.json"
  cp "$work/truth/tests.csv" "$results/${name}_truth_tests.csv"
  python3 -m benchmarks.lab_sheet "$work/truth/tests.csv" "$results/${name}_lab.csv" \
    "${sheet_options[@]}" --made-by \
    "benchmarks/configs/${name}_truth.toml at friction_deg = 20, cohesion = 1e5 Pa, seeds 1-3"
fi
if [ -f "$results/${name}_journal.jsonl" ] && [ ! -f "$work/calibration/journal.jsonl" ]; then
  mkdir -p "$work/calibration"
  cp "$results/${name}_journal.jsonl" "$work/calibration/journal.jsonl"
fi
status=0
$yadecal calibrate "benchmarks/configs/${name}_calibration.toml" --out "$work/calibration" \
  --jobs 2 || status=$?
cp "$work/calibration/journal.jsonl" "$results/${name}_journal.jsonl"
for file in calibration.json target.json report.md report.png material.json material.py convergence.png; do
  if [ -e "$work/calibration/$file" ]; then cp "$work/calibration/$file" "$results/${name}_$file"; fi
done
echo "exit $status, wall $(( $(date +%s) - start )) s" | tee "$results/${name}_wall.txt"
