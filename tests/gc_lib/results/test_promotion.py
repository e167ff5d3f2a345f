"""The promotion gate: exact McNemar, the archive's non-inferiority test (its null's maximum
likelihood, its level and power checked by simulation), the two tests and the reward margin,
what a gate of a given size can detect (checked by simulation), the archive scenarios a gate
leaves out, and the gates' own scenario streams."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import minimize_scalar
from scipy.stats import binomtest

from gc_lib.genome.seeding import GATE_SEED_BASE, TEST_SEED_BASE, VALIDATION_SEED_BASE
from gc_lib.results.failure_archive import gate_scenarios as archive_gate_scenarios
from gc_lib.results.promotion import (
    decide,
    detectable_drop,
    fails_less_p,
    gate_size,
    mcnemar_power,
    not_worse_p,
    not_worse_power,
    paired_evaluation,
    power_statement,
    restricted_rate,
)
from gc_lib.rl.rollout import RolloutPool
from gc_lib.rl.scenarios import gate_scenarios, held_out_scenarios
from schemas.archive import ArchiveEntry, FailureArchive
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


def test_mcnemar_is_the_one_sided_binomial_test_of_the_discordant_pairs() -> None:
    assert fails_less_p(_paired(3, 12)) == pytest.approx(0.0176, abs=1e-4)
    assert fails_less_p(_paired(0, 6)) == pytest.approx(0.0156, abs=1e-4)
    assert fails_less_p(_paired(10, 10)) == pytest.approx(0.588, abs=1e-3)
    assert fails_less_p(_paired(0, 0)) == 1.0
    assert fails_less_p(_paired(3, 12)) == pytest.approx(
        binomtest(12, 15, 0.5, alternative="greater").pvalue
    )


@pytest.mark.parametrize(
    ("b", "c", "n", "margin"),
    [(7, 2, 50, 0.05), (0, 0, 100, 0.1), (30, 10, 400, 0.03), (3, 40, 200, 0.2), (0, 9, 60, 0.05)],
)
def test_the_null_rate_is_the_constrained_maximum_likelihood(b, c, n, margin) -> None:
    """Under "only the challenger fails" = "only the champion fails" + margin, the closed form
    maximises the multinomial likelihood (a numerical search agrees to 1e-7)."""

    def minus_log_likelihood(x: float) -> float:
        concordant = n - b - c
        value = b * np.log(x + margin) + concordant * np.log(1 - 2 * x - margin)
        return -(value + (c * np.log(x) if c else 0.0))

    top = (1 - margin) / 2
    found = minimize_scalar(
        minus_log_likelihood, bounds=(1e-12, top - 1e-12), method="bounded",
        options={"xatol": 1e-12},
    )  # fmt: skip
    assert restricted_rate(b, c, n, margin) == pytest.approx(found.x, abs=1e-7)


def _simulated(n: int, only_challenger: float, only_champion: float, gates: int, seed: int):
    rng = np.random.default_rng(seed)
    counts = rng.multinomial(
        n, [only_challenger, only_champion, 1 - only_challenger - only_champion], gates
    )
    return [not_worse_p(_paired(int(b), int(c), n), 0.05) for b, c, _ in counts]


def test_the_not_worse_test_holds_its_level_at_the_margin_and_its_stated_power() -> None:
    """A challenger exactly the margin worse is called not worse in about α of the gates; one
    exactly as good, the two failing independently at 1/2, in about the stated power."""
    at_margin = np.mean(np.array(_simulated(1000, 0.15, 0.10, 4000, 0)) < 0.05)
    assert 0.035 < at_margin < 0.065
    power = not_worse_power(500, 0.05, 0.05)
    assert 0.4 < power < 0.55
    equal = np.mean(np.array(_simulated(500, 0.25, 0.25, 4000, 1)) < 0.05)
    assert equal == pytest.approx(power, abs=0.025)
    # the figures docs/algorithm.md states for the default margin and level
    stated = {n: round(100 * not_worse_power(n, 0.05, 0.05)) for n in (100, 500, 1000, 2000)}
    assert stated == {100: 17, 500: 48, 1000: 72, 2000: 94}


def test_worse_on_the_held_out_test_is_refused_however_good_on_the_archive() -> None:
    decision = _decide(_paired(40, 10), _paired(20, 100))
    assert decision.verdict == "rejected"
    assert not decision.test.passed and decision.archive is not None and decision.archive.passed
    assert "does not fail significantly less on the held-out test" in decision.reason


def test_worse_on_the_archive_is_refused_however_good_on_the_held_out_test() -> None:
    decision = _decide(_paired(0, 15), _paired(80, 5))
    assert decision.verdict == "rejected"
    assert decision.test.passed and decision.archive is not None and not decision.archive.passed
    assert decision.archive.binding and decision.reason.endswith(
        "is not shown to be within 5 points of the champion on the failure archive "
        f"(non-inferiority p = {decision.archive.p_value:.3g} ≥ α = 0.05): a regression"
    )


def test_a_regression_the_old_test_let_through_now_vetoes_and_a_small_archive_only_warns() -> None:
    """Newly failing 4 of 10 archive scenarios (McNemar p = 0.0625) or 7 against 2 of 50 was
    promoted by "not significantly worse"; "shown not worse" refuses both, and an archive
    below archive_min_size can only warn."""
    four_of_ten = _paired(4, 0, 10)
    seven_of_fifty = PairedEvaluation(
        scenarios=50, champion_failures=2, challenger_failures=7, only_challenger_fails=5,
        only_champion_fails=0, champion_reward=0.0, challenger_reward=0.0,
    )  # fmt: skip
    for archive in (four_of_ten, seven_of_fifty):
        gate = GateConfig(archive_min_size=archive.scenarios)
        assert _decide(_paired(0, 15), archive, gate).verdict == "rejected"
        warned = _decide(_paired(0, 15), archive)  # the default minimum is 100 scenarios
        assert warned.verdict == "promoted" and not warned.archive.binding
        assert f"only a warning: {archive.scenarios} archive scenarios, fewer than " in (
            warned.reason
        )
    # as good as the champion on 2000 scenarios: shown not worse
    same = _decide(_paired(0, 15), _paired(100, 100, 2000))
    assert same.verdict == "promoted" and same.archive.binding and same.archive.p_value < 1e-4


def test_the_gate_leaves_the_two_policies_own_test_failures_out_of_the_archive(tmp_path) -> None:
    """The champion fails every scenario its own policy failed in its run's test; they would
    only count for the challenger. Its run's other failures (earlier epochs, curricula) stay."""
    scenarios = held_out_scenarios("lunar-lander", 6)
    run = tmp_path / "champion-run"
    entries = [
        ArchiveEntry(scenario=scenarios[0], source=str(run), epoch=3, kind="test"),  # its own
        ArchiveEntry(scenario=scenarios[1], source=str(run), epoch=2, kind="test"),  # earlier
        ArchiveEntry(scenario=scenarios[2], source=str(run), epoch=3, kind="curriculum"),
        ArchiveEntry(scenario=scenarios[3], source="elsewhere", epoch=3, kind="test"),
        ArchiveEntry(scenario=scenarios[4], source=str(tmp_path / "new"), epoch=1, kind="test"),
    ]
    archive = FailureArchive(benchmark="lunar-lander").add(entries)
    played, left_out = archive_gate_scenarios(
        archive, [(str(tmp_path / "x" / ".." / "champion-run"), 3), (str(tmp_path / "new"), 1)]
    )
    assert left_out == 2 and played == [scenarios[1], scenarios[2], scenarios[3]]
    assert archive_gate_scenarios(archive, [(None, 3)]) == (archive.scenarios, 0)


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
