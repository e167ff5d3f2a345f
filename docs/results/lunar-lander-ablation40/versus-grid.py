"""`python docs/results/lunar-lander-ablation40/versus-grid.py`: this experiment's rows against
the 40-epoch grid's gc and base rows (same config but for the method,
../lunar-lander-paper40/runs), over seeds, from the committed records of finished runs."""

from pathlib import Path

from experiments.comparison import method_results
from experiments.seed_comparison import seed_markdown, seed_rows
from gc_lib.results.run_store import RunStore

HERE = Path(__file__).parent
ROWS = ("gc-no-crossover", "random-failure", "gc", "base")
PAIRS = [(row, reference) for row in ROWS[:2] for reference in ROWS[2:]]

if __name__ == "__main__":
    records = [HERE / "runs", HERE.parent / "lunar-lander-paper40" / "runs"]
    stores = [RunStore(path) for folder in records for path in sorted(folder.iterdir())]
    runs = [summary for store in stores if (summary := store.summary()).final_test is not None]
    print(seed_markdown(seed_rows(method_results(runs, ROWS), PAIRS)), end="")
