"""The pooled stress table: a row per policy over its seeds, then every (policy, seed) pair
pooled; figures exact for hand-made records, a mixed budget refused naming the policy."""

from __future__ import annotations

from pathlib import Path

import pytest

from experiments.stress_table import folder_markdown, pooled_markdown
from schemas.stress import StressReport, StressSearch


def _report(ga: list[int], random: list[int], budget: int = 100_000) -> StressReport:
    """Seed k's GA found ga[k] failures in one lineage (at a mean distance of 5) and random
    search random[k] (each its own lineage), each in 100 000 steps."""
    searches = []
    for seed, (g, r) in enumerate(zip(ga, random, strict=True)):
        for searcher, failures, lineages in (("ga", g, min(g, 1)), ("random", r, r)):
            searches.append(
                StressSearch(
                    searcher=searcher,
                    seed=seed,
                    env_steps=100_000,
                    episodes=300,
                    iterations=3,
                    failures=failures,
                    lineages=lineages,
                    mean_distance=5.0 if searcher == "ga" else 17.0,
                    failures_file=f"failures/{searcher}-seed{seed}.json",
                )
            )
    return StressReport(
        benchmark="lunar-lander",
        source="runs/x",
        env_step_budget=budget,
        population_size=100,
        seeds=list(range(len(ga))),
        searches=searches,
        host="test",
    )


def test_rows_per_policy_and_pooled_over_every_policy_seed() -> None:
    table = pooled_markdown(
        [("policy a", _report([10, 20], [0, 10])), ("policy b", _report([30, 30], [10, 20]))]
    )
    rows = [line for line in table.splitlines() if line.startswith("| ")]
    # failures, a: GA 0.10, 0.20 / 1000 steps, random 0.00, 0.10: differences 0.10 twice (no
    # spread); b: GA 0.30, 0.30, random 0.10, 0.20: differences 0.20, 0.10 (mean 0.15,
    # t-interval 0.15 ± 12.706 * 0.0707 / sqrt 2 = ± 0.635); pooled: 0.10, 0.10, 0.20, 0.10.
    # lineages: the GA 0.01 on every seed, random's its failures' rates.
    assert rows == [
        "| policy | counted | seeds | GA found | random found | GA per 1000 steps [95 % CI] "
        "| random per 1000 steps [95 % CI] | GA − random [95 % CI] | Wilcoxon p "
        "| GA more / fewer | ratio |",
        "| policy a | failures | 2 | 30 | 10 | 0.150 [-0.485, 0.785] "
        "| 0.050 [-0.585, 0.685] | +0.100 [+0.100, +0.100] | 0.5 | 2 / 0 | 3.00 |",
        "| policy a | lineages | 2 | 2 | 10 | 0.010 [0.010, 0.010] | 0.050 [-0.585, 0.685] "
        "| -0.040 [-0.675, +0.595] | 1 | 1 / 1 | 0.20 |",
        "| policy b | failures | 2 | 60 | 30 | 0.300 [0.300, 0.300] | 0.150 [-0.485, 0.785] "
        "| +0.150 [-0.485, +0.785] | 0.5 | 2 / 0 | 2.00 |",
        "| policy b | lineages | 2 | 2 | 30 | 0.010 [0.010, 0.010] | 0.150 [-0.485, 0.785] "
        "| -0.140 [-0.775, +0.495] | 0.5 | 0 / 2 | 0.07 |",
        "| all 2 policies | failures | 4 | 90 | 40 | 0.225 [0.073, 0.377] "
        "| 0.100 [-0.030, 0.230] | +0.125 [+0.045, +0.205] | 0.125 | 4 / 0 | 2.25 |",
        "| all 2 policies | lineages | 4 | 4 | 40 | 0.010 [0.010, 0.010] "
        "| 0.100 [-0.030, 0.230] | -0.090 [-0.220, +0.040] | 0.25 | 1 / 3 | 0.10 |",
    ]
    assert table.startswith("Stress tests on lunar-lander: 100,000 environment steps")
    alone = pooled_markdown([("policy a", _report([10, 20], [0, 10]))])
    assert [line for line in alone.splitlines() if line.startswith("| ")] == rows[:3]


def test_tests_at_other_budgets_are_refused_naming_the_policy() -> None:
    with pytest.raises(ValueError, match=r"^policy b: lunar-lander, 50000 steps, .* 100000 steps"):
        pooled_markdown(
            [("policy a", _report([1], [0])), ("policy b", _report([1], [0], budget=50_000))]
        )
    with pytest.raises(ValueError, match="no stress test"):
        pooled_markdown([])


def test_a_folder_of_tests_is_labelled_by_model_uri_or_path(tmp_path: Path) -> None:
    for name, source in (("a", "models:/gcurriculum-lunar-lander-gc/3"), ("b", "elsewhere/run")):
        (tmp_path / name).mkdir()
        report = _report([1], [0]).model_copy(update={"source": source})
        (tmp_path / name / "stress.json").write_text(report.model_dump_json())
    labels = [line.split(" | ")[0] for line in folder_markdown(tmp_path, tmp_path).splitlines()]
    assert [label for label in labels if label.startswith("| ")][1:] == [
        "| models:/gcurriculum-lunar-lander-gc/3",
        "| models:/gcurriculum-lunar-lander-gc/3",
        "| run",
        "| run",
        "| all 2 policies",
        "| all 2 policies",
    ]
