# A paired spec's start policies, and one continued run as a check, on the 2500 scenarios of
# the runs' final test: one JSON line each, in the spec's seed order (what
# experiments.start_policies reads as starts.jsonl). The starts come from the spec itself,
# each named by its run directory (runs/<experiment>/<run>/epochs/<N>). Run it where the
# spec's runs are, with gcurriculum on PATH:
#   bash docs/results/evaluate_starts.sh SPEC CHECK_EPOCH_DIR > starts.jsonl
# CHECK_EPOCH_DIR is relative to runs/, e.g. lunar-lander-paired/base-seed0/epochs/0003.
set -euo pipefail
usage="usage: evaluate_starts.sh SPEC CHECK_EPOCH_DIR"
spec=${1:?$usage}
check=${2:?$usage}
python=$(dirname "$(command -v gcurriculum)")/python
mapfile -t starts < <("$python" -c 'import sys, tomllib; print("\n".join(tomllib.load(open(sys.argv[1], "rb"))["starts"]))' "$spec")
evaluate() { gcurriculum evaluate --checkpoint "$1" --episodes 2500 --json | tr -d '\n '; }
for start in "${starts[@]}"; do
  run=$(basename "$(dirname "$(dirname "$start")")")
  printf '{"start": "%s", "result": %s}\n' "$run" "$(evaluate "$start")"
done
printf '{"check": "%s", "result": %s}\n' "$check" "$(evaluate "runs/$check")"
