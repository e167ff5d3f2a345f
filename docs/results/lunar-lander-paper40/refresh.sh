# Rebuild this folder from the run directories of a (running or finished) 40-epoch compare:
# the records (runs/), their table and curves, and the failure and retest tables. Run it from
# the repository root, with gcurriculum on PATH (the README's install):
#   bash docs/results/lunar-lander-paper40/refresh.sh /work/exp40/runs/lunar-lander-paper40
# The directory's records are laid over the committed ones (runs/): a run it does not hold,
# or holds behind its committed record (restarted from scratch on a new machine: the run
# directories are not in the repository), keeps its committed record. While runs are
# unfinished the tables are partial (--partial --unfinished); once every run of the spec has
# a finished record, they are the full ones. A failing step puts the folder back as it was.
# descent.py measures the finished runs' descent from the same directory (see its docstring).
set -euo pipefail
source_dir=${1:?usage: refresh.sh COMPARE_DIR (where compare --dir wrote the runs)}
command -v gcurriculum >/dev/null || { echo "refresh.sh: gcurriculum is not on PATH" >&2; exit 2; }
[ -d "$source_dir" ] || { echo "refresh.sh: $source_dir is not a directory" >&2; exit 2; }
here=docs/results/lunar-lander-paper40
spec=$here/spec.toml
published=(runs results.md curves.png failures.md retest.md)
scratch=$(mktemp -d)
for name in "${published[@]}"; do mv "$here/$name" "$scratch/"; done
restore() {
  for name in "${published[@]}"; do rm -rf "${here:?}/$name"; mv "$scratch/$name" "$here/"; done
  echo "refresh.sh: failed; $here is as it was" >&2
}
trap 'restore; rm -rf "$scratch"' ERR
trap 'rm -rf "$scratch"' EXIT
cp -r "$scratch/runs" "$here/runs"
gcurriculum report --spec "$spec" --records "$source_dir" --partial --unfinished \
  --keep "$here/runs" --out "$scratch/kept" >/dev/null
# the full tables if every run of the spec has a finished record, else the partial ones
if ! gcurriculum report --spec "$spec" --records "$here/runs" --out "$scratch/out" \
  >/dev/null 2>&1; then
  gcurriculum report --spec "$spec" --records "$here/runs" --partial --unfinished \
    --out "$scratch/out" >/dev/null
fi
mv "$scratch/out/results.md" "$scratch/out/curves.png" "$here/"
gcurriculum failures "$here"/runs/*/ --from-epoch 21 > "$here/failures.md"
gcurriculum retest "$here"/runs/*/ --from-epoch 21 > "$here/retest.md" 2>/dev/null
gcurriculum progress --spec "$spec" --records "$here/runs" --workers 2
