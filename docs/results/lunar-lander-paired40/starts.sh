# The paired40 spec's ten start policies (the last epochs of the 40-epoch grid's seed-4 runs,
# of its base and gc seeds 2 and 3, and of new trainings of its base config with seeds 0, 1,
# 5 and 6), and one continued run as a check, on the 2500
# scenarios of the runs' final test, each evaluated at the commit that ran its paired runs
# (starts 7-8 at 9528d71, the commit before their paired runs', whose evaluate is the same;
# start 9 at 1e651f7, whose evaluate is its paired runs' commit's).
# No machine had all ten: starts.jsonl's lines of starts 0-1 and the check were made on
# 2026-12-19, those of starts 2-3 on 2026-12-21 and of starts 4-9 on 2026-12-22, each with
# this script's command for one start
# (gcurriculum evaluate --checkpoint START --episodes 2500 --json). Run it where
# runs/lunar-lander-paper40 and runs/lunar-lander-paired40 are (see spec.toml):
#   bash docs/results/lunar-lander-paired40/starts.sh > docs/results/lunar-lander-paired40/starts.jsonl
set -euo pipefail
here=$(dirname "$0")
bash "$here/../evaluate_starts.sh" "$here/spec.toml" lunar-lander-paired40/base-seed0/epochs/0003
