"""The promotion gate: is a challenger policy better than the champion on the same scenarios?

Both policies play the same list of scenarios (the held-out test set and the failure archive).
The scenarios where exactly one of them fails are the discordant pairs: ``b`` the champion
passes and the challenger fails (they count against the challenger), ``c`` the reverse. Under
"neither is better" each discordant pair goes either way with probability 1/2, so the exact
McNemar test of "the challenger fails less" is the one-sided binomial test of ``c`` out of
``b + c``. The challenger is promoted only when that p-value is below ``alpha`` AND its mean
reward is not lower than the champion's by more than ``reward_tolerance`` × |champion reward|.
"""

from __future__ import annotations

from collections.abc import Sequence

from scipy.stats import binomtest

from gc_lib.rl.rollout import EpisodeResult
from schemas.promotion import GateConfig, GateDecision, PairedEvaluation


def paired_evaluation(
    champion: Sequence[EpisodeResult], challenger: Sequence[EpisodeResult]
) -> PairedEvaluation:
    """Counts of the two policies' outcomes on the same scenarios, in the same order."""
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


def mcnemar_p_value(only_challenger_fails: int, only_champion_fails: int) -> float:
    """One-sided exact McNemar p-value of "the challenger fails less" (1.0 with no
    discordant pair)."""
    discordant = only_challenger_fails + only_champion_fails
    if discordant == 0:
        return 1.0
    return float(binomtest(only_champion_fails, discordant, 0.5, alternative="greater").pvalue)


def decide(paired: PairedEvaluation, gate: GateConfig) -> GateDecision:
    """Promote, or keep the champion, and say why."""
    p_value = mcnemar_p_value(paired.only_challenger_fails, paired.only_champion_fails)
    allowed = gate.reward_tolerance * abs(paired.champion_reward)
    reward_ok = paired.challenger_reward >= paired.champion_reward - allowed
    fails_less = p_value < gate.alpha
    promote = fails_less and reward_ok
    if promote:
        reason = (
            f"fails less (McNemar p = {p_value:.3g} < α = {gate.alpha}) and its reward is "
            "within the tolerance"
        )
    elif not fails_less:
        reason = f"does not fail significantly less (McNemar p = {p_value:.3g} ≥ α = {gate.alpha})"
    else:
        reason = (
            f"fails less (p = {p_value:.3g}) but its reward {paired.challenger_reward:.1f} is "
            f"more than {allowed:.1f} below the champion's {paired.champion_reward:.1f}"
        )
    return GateDecision(promote=promote, p_value=p_value, reason=reason, paired=paired, gate=gate)
