# The paired spec's ten start policies (the last epochs of the demo-candidates runs), and one
# continued run as a check, on the 2500 scenarios of the runs' final test. Run it where
# runs/demo-candidates and runs/lunar-lander-paired are (see spec.toml):
#   bash docs/results/lunar-lander-paired/starts.sh > docs/results/lunar-lander-paired/starts.jsonl
set -euo pipefail
for run in base-warmup-lr3e-4-seed0 base-warmup-20k-seed0 base-warmup-lr3e-4-seed1 base-warmup-20k-seed1 base-warmup-lr3e-4-seed2 base-warmup-20k-seed2 base-warmup-lr3e-4-seed3 base-warmup-20k-seed3 base-warmup-lr3e-4-seed4 base-warmup-20k-seed4; do
  printf '{"start": "%s", "result": %s}\n' "$run" "$(gcurriculum evaluate --checkpoint runs/demo-candidates/$run/epochs/0010 --episodes 2500 --json | tr -d '\n ')"
done
printf '{"check": "lunar-lander-paired/base-seed0/epochs/0003", "result": %s}\n' "$(gcurriculum evaluate --checkpoint runs/lunar-lander-paired/base-seed0/epochs/0003 --episodes 2500 --json | tr -d '\n ')"
