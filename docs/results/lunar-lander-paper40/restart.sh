# Restart runs of the 40-epoch grid from scratch, where their run directories were lost with
# a machine: one `train` process per run, in the background, one core each. Run it from a git
# worktree of e8032d2, the commit the grid is trained at, with the Python of the README's
# install:
#   git worktree add ../exp40 e8032d2 && cd ../exp40
#   bash ../main/docs/results/lunar-lander-paper40/restart.sh ../main/.venv/bin/python 2 gc base
# e8032d2's compare has no --only-seeds (it would train seeds 0 and 1 again first), so each
# run is `train --no-register` with the benchmark, preset and overrides of the worktree's
# spec; the script checks that the config this makes is the one compare makes for that row
# and seed (exit 2 naming the run if not). The run directories are where `compare --dir
# runs/lunar-lander-paper40` puts them, so compare resumes them and refresh.sh takes their
# records; a restarted run's record replaces the committed one once it is as far along
# (`report --keep`). Logs: train-ROW-seedSEED.log. On one CPU model the runs are
# deterministic: seed 2, restarted on 2026-12-18, repeated its committed epochs' records to
# the last digit. Another CPU model does not: on an Intel Xeon @ 2.00GHz, base seed 2's first
# epoch tested 40.6 % where the committed record has 89.8 %, and so did it on an AMD EPYC
# (family 26, model 2, AVX-512) on 2026-12-20, as did base seed 3 on both (98.8 %, record
# 84.2 %). On an AMD EPYC (family 25, model 1, AVX2, no AVX-512), on 2026-12-21, base seeds
# 2 and 3 repeated their records, all 40 epochs and the final test: the grid was most likely
# trained on that model (its records predate manifests' `hosts`). Whether a restart repeats
# its record, from main's checkout (exit 1 naming the first field that departs if not):
#   gcurriculum repeats ../exp40/runs/lunar-lander-paper40/base-seed2 \
#     --records docs/results/lunar-lander-paper40/runs
# A run that departs is a new training of the row's config, not the grid's run: give it
# another root, e.g. RUN_ROOT=runs/lunar-lander-paper40-rerun, so that compare and
# refresh.sh, which read runs/lunar-lander-paper40, never take it for the grid's record.
# Under another root a seed may be beyond the grid's (new trainings of a row's config, e.g.
# more start policies for ../lunar-lander-paired40): its config is the one compare would make
# for that seed of a grid with more seeds.
set -euo pipefail
usage="usage: restart.sh PYTHON SEED ROW..."
python=${1:?$usage}
seed=${2:?$usage}
shift 2
[ $# -gt 0 ] || { echo "restart.sh: name the rows to restart (gc, base)" >&2; exit 2; }
spec=docs/results/lunar-lander-paper40/spec.toml  # the worktree's, as its compare reads it
for row in "$@"; do
  run_dir=${RUN_ROOT:-runs/lunar-lander-paper40}/$row-seed$seed
  if [ -e "$run_dir/manifest.json" ]; then
    echo "restart.sh: $run_dir holds a run; resume it with compare" >&2
    exit 2
  fi
  args=$("$python" - "$spec" "$row" "$seed" "${RUN_ROOT:-}" <<'EOF'
import json
import sys
import tomllib
from pathlib import Path

sys.path.insert(0, ".")
from flows.compare import run_configs
from gc_lib.methods.registry import configure
from schemas.config import CompareConfig

spec_file, row, seed, root = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4]
spec = tomllib.loads(Path(spec_file).read_text())
if root not in ("", "runs/lunar-lander-paper40"):
    spec["seeds"] = max(spec["seeds"], seed + 1)  # a new training may take a seed beyond them
grid = run_configs(CompareConfig.model_validate(spec))
expected = [c for c in grid if (c.name, c.seed) == (row, seed)]
if not expected:
    sys.exit(f"restart.sh: the spec has no run {row} seed {seed}")
overrides = spec.get("overrides", {})
mine = configure(spec["benchmark"], spec["preset"], method=row, seed=seed, overrides=overrides)
if mine != expected[0]:
    sys.exit(f"restart.sh: train's config of {row} seed {seed} is not compare's")
print("\n".join(["--benchmark", spec["benchmark"], "--preset", spec["preset"]]))
for key, value in overrides.items():
    print(f"--set\n{key}={json.dumps(value)}")
EOF
  ) || exit 2
  mapfile -t args <<< "$args"
  PREFECT_HOME=$PWD/.prefect-paper40 nohup "$python" -m flows.cli train "${args[@]}" \
    --method "$row" --seed "$seed" --no-register --run-dir "$run_dir" \
    > "train-$row-seed$seed.log" 2>&1 &
  echo "restart.sh: $row seed $seed training in $run_dir (log train-$row-seed$seed.log)"
done
