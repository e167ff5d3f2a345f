"""The promotion gate on real rollouts of deterministic policies: exact McNemar counts and
p-values, and the decision's two conditions."""

from __future__ import annotations

import pytest
from scipy.stats import binomtest

from gc_lib.results.promotion import decide, mcnemar_p_value, paired_evaluation
from gc_lib.rl.rollout import RolloutPool
from gc_lib.rl.scenarios import held_out_scenarios
from schemas.promotion import GateConfig, PairedEvaluation


@pytest.fixture(scope="module")
def rollouts(request):
    from tests.conftest import heuristic_policy, zero_policy

    scenarios = held_out_scenarios("lunar-lander", 40)
    with RolloutPool("lunar-lander", 40) as pool:
        return pool.run(scenarios, heuristic_policy), pool.run(scenarios, zero_policy)


def test_a_challenger_that_fails_clearly_less_is_promoted(rollouts) -> None:
    lander, engines_off = rollouts
    paired = paired_evaluation(champion=engines_off, challenger=lander)
    landed = sum(not r.failed for r in lander)
    assert paired.champion_failures == 40 and paired.only_challenger_fails == 0
    assert paired.only_champion_fails == landed >= 35
    decision = decide(paired, GateConfig())
    assert decision.promote and decision.p_value == pytest.approx(0.5**landed)


def test_a_challenger_that_fails_more_is_never_promoted(rollouts) -> None:
    lander, engines_off = rollouts
    worse = decide(paired_evaluation(champion=lander, challenger=engines_off), GateConfig())
    assert not worse.promote and worse.p_value == 1.0
    same = decide(paired_evaluation(champion=lander, challenger=lander), GateConfig())
    assert not same.promote and same.p_value == 1.0  # no discordant pair
    assert "does not fail significantly less" in same.reason


def test_mcnemar_is_the_one_sided_binomial_test_of_the_discordant_pairs() -> None:
    assert mcnemar_p_value(2, 9) == pytest.approx(
        binomtest(9, 11, 0.5, alternative="greater").pvalue
    )
    assert mcnemar_p_value(0, 5) == pytest.approx(1 / 32)
    assert mcnemar_p_value(0, 0) == 1.0


def test_less_failure_but_too_much_reward_lost_is_rejected() -> None:
    paired = PairedEvaluation(
        scenarios=100,
        champion_failures=20,
        challenger_failures=5,
        only_challenger_fails=0,
        only_champion_fails=15,
        champion_reward=200.0,
        challenger_reward=185.0,
    )
    assert not decide(paired, GateConfig(reward_tolerance=0.05)).promote  # 185 < 190
    assert decide(paired, GateConfig(reward_tolerance=0.1)).promote  # 185 >= 180
    assert not decide(paired, GateConfig(alpha=1e-6)).promote  # p = 0.5**15 > 1e-6


def test_paired_evaluation_needs_the_same_scenarios(rollouts) -> None:
    lander, engines_off = rollouts
    with pytest.raises(ValueError, match="same scenarios in order"):
        paired_evaluation(lander, list(reversed(engines_off)))
