# The paired spec's ten start policies (the last epochs of the demo-candidates runs), and one
# continued run as a check, on the 2500 scenarios of the runs' final test. Run it where
# runs/demo-candidates and runs/lunar-lander-paired are (see spec.toml):
#   bash docs/results/lunar-lander-paired/starts.sh > docs/results/lunar-lander-paired/starts.jsonl
set -euo pipefail
here=$(dirname "$0")
bash "$here/../evaluate_starts.sh" "$here/spec.toml" lunar-lander-paired/base-seed0/epochs/0003
