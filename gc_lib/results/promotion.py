"""The promotion gate: is a challenger policy better than the champion, and not worse where it
matters? (`schemas.promotion` states the two tests.)

Both policies play the same scenarios. The scenarios where exactly one of them fails are the
discordant pairs: ``b`` the champion passes and the challenger fails, ``c`` the reverse. Under
"neither is better" each discordant pair goes either way with probability 1/2, so the exact
McNemar test of "the challenger fails less" is the one-sided binomial test of ``c`` out of
``b + c`` (`fails_less_p`).

The archive test asks the other question, "is the challenger not worse?": a non-inferiority
test of the difference ``Δ = P(only the challenger fails) − P(only the champion fails)`` against
the margin ``δ`` (H0: ``Δ ≥ δ``). Its statistic is Tango's score statistic (Tango 1998, the usual
test for paired proportions) `not_worse_p`: ``(b − c − nδ) / sqrt(n (2 π̃ + δ (1 − δ)))``, with
``π̃`` the maximum-likelihood ``P(only the champion fails)`` under ``Δ = δ`` (`restricted_rate`,
the positive root of a quadratic), and p = Φ(statistic). `not_worse_power` states before
training how often it finds an equally good challenger not worse.

What the held-out test can detect (`mcnemar_power`, `detectable_drop`, `gate_size`) is computed
exactly for the one-sided test at ``alpha``, assuming the two policies fail independently
given their failure rates: correlated policies (the usual case: a challenger warm-started from
the champion fails mostly where it did) give fewer discordant pairs for the same drop, hence
more power, so a stated drop is an upper bound on the smallest the gate detects.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.stats import binom, binomtest, norm

from gc_lib.rl.rollout import EpisodeResult
from schemas.promotion import (
    GateConfig,
    GateDecision,
    GateTest,
    PairedEvaluation,
    PowerStatement,
    Verdict,
)


def paired_evaluation(
    champion: Sequence[EpisodeResult], challenger: Sequence[EpisodeResult]
) -> PairedEvaluation:
    """Counts of the two policies' outcomes on the same scenarios, in the same order.

    Args:
        champion: the champion's episodes.
        challenger: the challenger's, on the same scenarios in the same order (ValueError otherwise,
            or if empty).
    """
    if len(champion) != len(challenger) or not champion:
        raise ValueError("paired evaluation needs the same, non-empty list of scenarios")
    for a, b in zip(champion, challenger, strict=True):
        if a.genome != b.genome:
            raise ValueError("the two evaluations did not play the same scenarios in order")
    n = len(champion)
    pairs = list(zip(champion, challenger, strict=True))
    return PairedEvaluation(
        scenarios=n,
        champion_failures=sum(r.failed for r in champion),
        challenger_failures=sum(r.failed for r in challenger),
        only_challenger_fails=sum((not a.failed) and b.failed for a, b in pairs),
        only_champion_fails=sum(a.failed and not b.failed for a, b in pairs),
        champion_reward=sum(r.reward for r in champion) / n,
        challenger_reward=sum(r.reward for r in challenger) / n,
    )


def _one_sided(successes: int, discordant: int) -> float:
    if discordant == 0:
        return 1.0
    return float(binomtest(successes, discordant, 0.5, alternative="greater").pvalue)


def fails_less_p(paired: PairedEvaluation) -> float:
    """One-sided exact McNemar p-value of "the challenger fails less" (1.0: no discordance).

    Args:
        paired: the two policies' paired counts.
    """
    b, c = paired.only_challenger_fails, paired.only_champion_fails
    return _one_sided(c, b + c)


def held_out_test(paired: PairedEvaluation, gate: GateConfig) -> GateTest:
    """The held-out test: passed if the challenger fails significantly less (`fails_less_p` below
    ``gate.alpha``).

    Args:
        paired: the two policies on the gate's held-out scenarios.
        gate: the gate's settings.
    """
    p = fails_less_p(paired)
    passed = p < gate.alpha
    reason = (
        f"fails less on the held-out test (McNemar p = {p:.3g} < α = {gate.alpha})"
        if passed
        else f"does not fail significantly less on the held-out test (p = {p:.3g} ≥ α = "
        f"{gate.alpha})"
    )
    return GateTest(
        name="held-out test",
        paired=paired,
        p_value=p,
        alpha=gate.alpha,
        passed=passed,
        reason=reason,
    )


def _restricted(b: np.ndarray, c: np.ndarray, n: int, margin: float) -> np.ndarray:
    # the positive root of 2n x² + (−(b + c) + (2n − b + c) δ) x − c δ (1 − δ) = 0
    slope = -(b + c) + (2.0 * n - b + c) * margin
    return (-slope + np.sqrt(slope * slope + 8.0 * n * c * margin * (1.0 - margin))) / (4.0 * n)


def _score(b: np.ndarray, c: np.ndarray, n: int, margin: float) -> np.ndarray:
    spread = np.sqrt(n * (2.0 * _restricted(b, c, n, margin) + margin * (1.0 - margin)))
    return (b - c - n * margin) / spread


def restricted_rate(b: int, c: int, n: int, margin: float) -> float:
    """The maximum-likelihood probability that only the champion fails, under "only the
    challenger fails" being exactly ``margin`` more likely (the null of `not_worse_p`).

    Args:
        b: scenarios only the challenger fails.
        c: scenarios only the champion fails.
        n: scenarios played.
        margin: the non-inferiority margin ``δ`` (0 < δ < 1).
    """
    return float(_restricted(np.asarray(b), np.asarray(c), n, margin))


def not_worse_p(paired: PairedEvaluation, margin: float) -> float:
    """One-sided p-value of "the challenger fails at most ``margin`` more than the champion"
    (Tango's score test of paired proportions; small: shown not worse).

    Args:
        paired: the two policies' paired counts.
        margin: the non-inferiority margin ``δ`` on the failure rate (0 < δ < 1).
    """
    b, c = np.asarray(paired.only_challenger_fails), np.asarray(paired.only_champion_fails)
    return float(norm.cdf(_score(b, c, paired.scenarios, margin)))


def not_worse_power(scenarios: int, margin: float, alpha: float) -> float:
    """The smallest probability, over the two policies' common failure rate, that
    `not_worse_p` is below ``alpha`` for a challenger exactly as good as the champion, the two
    failing independently (the rate 1/2 gives the most discordant pairs, hence the least
    power; policies that fail on the same scenarios give fewer and more power). Exact: a sum
    over the discordant pairs ``d ~ Binomial(n, 1/2)`` and the challenger's share of them
    ``b ~ Binomial(d, 1/2)``.

    Args:
        scenarios: the archive scenarios played.
        margin: the non-inferiority margin.
        alpha: the test's level.
    """
    d = np.arange(scenarios + 1)
    weights = binom.pmf(d, scenarios, 0.5)
    total = 0.0
    for discordant, weight in zip(d[weights > 1e-12], weights[weights > 1e-12], strict=True):
        b = np.arange(discordant + 1)
        shown = norm.cdf(_score(b, discordant - b, scenarios, margin)) < alpha
        total += weight * float(np.sum(binom.pmf(b[shown], discordant, 0.5)))
    return total


def archive_test(paired: PairedEvaluation, gate: GateConfig) -> GateTest:
    """The failure archive test: passed if the challenger is shown not worse than the champion
    by more than ``gate.archive_margin`` (`not_worse_p` below ``gate.archive_alpha``); with
    fewer than ``gate.archive_min_size`` scenarios it cannot veto (``binding`` False) and its
    reason says what it found.

    Args:
        paired: the two policies on the failure archive.
        gate: the gate's settings.
    """
    p = not_worse_p(paired, gate.archive_margin)
    shown = p < gate.archive_alpha
    margin = f"{100 * gate.archive_margin:g} points"
    found = (
        f"is not worse on the failure archive by more than {margin} (non-inferiority p = "
        f"{p:.3g} < α = {gate.archive_alpha})"
        if shown
        else f"is not shown to be within {margin} of the champion on the failure archive "
        f"(non-inferiority p = {p:.3g} ≥ α = {gate.archive_alpha})"
    )
    binding = paired.scenarios >= gate.archive_min_size
    if binding:
        reason = found if shown else f"{found}: a regression"
    else:
        reason = (
            f"{found}; only a warning: {paired.scenarios} archive scenarios, fewer than "
            f"archive_min_size = {gate.archive_min_size}"
        )
    return GateTest(
        name="failure archive",
        paired=paired,
        p_value=p,
        alpha=gate.archive_alpha,
        passed=shown or not binding,
        reason=reason,
        binding=binding,
    )


def decide(
    held_out: PairedEvaluation,
    archive: PairedEvaluation | None,
    gate: GateConfig,
    *,
    champion: str,
    challenger: str,
    stream: int,
    archive_version: int,
    power: PowerStatement,
    archive_left_out: int = 0,
) -> GateDecision:
    """Promote only if the challenger passes both tests and keeps the reward margin.

    Args:
        held_out: the two policies on the gate's held-out scenarios.
        archive: the two on the failure archive (None: no archive test).
        gate: the gate's settings.
        champion: the champion's ``models:/`` URI.
        challenger: the challenger's ``models:/`` URI.
        stream: the held-out test's seed stream (the gate number).
        archive_version: the archive version played.
        power: what the held-out test could detect (`power_statement`).
        archive_left_out: archive scenarios not played (the two policies' own test failures).
    """
    test = held_out_test(held_out, gate)
    regression = archive_test(archive, gate) if archive is not None else None
    allowed = gate.reward_margin * abs(held_out.champion_reward)
    reward_ok = held_out.challenger_reward >= held_out.champion_reward - allowed
    reasons = [test.reason]
    if regression is not None:
        reasons.append(regression.reason)
    if not reward_ok:
        reasons.append(
            f"its reward {held_out.challenger_reward:.1f} is more than {allowed:.1f} below the "
            f"champion's {held_out.champion_reward:.1f}"
        )
    promote = test.passed and reward_ok and (regression is None or regression.passed)
    verdict: Verdict = "promoted" if promote else "rejected"
    return GateDecision(
        verdict=verdict,
        reason="The challenger " + "; ".join(reasons),
        champion=champion,
        challenger=challenger,
        test=test,
        archive=regression,
        reward_ok=reward_ok,
        stream=stream,
        archive_version=archive_version,
        archive_left_out=archive_left_out,
        power=power,
        gate=gate,
    )


def mcnemar_power(
    scenarios: int, champion_rate: float, challenger_rate: float, alpha: float
) -> float:
    """Probability that the one-sided exact McNemar test at ``alpha`` finds the challenger
    failing less, with ``scenarios`` paired scenarios, the two policies failing independently
    at these rates.

    Args:
        scenarios: the paired scenarios.
        champion_rate: the champion's failure rate.
        challenger_rate: the challenger's failure rate.
        alpha: the test's level.
    """
    only_champion = champion_rate * (1.0 - challenger_rate)
    only_challenger = challenger_rate * (1.0 - champion_rate)
    discordance = only_champion + only_challenger
    if discordance <= 0:
        return 0.0
    share = only_champion / discordance
    d = np.arange(scenarios + 1)
    # smallest k with P(X >= k | d, 1/2) < alpha: the promotions among d discordant pairs
    k = binom.isf(alpha, d, 0.5) + 1
    k = np.where(binom.sf(k - 1, d, 0.5) >= alpha, k + 1, k)
    detect = np.where(d > 0, binom.sf(k - 1, d, share), 0.0)
    return float(np.sum(binom.pmf(d, scenarios, discordance) * detect))


def detectable_drop(
    scenarios: int, champion_rate: float, alpha: float, power: float = 0.8
) -> float | None:
    """The smallest drop in failure rate detected with ``power`` (None: not even a challenger
    that never fails would be).

    Args:
        scenarios: the paired scenarios.
        champion_rate: the champion's failure rate.
        alpha: the test's level.
        power: the power asked for.
    """
    if champion_rate <= 0 or mcnemar_power(scenarios, champion_rate, 0.0, alpha) < power:
        return None
    low, high = 0.0, champion_rate
    while high - low > 1e-4:
        mid = (low + high) / 2
        if mcnemar_power(scenarios, champion_rate, champion_rate - mid, alpha) >= power:
            high = mid
        else:
            low = mid
    return high


def gate_size(champion_rate: float, drop: float, alpha: float, power: float, most: int) -> int:
    """Scenarios the held-out test needs to detect ``drop`` with ``power`` (at most ``most``).

    Args:
        champion_rate: the champion's failure rate.
        drop: the drop in failure rate to detect.
        alpha: the test's level.
        power: the power asked for.
        most: the most scenarios the gate may play.
    """
    target = max(champion_rate - drop, 0.0)
    if mcnemar_power(most, champion_rate, target, alpha) < power:
        return most
    low, high = 1, most
    while low < high:
        mid = (low + high) // 2
        if mcnemar_power(mid, champion_rate, target, alpha) >= power:
            high = mid
        else:
            low = mid + 1
    return low


def power_statement(
    champion_rate: float | None, gate: GateConfig, archive_scenarios: int | None = None
) -> PowerStatement:
    """How many scenarios the gate plays and the drop it can detect, from the champion's
    recorded failure rate (None: unknown, the gate plays ``test_size``), and, given the
    archive's size, the archive test's power (`not_worse_power`; None below
    ``archive_min_size``, where it cannot veto).

    Args:
        champion_rate: the champion's recorded failure rate (None: unknown).
        gate: the gate's settings (with ``detectable_drop``, the gate is sized for it).
        archive_scenarios: the archive scenarios the gate will play (None: not stated).
    """
    size = gate.test_size
    if gate.detectable_drop is not None and champion_rate is not None:
        size = gate_size(
            champion_rate, gate.detectable_drop, gate.alpha, gate.power, gate.max_test_size
        )
    drop = None
    if champion_rate is not None:
        drop = detectable_drop(size, champion_rate, gate.alpha, gate.power)
    archive_power = None
    if archive_scenarios is not None and archive_scenarios >= gate.archive_min_size:
        archive_power = not_worse_power(archive_scenarios, gate.archive_margin, gate.archive_alpha)
    return PowerStatement(
        champion_failure_rate=champion_rate,
        scenarios=size,
        alpha=gate.alpha,
        power=gate.power,
        detectable_drop=drop,
        archive_scenarios=archive_scenarios,
        archive_power=archive_power,
    )
