#!/bin/bash
# The evidence runs of seeds 2-4 (and random-failure seeds 1-2), as they were run (there through
# `python -m flows.cli`, the same entry point, from a clone at 2ac4046): one lane of
# runs one after another per core, two lanes at once, each lane with its own MLflow SQLite file
# and Prefect home (two processes never share one). The overrides are spec.toml's, so a run
# here is the run `gcurriculum compare --spec .../spec.toml` makes for that row and seed.
#   docs/results/lunar-lander-evidence/run_seeds.sh a gc-generation:gc:2:generation base:base:3:sized ... &
#   docs/results/lunar-lander-evidence/run_seeds.sh b base:base:2:sized gc-generation:gc:3:generation ... &
# A job is LABEL:METHOD:SEED:CONSUMPTION; a run directory that exists is resumed.
set -u
lane=$1; shift
root=${EVIDENCE_DIR:-runs/evidence}
export MLFLOW_TRACKING_URI=${MLFLOW_TRACKING_URI:-sqlite:///$PWD/$root/mlflow-$lane.db}
export PREFECT_HOME=$PWD/$root/.prefect-$lane OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
common=(--set epochs=20 --set steps_per_epoch=10000 --set render_every=10
  --set ga.breed_on=realised --set ga.random_share=0.0 --set ga.seed_population=false
  --set ga.selection=found --set ga.min_iterations=1 --set ga.prefer=first)
mkdir -p "$root"
for job in "$@"; do
  IFS=: read -r label method seed consumption <<<"$job"
  dir=$root/$label-seed$seed
  echo "$(date -Is) start $dir"
  if [ -f "$dir/manifest.json" ]; then
    .venv/bin/gcurriculum resume "$dir" --no-register
  else
    .venv/bin/gcurriculum train --benchmark lunar-lander --method "$method" --preset demo \
      --seed "$seed" "${common[@]}" --set ga.consumption="$consumption" \
      --run-dir "$dir" --no-register
  fi
  echo "$(date -Is) end $dir rc=$?"
done
