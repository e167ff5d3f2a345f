"""Which of the 200 per-epoch test scenarios the paired experiment's policies fail: the floor
(scenarios nearly every policy fails), and whether a policy's failures persist into its next
epoch or are shared with other runs (`gc_lib.results.failure_overlap`). Reads the run records
in ``runs/`` (each epoch's ``test_failures.json``, kept by ``gcurriculum report --keep``):

    cd docs/results/lunar-lander-paired && python failures.py > failures.md
"""

from __future__ import annotations

from pathlib import Path

from gc_lib.results.failure_overlap import overlap_markdown, run_failures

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
    print(overlap_markdown(runs), end="")


if __name__ == "__main__":
    main()
