# The paired40 spec's two start policies (the last epochs of the 40-epoch grid's seed-4 runs),
# and one continued run as a check, on the 2500 scenarios of the runs' final
# test, evaluated at the commit that ran the paired runs. Run it where runs/lunar-lander-paper40
# and runs/lunar-lander-paired40 are (see spec.toml):
#   bash docs/results/lunar-lander-paired40/starts.sh > docs/results/lunar-lander-paired40/starts.jsonl
set -euo pipefail
for run in base-seed4 gc-seed4; do
  printf '{"start": "%s", "result": %s}\n' "$run" "$(gcurriculum evaluate --checkpoint runs/lunar-lander-paper40/$run/epochs/0040 --episodes 2500 --json | tr -d '\n ')"
done
printf '{"check": "lunar-lander-paired40/base-seed0/epochs/0003", "result": %s}\n' "$(gcurriculum evaluate --checkpoint runs/lunar-lander-paired40/base-seed0/epochs/0003 --episodes 2500 --json | tr -d '\n ')"
