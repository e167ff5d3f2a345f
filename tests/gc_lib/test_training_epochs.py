"""Training carries the agent, optimiser state and replay buffer across epochs; the training
environment serves the curriculum in generation order."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from gc_lib.agents import load_agent
from gc_lib.benchmarks import make_env
from gc_lib.genetic_distance import genetic_distance
from gc_lib.methods import training_schedule
from gc_lib.scenarios import ScenarioSampler
from gc_lib.schedules import CurriculumSchedule, RandomSchedule, ScheduledScenarios
from gc_lib.training import initial_checkpoint, train_epoch
from schemas import Genome
from schemas.config import RunConfig
from schemas.presets import build_config


def test_scheduled_env_serves_curriculum_in_order_and_cycles() -> None:
    sampler = ScenarioSampler("lunar-lander")
    rng = np.random.default_rng(0)
    curriculum = [sampler.random(rng) for _ in range(3)]
    env = ScheduledScenarios(make_env("lunar-lander"), CurriculumSchedule(curriculum))
    served = []
    for _ in range(7):
        env.reset(seed=123)  # a seed from the RL library must not change the scenario
        served.append(env.unwrapped.genome)
    assert served == [curriculum[i % 3] for i in range(7)]
    distances = [genetic_distance(a, b) for a, b in itertools.pairwise(served)]
    assert env.mean_genetic_distance == pytest.approx(np.mean(distances))


def test_training_order_generation_keeps_order_and_shuffled_permutes_per_epoch() -> None:
    sampler = ScenarioSampler("lunar-lander")
    rng = np.random.default_rng(0)
    curriculum = [sampler.random(rng) for _ in range(20)]
    config = build_config("lunar-lander", "smoke", method="gc", seed=3)

    def played(cfg: RunConfig, epoch: int) -> list[Genome]:
        schedule = training_schedule(cfg, epoch, curriculum)
        return [schedule.next() for _ in range(20)]

    assert played(config, 1) == curriculum
    shuffled = config.model_copy(
        update={"ga": config.ga.model_copy(update={"training_order": "shuffled"})}
    )
    first = played(shuffled, 1)
    assert first != curriculum and sorted(g.seed for g in first) == sorted(
        g.seed for g in curriculum
    )
    assert played(shuffled, 1) == first  # seeded by (run seed, epoch): a resume replays it
    assert played(shuffled, 2) != first


def test_random_schedule_draws_fresh_scenarios() -> None:
    schedule = RandomSchedule(ScenarioSampler("lunar-lander"), np.random.default_rng(0))
    genomes = [schedule.next() for _ in range(5)]
    assert len({g.seed for g in genomes}) == 5
    with pytest.raises(ValueError, match="at least one genome"):
        CurriculumSchedule([])


def test_two_epochs_continue_agent_buffer_and_optimiser(tmp_path) -> None:
    config = build_config("lunar-lander", "smoke", overrides={"steps_per_epoch": 250})
    sampler = ScenarioSampler("lunar-lander")
    curriculum = [sampler.random(np.random.default_rng(1)) for _ in range(4)]
    initial_checkpoint(config, tmp_path / "0")
    first = train_epoch(config, 1, CurriculumSchedule(curriculum), tmp_path / "0", tmp_path / "1")
    second = train_epoch(config, 2, CurriculumSchedule(curriculum), tmp_path / "1", tmp_path / "2")
    assert (first.total_steps, second.total_steps) == (250, 500)
    model = load_agent("sac", tmp_path / "2", with_buffer=True)
    assert model.num_timesteps == 500
    assert model.replay_buffer.size() == 500  # epoch 1's transitions are still there
    # Adam's step counter proves the optimiser state carried over: one gradient step per env
    # step after learning_starts (100), i.e. 150 + 250.
    state = model.actor.optimizer.state_dict()["state"]
    assert int(next(iter(state.values()))["step"]) == 400
    assert second.episodes >= 1 and second.failures <= second.episodes


def test_epoch_is_reproducible_from_its_checkpoint(tmp_path) -> None:
    """Training an epoch twice from the same checkpoint gives the same weights (resume-safe)."""
    config = build_config("lunar-lander", "smoke", overrides={"steps_per_epoch": 200})
    curriculum = [ScenarioSampler("lunar-lander").random(np.random.default_rng(2))]
    initial_checkpoint(config, tmp_path / "0")
    for out in ("a", "b"):
        train_epoch(config, 1, CurriculumSchedule(curriculum), tmp_path / "0", tmp_path / out)
    a = load_agent("sac", tmp_path / "a").policy.state_dict()
    b = load_agent("sac", tmp_path / "b").policy.state_dict()
    assert all(np.array_equal(a[k].numpy(), b[k].numpy()) for k in a)
