"""SPDL, FPO and the fixed-length encoders they need: each mechanism tested on its own."""

from __future__ import annotations

import numpy as np
import pytest

from gc_lib.baselines.fpo import FPOState, propose
from gc_lib.baselines.spdl import (
    DiagonalGaussian,
    initial_distribution,
    spdl_update,
    target_distribution,
)
from gc_lib.benchmarks import make_env
from gc_lib.genome.encoders import ENCODERS, LAST_QUANTILE, encoder
from gc_lib.rl.scenarios import ScenarioSampler
from schemas import BENCHMARK_IDS


def test_every_benchmark_has_an_encoder_covering_its_scenarios() -> None:
    assert set(ENCODERS) == set(BENCHMARK_IDS)
    for benchmark, enc in ENCODERS.items():
        indices = sorted(i for g in enc.groups for i in g.indices)
        assert indices == list(range(enc.length)), benchmark
        sampler = ScenarioSampler(benchmark)
        lengths = [len(sampler.random(np.random.default_rng(s))) for s in range(30)]
        assert max(lengths) <= enc.length
        genome = enc.genome(np.linspace(-0.5, 1.5, enc.length), seed=3)
        assert len(genome) == enc.length and max(genome.genes) == LAST_QUANTILE


def test_lunar_lander_easy_context_is_flat_still_and_nominal() -> None:
    enc = encoder("lunar-lander")
    env = make_env("lunar-lander")
    obs, info = env.reset(options={"genome": enc.genome(enc.easy_context(), seed=0)})
    heights = {round(poly[0][1], 9) for poly in env.sky_polys}
    assert len(heights) == 1  # flat ground
    assert obs[2] == pytest.approx(0.0, abs=1e-6)  # no initial push
    assert info["failure_step"] == 399 and info["failure_severity"] == pytest.approx(1.0)


def test_interpolation_between_easy_and_stock() -> None:
    enc = encoder("lunar-lander")
    u = np.random.default_rng(0).random(enc.length)
    assert np.allclose(enc.interpolate(np.ones(len(enc.groups)), u), u)
    easy = enc.interpolate(np.zeros(len(enc.groups)), u)
    assert np.allclose(easy[:12], 0.5) and easy[15] == u[15]  # the motor has no easy end


def _returns(contexts: np.ndarray) -> np.ndarray:
    """A task that gets harder away from 0.2 in every dimension."""
    return 100.0 - 300.0 * np.abs(contexts - 0.2).mean(axis=1)


def test_spdl_update_respects_the_kl_bound_and_follows_performance() -> None:
    rng = np.random.default_rng(0)
    old = DiagonalGaussian(np.full(3, 0.6), np.full(3, 0.1))
    contexts = old.sample(rng, 400)
    update = spdl_update(old, target_distribution(3), contexts, _returns(contexts), 90.0, 0.05)
    assert update.mode == "improve_performance"
    assert update.kl_step <= 0.05 + 1e-9
    assert np.all(update.distribution.mean < old.mean)  # towards the high-return region


def test_spdl_approaches_the_target_once_performance_is_reached() -> None:
    rng = np.random.default_rng(1)
    target = target_distribution(3)
    old = DiagonalGaussian(np.full(3, 0.2), np.full(3, 0.05))
    contexts = old.sample(rng, 400)
    update = spdl_update(old, target, contexts, _returns(contexts), 50.0, 0.05)
    assert update.mode == "approach_target"
    assert update.kl_step <= 0.05 + 1e-9
    assert update.kl_to_target < old.kl(target)
    assert update.expected_return >= 50.0 - 1e-6


def test_spdl_initial_distribution_is_easy_where_it_can_be() -> None:
    enc = encoder("lunar-lander")
    has_easy = np.array([g.easy is not None for g in enc.groups for _ in g.indices])
    dist = initial_distribution(enc.easy_context(), has_easy)
    assert dist.std[15] == pytest.approx(target_distribution(17).std[15])
    assert dist.std[16] == 0.05 and dist.mean[16] == LAST_QUANTILE


def test_fpo_initial_design_then_gp_finds_the_best_difficulty() -> None:
    rng = np.random.default_rng(0)
    state = FPOState()
    assert propose(state, np.zeros(2), 1, rng).shape == (1,)  # random before any observation
    for psi in np.linspace(0.0, 1.0, 11):
        state.last = {"psi": [psi], "fingerprint": [0.1, -0.2], "validation_return": 0.0}
        state.record(validation_return=-100.0 * (psi - 0.7) ** 2)
    assert len(state.observations) == 11
    best = propose(state, np.array([0.1, -0.2]), 1, rng)
    assert abs(float(best[0]) - 0.7) < 0.2


def test_poet_novelty_and_mutation() -> None:
    from gc_lib.baselines.poet import mutate, novelty

    archive = [[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]
    assert novelty([0.0, 0.0], archive) == pytest.approx((0 + 1 + 1) / 3)
    rng = np.random.default_rng(0)
    children = [mutate([0.5, 0.5, 0.5], [0, 2], 0.1, rng) for _ in range(200)]
    assert all(c[1] == 0.5 for c in children)  # untunable group untouched
    assert all(c != [0.5, 0.5, 0.5] for c in children)  # at least one group moves
    assert all(0.0 <= v <= 1.0 for c in children for v in c)


def test_poet_evolution_admits_the_most_novel_child_and_caps_pairs(tmp_path) -> None:
    from gc_lib.baselines.poet import POETState, evolve
    from gc_lib.rl.rollout import RolloutPool
    from gc_lib.rl.training import initial_checkpoint
    from schemas.presets import build_config

    config = build_config(
        "lunar-lander",
        "smoke",
        method="poet",
        overrides={
            "baselines.poet_reward_range": [-1e9, 1e9],  # every child meets the criterion
            "baselines.poet_interval": 1,
            "baselines.poet_max_pairs": 2,
            "env.max_episode_steps": 30,
        },
    )
    epochs = tmp_path / "epochs"
    initial_checkpoint(config, epochs / "0000")
    for epoch in ("0001", "0002"):  # stand-ins for the agents trained in epochs 1 and 2
        (epochs / epoch).mkdir()
        for name in ("poet_0", "poet_1", "poet_2"):
            for suffix in (".zip", ".buffer.pkl"):
                (epochs / epoch / f"{name}{suffix}").write_bytes(
                    (epochs / "0000" / f"policy{suffix}").read_bytes()
                )
    pool = RolloutPool("lunar-lander", 20, max_episode_steps=30)
    state = POETState.from_dict(None, groups=5)
    assert [p.difficulty for p in state.pairs] == [[0.0] * 5]
    checkpoint = lambda epoch: epochs / f"{epoch:04d}"  # noqa: E731
    state, info = evolve(config, 1, state, pool, checkpoint)  # epoch 1: no evolution
    assert info["admitted"] == 0 and len(state.pairs) == 1
    state, info = evolve(config, 2, state, pool, checkpoint)
    assert info["admitted"] == 1 and len(state.pairs) == 2 and len(state.archive) == 2
    child = state.pairs[1]
    assert child.id == 1 and child.difficulty != [0.0] * 5 and child.source_epoch == 1
    state, info = evolve(config, 3, state, pool, checkpoint)
    assert len(state.pairs) == 2 and [p.id for p in state.pairs] == [1, 2]  # oldest retired
    assert len(state.archive) == 3


def test_poet_scores_each_pair_on_its_own_environment_once(tmp_path) -> None:
    """No parent meets the criterion (nothing is admitted): the rollouts are exactly each
    pair's own score, then each pair scored on the other's environment for the transfer."""
    from gc_lib.baselines.poet import EVALUATION_EPISODES, Pair, POETState, evolve
    from gc_lib.rl.rollout import RolloutPool
    from gc_lib.rl.training import initial_checkpoint
    from schemas.presets import build_config

    config = build_config(
        "lunar-lander",
        "smoke",
        method="poet",
        overrides={
            "baselines.poet_reward_range": [1e9, 2e9],  # no agent scores that much
            "baselines.poet_interval": 1,
            "env.max_episode_steps": 30,
        },
    )
    epochs = tmp_path / "epochs"
    initial_checkpoint(config, epochs / "0000")
    (epochs / "0001").mkdir()
    for name in ("poet_0", "poet_1"):
        (epochs / "0001" / f"{name}.zip").write_bytes((epochs / "0000" / "policy.zip").read_bytes())
    state = POETState([Pair(0, [0.0] * 5, 0, "policy"), Pair(1, [0.5] * 5, 0, "policy")], [], 2)
    played: list[tuple[int, list]] = []

    class Recording(RolloutPool):
        def run(self, genomes, policy, progress=None):
            played.append((id(policy), list(genomes)))
            return super().run(genomes, policy, progress)

    pool = Recording("lunar-lander", 20, max_episode_steps=30)
    _, info = evolve(config, 2, state, pool, lambda epoch: epochs / f"{epoch:04d}")
    assert info["admitted"] == 0
    assert pool.episodes == (2 + 2) * EVALUATION_EPISODES
    # every comparison is on common scenarios: the two agents scored on an environment
    # played the very same scenarios (one set per environment, two sets in all)
    sets = {tuple((g.seed, g.genes) for g in genomes) for _, genomes in played}
    assert len(played) == 4 and len(sets) == 2
    assert len({policy for policy, _ in played}) == 2
