"""The per-run table of a comparison: when a run first got below each failure rate, and how its
policies' episodes ended, from the records exactly."""

from __future__ import annotations

from experiments.run_outcomes import run_outcomes_markdown
from schemas.results import FinalTest, RunSummary
from tests.records import evaluation, record, summary


def _run(label: str, seed: int, rates: list[float], final: float | None = None) -> RunSummary:
    epochs = [record(e, validation=(rate, 0.0), test=rate) for e, rate in enumerate(rates, 1)]
    if final is None:
        return summary(label, seed, epochs)
    last, selected = evaluation(final, episodes=200, length=341.6), evaluation(0.1, 200, 200, 212.4)
    return summary(
        label,
        seed,
        epochs,
        FinalTest(scenarios=200, selected_epoch=2, final=last, selected=selected),
    )


def test_each_run_says_when_it_learned_and_how_its_episodes_ended() -> None:
    runs = [_run("gc", 0, [0.9, 0.3, 0.05, 0.5]), _run("base", 0, [1.0, 0.8, 0.7])]
    text = run_outcomes_markdown(runs)
    assert "| row | seed | epochs | first epoch ≤ 50 % | first epoch ≤ 10 % |" in text
    # gc: 30 % at epoch 2, 5 % at epoch 3; the last epoch 50 of 100 crashed, selected epoch 3
    assert (
        "| gc | 0 | 4 | 2 | 3 | crashed 50, landed 50 | landed 95, crashed 5 (epoch 3) "
        "| 100 / 100 |" in text
    )
    assert "| base | 0 | 3 | never | never | crashed 70, landed 30 |" in text
    assert "or the per-epoch test set for a run without one" in text


def test_finished_runs_are_read_on_their_final_test_set() -> None:
    text = run_outcomes_markdown([_run("gc", 1, [0.4, 0.2], final=0.25)])
    assert "on the final test set (most frequent first), and their mean length in steps" in text
    assert "| selected policy | mean episode length |" in text
    # the last epoch's policy and the selected one each with their own episodes' mean length
    assert (
        "| gc | 1 | 2 | 1 | never | landed 150, crashed 50 | landed 180, crashed 20 (epoch 2) "
        "| 342 / 212 |" in text
    )
