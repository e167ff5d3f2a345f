"""Which of the 200 per-epoch test scenarios the paired experiment's policies fail: the floor
(scenarios nearly every policy fails), whether a policy's failures persist into its next epoch
or are shared with other runs (`gc_lib.results.failure_overlap`), and how much more often than
random scenarios the GA's bred ones fail the frozen policy it searches against. Reads the run
records in ``runs/`` (each epoch's ``test_failures.json``, kept by ``gcurriculum report
--keep``, and the GA's statistics in the manifests):

    cd docs/results/lunar-lander-paired && python failures.py > failures.md
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from gc_lib.results.failure_overlap import overlap_markdown, run_failures
from gc_lib.results.run_store import RunStore

HERE = Path(__file__).parent
ROWS = ("base", "gc", "random-failure")


def main() -> None:
    runs = [
        run_failures(directory)
        for row in ROWS
        for directory in sorted(
            (HERE / "runs").glob(f"{row}-seed*"), key=lambda p: int(p.name.rsplit("seed", 1)[1])
        )
    ]
    print("# Paired re-training: which test scenarios fail\n")
    print(overlap_markdown(runs))
    print(ga_markdown(sorted((HERE / "runs").glob("gc-seed*"))), end="")


def ga_markdown(directories: list[Path]) -> str:
    """Per GC epoch, the failure rate of the GA's first (random) population against the mean
    of its bred generations, both on the frozen policy of the epoch before."""
    first, bred = [], []
    for directory in directories:
        for record in RunStore(directory).read_manifest().epochs:
            rates = record.ga.population_failure_rates
            if len(rates) > 1:
                first.append(rates[0])
                bred.append(float(np.mean(rates[1:])))
    ratio = np.mean(bred) / np.mean(first)
    return (
        f"The GA against the frozen policy ({len(first)} GC epochs): its first population, random "
        f"scenarios, failed {100 * np.mean(first):.1f} % of the time (per epoch "
        f"{100 * min(first):.0f}-{100 * max(first):.0f} %); its bred generations "
        f"{100 * np.mean(bred):.1f} % ({100 * min(bred):.0f}-{100 * max(bred):.0f} %), "
        f"{ratio:.1f} times as often: failures of the frozen policy are heritable in the genes, "
        "and the GA finds them.\n"
    )


if __name__ == "__main__":
    main()
