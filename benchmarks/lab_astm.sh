#!/usr/bin/env bash
# The hidden-target calibration from lab files on a scene of ASTM proportions with a sieve
# table (issue 29): a "lab" line made by yadecal at friction 20 deg and cohesion 1e5 Pa,
# written as a lab sheet, then a calibration that knows only the sheet and the sieve table.
# Results (copied as they finish) in benchmarks/results/lab_astm_*.
#     benchmarks/lab_astm.sh [WORKDIR]      # about 1-2 hours on 2 cores
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-/work/lab_astm}
results=benchmarks/results
yadecal=${YADECAL:-yadecal}
start=$(date +%s)
# Resumable across machines: a committed lab sheet is not made again, and a committed journal
# seeds the calibration, which replays its lines instead of running them.
if [ ! -f "$results/lab_astm_lab.csv" ]; then
  $yadecal shear benchmarks/configs/lab_astm_truth.toml --out "$work/truth" --jobs 2
  cp "$work/truth/failure_line.json" "$results/lab_astm_truth_line.json"
  python3 -m benchmarks.lab_sheet "$work/truth/tests.csv" "$results/lab_astm_lab.csv" \
    --made-by "benchmarks/configs/lab_astm_truth.toml at friction_deg = 20, cohesion = 1e5 Pa, seeds 1-3"
fi
if [ -f "$results/lab_astm_journal.jsonl" ] && [ ! -f "$work/calibration/journal.jsonl" ]; then
  mkdir -p "$work/calibration"
  cp "$results/lab_astm_journal.jsonl" "$work/calibration/journal.jsonl"
fi
status=0
$yadecal calibrate benchmarks/configs/lab_astm_calibration.toml --out "$work/calibration" \
  --jobs 2 || status=$?
cp "$work/calibration/journal.jsonl" "$results/lab_astm_journal.jsonl"
for name in calibration.json target.json report.md report.png material.json material.py convergence.png; do
  if [ -e "$work/calibration/$name" ]; then cp "$work/calibration/$name" "$results/lab_astm_$name"; fi
done
echo "exit $status, wall $(( $(date +%s) - start )) s" | tee "$results/lab_astm_wall.txt"
