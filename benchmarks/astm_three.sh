#!/usr/bin/env bash
# The three-parameter hidden-target calibration (issue 31): friction, rolling_eta and cohesion
# against the peak line, residual line and bulk density of a truth made by yadecal at friction
# 20 deg, rolling_eta 0.1, cohesion 1e5 Pa on other seeds, on a scene of ASTM proportions.
# Results (copied as they finish) in benchmarks/results/astm_three_*.
#     benchmarks/astm_three.sh [WORKDIR]      # many hours on 2 cores; resumable
set -euo pipefail
cd "$(dirname "$0")/.."
work=${1:-/work/astm_three}
results=benchmarks/results
yadecal=${YADECAL:-yadecal}
start=$(date +%s)
# Resumable across machines: a committed truth line is not measured again, and a committed
# journal seeds the calibration, which replays its lines instead of running them.
if [ ! -f "$results/astm_three_truth_line.json" ]; then
  $yadecal shear benchmarks/configs/astm_three_truth.toml --out "$work/truth" --jobs 2
  cp "$work/truth/failure_line.json" "$results/astm_three_truth_line.json"
  cp "$work/truth/tests.csv" "$results/astm_three_truth_tests.csv"
fi
mkdir -p "$work/calibration"
config="$work/astm_three_calibration.toml"
python3 -m benchmarks.three_target "$results/astm_three_truth_line.json" \
  benchmarks/configs/astm_three_calibration.toml "$config"
if [ -f "$results/astm_three_journal.jsonl" ] && [ ! -f "$work/calibration/journal.jsonl" ]; then
  cp "$results/astm_three_journal.jsonl" "$work/calibration/journal.jsonl"
fi
status=0
$yadecal calibrate "$config" --out "$work/calibration" --jobs 2 || status=$?
cp "$work/calibration/journal.jsonl" "$results/astm_three_journal.jsonl"
for name in calibration.json target.json report.md report.png material.json convergence.png; do
  if [ -e "$work/calibration/$name" ]; then cp "$work/calibration/$name" "$results/astm_three_$name"; fi
done
echo "exit $status, wall $(( $(date +%s) - start )) s" | tee "$results/astm_three_wall.txt"
