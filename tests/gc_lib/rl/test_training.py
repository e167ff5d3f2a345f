"""Training carries the agent, optimiser state and replay buffer across epochs; the training
environment plays the curriculum as the consumption rule says, and measures what it played."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from gc_lib.benchmarks import make_env
from gc_lib.genome.distance import genetic_distance
from gc_lib.methods.method import training_schedule
from gc_lib.methods.registry import get_method
from gc_lib.rl.agents import load_agent
from gc_lib.rl.checkpoint_files import BUFFER_SUFFIX, POLICY
from gc_lib.rl.interface import CurriculumRequest
from gc_lib.rl.rollout import RolloutPool
from gc_lib.rl.scenarios import ScenarioSampler
from gc_lib.rl.schedules import (
    CurriculumSchedule,
    MixedSchedule,
    RandomSchedule,
    ScheduledScenarios,
)
from gc_lib.rl.training import initial_checkpoint, train_epoch, warm_start_checkpoint
from schemas import Genome
from schemas.config import RunConfig
from schemas.presets import build_config
from tests.agent_state import BACKENDS, optimiser_steps, same_weights


def test_scheduled_env_serves_curriculum_in_order_and_cycles() -> None:
    sampler = ScenarioSampler("lunar-lander")
    rng = np.random.default_rng(0)
    curriculum = [sampler.random(rng) for _ in range(3)]
    env = ScheduledScenarios(make_env("lunar-lander"), CurriculumSchedule(curriculum))
    served = []
    for _ in range(7):
        env.reset(seed=123)  # a seed from the RL library must not change the scenario
        env.step(np.zeros(2, dtype=np.float32))
        served.append(env.unwrapped.genome)
    assert served == [curriculum[i % 3] for i in range(7)]
    distances = [genetic_distance(a, b) for a, b in itertools.pairwise(served)]
    assert env.mean_genetic_distance == pytest.approx(np.mean(distances)) == 17.0
    assert env.coverage == 1.0 and env.played == 7


def test_a_reset_without_a_step_is_not_played() -> None:
    """SB3 resets right after an epoch's last step: that scenario is not counted as played."""
    sampler = ScenarioSampler("lunar-lander")
    curriculum = [sampler.random(np.random.default_rng(0)) for _ in range(4)]
    schedule = CurriculumSchedule(curriculum)
    env = ScheduledScenarios(make_env("lunar-lander"), schedule)
    env.reset()
    env.step(np.zeros(2, dtype=np.float32))
    env.reset()
    assert schedule.played == {0} and env.coverage == 0.25 and env.played == 1
    assert env.mean_genetic_distance == 0.0


def test_genetic_distance_in_training_is_between_realised_scenarios() -> None:
    """An empty genome, its realised form and that form with two genes it never draws, played
    one after the other: the same scenario three times, distance 0."""
    empty = Genome(benchmark="lunar-lander", seed=5)  # every draw from the seed's stream
    realised = ScenarioSampler("lunar-lander").genome(5)  # 17 genes: one per draw
    longer = realised.with_genes((*realised.genes, 0.5, 0.25))
    schedule = CurriculumSchedule([empty, realised, longer])
    env = ScheduledScenarios(make_env("lunar-lander"), schedule)
    for _ in range(3):
        env.reset()
        env.step(np.zeros(2, dtype=np.float32))
    assert genetic_distance(empty, realised) == 17  # the raw genes differ everywhere
    assert genetic_distance(realised, longer) == 2
    assert env.mean_genetic_distance == 0.0


def _curriculum(n: int) -> list[Genome]:
    sampler = ScenarioSampler("lunar-lander")
    rng = np.random.default_rng(0)
    return [sampler.random(rng) for _ in range(n)]


def test_consumption_generation_keeps_order_shuffled_and_sized_permute_per_epoch() -> None:
    curriculum = _curriculum(20)
    config = build_config("lunar-lander", "smoke", method="gc", seed=3)

    def played(consumption: str, epoch: int) -> list[Genome]:
        cfg = config.model_copy(
            update={"ga": config.ga.model_copy(update={"consumption": consumption})}
        )
        schedule = training_schedule(cfg, epoch, curriculum)
        return [schedule.next() for _ in range(20)]

    assert played("generation", 1) == curriculum
    first = played("shuffled", 1)
    assert first != curriculum and sorted(g.seed for g in first) == sorted(
        g.seed for g in curriculum
    )
    assert played("shuffled", 1) == first  # seeded by (run seed, epoch): a resume replays it
    assert played("shuffled", 2) != first
    assert played("sized", 1) == first  # sized plays its (smaller) curriculum in a seeded order


def _timeout_config(consumption: str, **overrides: object) -> RunConfig:
    """Every episode ends at its 5-step budget (the lander cannot land or crash that fast), so
    an epoch of 40 steps plays exactly 8 episodes."""
    config = build_config(
        "lunar-lander",
        "smoke",
        overrides={
            "steps_per_epoch": 40,
            "env.max_episode_steps": 5,
            "ga.consumption": consumption,
            **overrides,
        },
    )
    return config


@pytest.mark.parametrize(
    ("consumption", "expected"), [("generation", list(range(8))), ("shuffled", None)]
)
def test_generation_and_shuffled_play_the_first_episodes_worth(
    tmp_path, consumption: str, expected: list[int] | None
) -> None:
    config = _timeout_config(consumption)
    curriculum = _curriculum(20)
    schedule = training_schedule(config, 1, curriculum)
    initial_checkpoint(config, tmp_path / "0")
    stats = train_epoch(config, 1, schedule, tmp_path / "0", tmp_path / "1")
    assert stats.episodes == 8 and stats.curriculum_coverage == 8 / 20
    assert isinstance(schedule, CurriculumSchedule)
    order = expected if expected is not None else schedule.order[:8]
    assert schedule.played == set(order)
    if expected is None:
        assert schedule.order != list(range(20))


def test_sized_curriculum_is_played_whole(tmp_path, engines_off) -> None:
    """The GA sizes the curriculum to the epoch's expected episodes: 40 steps / 5 per episode."""
    config = _timeout_config("sized")
    result = get_method(config.method).curriculum(
        CurriculumRequest(
            config, 1, engines_off, RolloutPool("lunar-lander", 8, max_episode_steps=5)
        )
    )
    assert len(result.genomes) == 8 and result.stats.extra["curriculum_target"] == 8.0
    schedule = training_schedule(config, 1, result.realised)
    initial_checkpoint(config, tmp_path / "0")
    stats = train_epoch(config, 1, schedule, tmp_path / "0", tmp_path / "1")
    assert stats.episodes == 8 and stats.curriculum_coverage == 1.0


def test_random_share_mixes_fresh_scenarios_into_training(tmp_path) -> None:
    config = _timeout_config("generation", **{"ga.random_share": 0.5, "steps_per_epoch": 200})
    curriculum = _curriculum(100)
    schedule = training_schedule(config, 1, curriculum)
    assert isinstance(schedule, MixedSchedule)
    initial_checkpoint(config, tmp_path / "0")
    stats = train_epoch(config, 1, schedule, tmp_path / "0", tmp_path / "1")
    assert stats.episodes == 40
    from_curriculum = 40 - stats.random_episodes
    assert 10 <= stats.random_episodes <= 30  # Binomial(40, 0.5): outside is p < 0.002
    # generation order: the curriculum episodes played exactly its first scenarios
    assert schedule.curriculum.played == set(range(from_curriculum))
    assert stats.curriculum_coverage == from_curriculum / 100


def test_random_schedule_draws_fresh_scenarios() -> None:
    schedule = RandomSchedule(ScenarioSampler("lunar-lander"), np.random.default_rng(0))
    genomes = [schedule.next() for _ in range(5)]
    assert len({g.seed for g in genomes}) == 5
    with pytest.raises(ValueError, match="at least one genome"):
        CurriculumSchedule([])


@pytest.mark.parametrize("backend", BACKENDS)
def test_two_epochs_continue_agent_buffer_and_optimiser(tmp_path, backend: str) -> None:
    config = build_config(
        "lunar-lander", "smoke", overrides={"steps_per_epoch": 250, "agent.backend": backend}
    )
    sampler = ScenarioSampler("lunar-lander")
    curriculum = [sampler.random(np.random.default_rng(1)) for _ in range(4)]
    initial_checkpoint(config, tmp_path / "0")
    first = train_epoch(config, 1, CurriculumSchedule(curriculum), tmp_path / "0", tmp_path / "1")
    second = train_epoch(config, 2, CurriculumSchedule(curriculum), tmp_path / "1", tmp_path / "2")
    assert (first.total_steps, second.total_steps) == (250, 500)
    model = load_agent(config.agent, tmp_path / "2", with_buffer=True)
    assert model.num_timesteps == 500
    assert model.replay_buffer.size() == 500  # epoch 1's transitions are still there
    # Adam's step counter proves the optimiser state carried over: one gradient step per env
    # step after learning_starts (100), i.e. 150 + 250.
    assert optimiser_steps(model) == 400
    assert second.episodes >= 1 and second.failures <= second.episodes


@pytest.mark.parametrize(("backend", "fused"), [("sb3", 1), ("sbx", 1), ("sbx", 8)])
def test_epoch_is_reproducible_from_its_checkpoint(tmp_path, backend: str, fused: int) -> None:
    """Training an epoch twice from the same checkpoint gives the same weights (resume-safe)."""
    overrides = {"steps_per_epoch": 200, "agent.backend": backend}
    overrides |= {"agent.train_freq": fused, "agent.gradient_steps": fused}
    config = build_config("lunar-lander", "smoke", overrides=overrides)
    curriculum = [ScenarioSampler("lunar-lander").random(np.random.default_rng(2))]
    initial_checkpoint(config, tmp_path / "0")
    for out in ("a", "b"):
        train_epoch(config, 1, CurriculumSchedule(curriculum), tmp_path / "0", tmp_path / out)
    a, b = (load_agent(config.agent, tmp_path / out) for out in ("a", "b"))
    assert same_weights(a, b)
    assert not same_weights(a, load_agent(config.agent, tmp_path / "0"))  # it did train


@pytest.mark.parametrize("backend", BACKENDS)
def test_heuristic_warmup_fills_the_buffer_with_the_controllers_actions(tmp_path, backend) -> None:
    from gc_lib.benchmarks.lunar_lander import heuristic_actions

    overrides = {"steps_per_epoch": 150, "agent.backend": backend}
    overrides |= {"agent.warmup_actions": "heuristic", "agent.learning_starts": 100}
    config = build_config("lunar-lander", "smoke", overrides=overrides)
    curriculum = [ScenarioSampler("lunar-lander").random(np.random.default_rng(3))]
    initial_checkpoint(config, tmp_path / "0")
    train_epoch(config, 1, CurriculumSchedule(curriculum), tmp_path / "0", tmp_path / "1")
    buffer = load_agent(config.agent, tmp_path / "1", with_buffer=True).replay_buffer
    observations, actions = buffer.observations[:150, 0], buffer.actions[:150, 0]
    expected = heuristic_actions(observations[:100])
    assert np.allclose(actions[:100], np.clip(expected, -1, 1), atol=1e-6)  # the warm-up
    assert not np.allclose(
        actions[100:150], np.clip(heuristic_actions(observations[100:150]), -1, 1)
    )
    with pytest.raises(ValueError, match=r"agent.warmup_actions: hopper has no hand-written"):
        build_config("hopper", "smoke", overrides={"agent.warmup_actions": "heuristic"})


@pytest.mark.parametrize("backend", BACKENDS)
def test_warm_start_without_a_buffer_refills_it_before_any_update(tmp_path, backend) -> None:
    config = build_config(
        "lunar-lander", "smoke", overrides={"steps_per_epoch": 250, "agent.backend": backend}
    )
    curriculum = [ScenarioSampler("lunar-lander").random(np.random.default_rng(4))]
    initial_checkpoint(config, tmp_path / "0")
    train_epoch(config, 1, CurriculumSchedule(curriculum), tmp_path / "0", tmp_path / "1")
    (tmp_path / "1" / f"{POLICY}{BUFFER_SUFFIX}").unlink()  # as a selected, not last, epoch
    source = load_agent(config.agent, tmp_path / "1")

    carried = warm_start_checkpoint(config, tmp_path / "1", tmp_path / "start")
    assert carried == (
        "policy and optimisers; no replay buffer kept, refilled with 100 steps of the policy"
    )
    start = load_agent(config.agent, tmp_path / "start", with_buffer=True)
    assert start.replay_buffer.size() == config.agent.learning_starts == 100
    assert start.num_timesteps == source.num_timesteps + 100 == 350
    assert start.learning_starts == 100  # the refill's own threshold is not saved
    assert same_weights(start, source) and optimiser_steps(start) == optimiser_steps(source) == 150
    train_epoch(config, 2, CurriculumSchedule(curriculum), tmp_path / "start", tmp_path / "2")
    assert optimiser_steps(load_agent(config.agent, tmp_path / "2")) == 150 + 250
