# The paired40 spec's two start policies (the last epochs of the 40-epoch grid's seed-4 runs),
# and one continued run as a check, on the 2500 scenarios of the runs' final test, evaluated
# at the commit that ran the paired runs. Run it where runs/lunar-lander-paper40 and
# runs/lunar-lander-paired40 are (see spec.toml):
#   bash docs/results/lunar-lander-paired40/starts.sh > docs/results/lunar-lander-paired40/starts.jsonl
set -euo pipefail
here=$(dirname "$0")
bash "$here/../evaluate_starts.sh" "$here/spec.toml" lunar-lander-paired40/base-seed0/epochs/0003
