"""The promotion gate: exact McNemar both ways, the two tests and the reward margin, what a gate
of a given size can detect (checked by simulation), and the gates' own scenario streams."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import binomtest

from gc_lib.genome.seeding import GATE_SEED_BASE, TEST_SEED_BASE, VALIDATION_SEED_BASE
from gc_lib.results.promotion import (
    decide,
    detectable_drop,
    fails_less_p,
    fails_more_p,
    gate_size,
    mcnemar_power,
    paired_evaluation,
    power_statement,
)
from gc_lib.rl.rollout import RolloutPool
from gc_lib.rl.scenarios import gate_scenarios, held_out_scenarios
from schemas.promotion import GateConfig, PairedEvaluation


def _paired(b: int, c: int, n: int = 1000, rewards: tuple[float, float] = (100.0, 100.0)):
    """``b``: only the challenger fails; ``c``: only the champion fails."""
    both = 5
    return PairedEvaluation(
        scenarios=n,
        champion_failures=c + both,
        challenger_failures=b + both,
        only_challenger_fails=b,
        only_champion_fails=c,
        champion_reward=rewards[0],
        challenger_reward=rewards[1],
    )


def _decide(held_out, archive, gate=None):
    gate = gate or GateConfig()
    return decide(
        held_out,
        archive,
        gate,
        champion="models:/m/1",
        challenger="models:/m/2",
        stream=2,
        archive_version=3,
        power=power_statement(0.1, gate),
    )


def test_mcnemar_both_ways_is_the_one_sided_binomial_test_of_the_discordant_pairs() -> None:
    assert fails_less_p(_paired(3, 12)) == pytest.approx(0.0176, abs=1e-4)
    assert fails_less_p(_paired(0, 6)) == pytest.approx(0.0156, abs=1e-4)
    assert fails_less_p(_paired(10, 10)) == pytest.approx(0.588, abs=1e-3)
    assert fails_less_p(_paired(0, 0)) == 1.0
    assert fails_more_p(_paired(12, 3)) == pytest.approx(
        binomtest(12, 15, 0.5, alternative="greater").pvalue
    )


def test_worse_on_the_held_out_test_is_refused_however_good_on_the_archive() -> None:
    decision = _decide(_paired(40, 10), _paired(20, 100))
    assert decision.verdict == "rejected"
    assert not decision.test.passed and decision.archive is not None and decision.archive.passed
    assert "does not fail significantly less on the held-out test" in decision.reason


def test_worse_on_the_archive_is_refused_however_good_on_the_held_out_test() -> None:
    decision = _decide(_paired(0, 15), _paired(30, 5))
    assert decision.verdict == "rejected"
    assert decision.test.passed and decision.archive is not None and not decision.archive.passed
    assert (
        "fails more on the failure archive" in decision.reason and "a regression" in decision.reason
    )


def test_better_on_both_is_promoted_and_reward_is_a_margin() -> None:
    assert _decide(_paired(0, 15), _paired(5, 5)).verdict == "promoted"
    assert _decide(_paired(0, 15), None).verdict == "promoted"  # an empty archive
    lower = _paired(0, 15, rewards=(200.0, 185.0))
    assert _decide(lower, None, GateConfig(reward_margin=0.05)).verdict == "rejected"
    assert _decide(lower, None, GateConfig(reward_margin=0.1)).verdict == "promoted"


def test_the_stated_power_matches_a_simulation() -> None:
    """At the stated detectable drop, the gate promotes in about 80 % of simulated gates."""
    n, champion_rate = 1000, 0.10
    drop = detectable_drop(n, champion_rate, 0.05)
    assert drop is not None and 0.02 < drop < 0.05
    challenger_rate = champion_rate - drop
    assert mcnemar_power(n, champion_rate, challenger_rate, 0.05) == pytest.approx(0.8, abs=0.01)
    rng, promoted, gates = np.random.default_rng(0), 0, 2000
    for _ in range(gates):
        champion = rng.random(n) < champion_rate
        challenger = rng.random(n) < challenger_rate
        b, c = int((challenger & ~champion).sum()), int((champion & ~challenger).sum())
        promoted += fails_less_p(_paired(b, c, n)) < 0.05
    assert promoted / gates == pytest.approx(0.8, abs=0.03)  # 3.4 standard errors
    assert mcnemar_power(n, champion_rate, champion_rate, 0.05) < 0.05  # no drop: alpha at most


def test_a_gate_can_be_sized_to_a_drop_and_says_when_it_can_see_none() -> None:
    size = gate_size(0.1, 0.02, 0.05, 0.8, 20000)
    assert mcnemar_power(size, 0.1, 0.08, 0.05) >= 0.8 > mcnemar_power(size - 50, 0.1, 0.08, 0.05)
    statement = power_statement(0.1, GateConfig(detectable_drop=0.02))
    assert statement.scenarios == size and statement.detectable_drop <= 0.0201
    blind = power_statement(0.0, GateConfig(test_size=50))
    assert blind.detectable_drop is None and "can detect no drop" in blind.sentence()
    assert "detects a drop of" in power_statement(0.3, GateConfig(test_size=500)).sentence()


def test_every_gate_has_scenarios_of_its_own() -> None:
    first, second = gate_scenarios("lunar-lander", 1, 20), gate_scenarios("lunar-lander", 2, 20)
    assert not {g.seed for g in first} & {g.seed for g in second}
    assert all(g.seed >= GATE_SEED_BASE > VALIDATION_SEED_BASE > TEST_SEED_BASE for g in first)
    test = held_out_scenarios("lunar-lander", 20)
    validation = held_out_scenarios("lunar-lander", 20, split="validation")
    assert not {g.seed for g in first} & {g.seed for g in test + validation}
    assert gate_scenarios("lunar-lander", 1, 20) == first  # a stream is fixed


def test_paired_evaluation_needs_the_same_scenarios() -> None:
    from tests.conftest import heuristic_policy, zero_policy

    scenarios = held_out_scenarios("lunar-lander", 10)
    with RolloutPool("lunar-lander", 10) as pool:
        lander, engines_off = (
            pool.run(scenarios, heuristic_policy),
            pool.run(scenarios, zero_policy),
        )
    paired = paired_evaluation(champion=engines_off, challenger=lander)
    assert paired.champion_failures == 10 and paired.only_challenger_fails == 0
    with pytest.raises(ValueError, match="same scenarios in order"):
        paired_evaluation(lander, list(reversed(engines_off)))
