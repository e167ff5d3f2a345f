"""Genetic Curriculum on stock gymnasium environments outside the paper, with no encoder: the
scenario is what the environment draws from np_random."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from scipy import stats

import tests.envs.gusty  # noqa: F401  (registers Gusty-v0, Exotic-v0)
from gc_lib.benchmarks import make_env
from gc_lib.rl.replay import replay_genome
from gc_lib.rl.scenarios import ScenarioSampler
from schemas import Genome
from schemas.config import FailureSpec

STOCK = ["Pendulum-v1", "MountainCarContinuous-v0", "InvertedPendulum-v5", "Acrobot-v1"]
DRAWS = {"Pendulum-v1": 2, "MountainCarContinuous-v0": 1, "InvertedPendulum-v5": 4, "Acrobot-v1": 4}


@pytest.mark.parametrize("env_id", STOCK)
def test_the_empty_genome_is_the_stock_reset_bit_for_bit(env_id: str) -> None:
    env, stock = make_env(env_id), gym.make(env_id)
    for seed in (0, 1, 7, 12345):
        obs, _ = env.reset(options={"genome": Genome(benchmark=env_id, seed=seed)})
        expected, _ = stock.reset(seed=seed)
        assert np.array_equal(obs, expected), (env_id, seed)
        assert len(env.recorded_genome().genes) == DRAWS[env_id]


@pytest.mark.parametrize("env_id", STOCK)
def test_random_genomes_follow_the_stock_distribution(env_id: str) -> None:
    sampler, rng = ScenarioSampler(env_id), np.random.default_rng(0)
    env = make_env(env_id)
    ours = np.array([env.reset(options={"genome": sampler.random(rng)})[0] for _ in range(300)])
    stock = gym.make(env_id)
    theirs = np.array([stock.reset(seed=10_000 + i)[0] for i in range(300)])
    for column in range(ours.shape[1]):
        if np.ptp(theirs[:, column]) == 0:  # a constant part of the start state
            assert np.array_equal(ours[:, column], theirs[:, column])
            continue
        assert stats.ks_2samp(ours[:, column], theirs[:, column]).pvalue > 0.001, column


def _wobble(observations: np.ndarray) -> np.ndarray:
    """A deterministic, state-dependent policy for continuous actions."""
    return np.tanh(observations.sum(axis=1, keepdims=True)).astype(np.float32)


@pytest.mark.parametrize(
    "env_id", ["Pendulum-v1", "MountainCarContinuous-v0", "InvertedPendulum-v5"]
)
def test_a_recorded_genome_replays_its_episode_exactly(env_id: str) -> None:
    short = Genome(benchmark=env_id, seed=42, genes=(0.9,))  # the rest from the seed's stream
    options = {"max_episode_steps": 60, "failure": FailureSpec(kind="return_below", threshold=0.0)}
    first = replay_genome(short, _wobble, env_options=options)
    again = replay_genome(first.recorded, _wobble, env_options=options)
    assert len(first.recorded.genes) == DRAWS[env_id] and first.recorded.genes[0] == 0.9
    assert np.array_equal(first.observations, again.observations)
    assert np.array_equal(first.rewards, again.rewards) and first.outcome == again.outcome


def test_a_genome_controls_the_stock_scenario() -> None:
    """Pendulum's scenario is (angle, angular velocity), uniform in [-π, π] × [-1, 1]."""
    env = make_env("Pendulum-v1")
    env.reset(options={"genome": Genome(benchmark="Pendulum-v1", seed=0, genes=(0.75, 0.5))})
    theta, velocity = env.unwrapped.state
    assert theta == pytest.approx(np.pi / 2) and velocity == 0.0


def test_scenario_draws_at_declared_steps_come_from_the_genome() -> None:
    env_id = "tests.envs.gusty:Gusty-v0"
    genome = Genome(benchmark=env_id, seed=5, genes=(0.5, 0.0))  # start at 0; gust = -2
    plain = make_env(env_id)
    gusty = make_env(env_id, scenario_steps=[3])
    for env in (plain, gusty):
        env.reset(options={"genome": genome})
        for _ in range(5):
            env.step(np.zeros(1, dtype=np.float32))
    # at a declared step every draw is scenario: the gust and that step's noise
    assert gusty.unwrapped.gust == -2.0 and gusty.tape.consumed == 3
    assert plain.tape.consumed == 1 and plain.unwrapped.gust != -2.0
    options = {"scenario_steps": [3]}
    first = replay_genome(genome.with_genes(genome.genes[:1]), _wobble, env_options=options)
    again = replay_genome(first.recorded, _wobble, env_options=options)
    assert len(first.recorded.genes) == 3
    assert np.array_equal(first.observations, again.observations)


@pytest.mark.parametrize(
    ("spec", "outcome", "failed"),
    [
        (FailureSpec(), "timeout", False),
        (FailureSpec(timeout="failure"), "timeout", True),
        (FailureSpec(kind="return_below", threshold=-1.0), "low_return", True),
        (FailureSpec(kind="return_below", threshold=-1e9), "timeout", False),
        (FailureSpec(kind="function", function="tests.envs.gusty:far_from_home"), "function", True),
    ],
)
def test_failure_predicates_of_a_pendulum_episode(spec, outcome: str, failed: bool) -> None:
    """A 200-step Pendulum episode never terminates and returns far below -1."""
    result = replay_genome(
        Genome(benchmark="Pendulum-v1", seed=3),
        lambda obs: np.zeros((len(obs), 1), dtype=np.float32),
        env_options={"failure": spec},
    )
    assert (result.outcome, result.failed, result.length) == (outcome, failed, 200)


def test_an_info_key_and_termination_name_the_failure() -> None:
    env_id = "tests.envs.gusty:Gusty-v0"
    push = lambda obs: np.ones((len(obs), 1), dtype=np.float32)  # noqa: E731  (runs off)
    by_key = replay_genome(
        Genome(benchmark=env_id, seed=1),
        push,
        env_options={"failure": FailureSpec(kind="info_key", key="out_of_range")},
    )
    terminated = replay_genome(Genome(benchmark=env_id, seed=1), push)
    assert (by_key.outcome, by_key.failed) == ("out_of_range", True)
    assert (terminated.outcome, terminated.failed) == ("terminated", True)


def test_unsupported_draws_and_unknown_functions_fail_in_one_line() -> None:
    env = make_env("tests.envs.gusty:Exotic-v0")
    with pytest.raises(
        AttributeError,
        match=r"^tests.envs.gusty:Exotic-v0 calls np_random.exponential while drawing its scen",
    ):
        env.reset(options={"genome": Genome(benchmark="tests.envs.gusty:Exotic-v0", seed=0)})
    with pytest.raises(ValueError, match=r"^env.failure.function: cannot import nowhere:fn"):
        make_env("Pendulum-v1", failure=FailureSpec(kind="function", function="nowhere:fn"))
    with pytest.raises(ValueError, match=r"^env_id: cannot make 'NoSuchEnv-v3'"):
        make_env("NoSuchEnv-v3")


def test_failure_syntax_of_the_command_line() -> None:
    assert FailureSpec.parse("return_below=-400,timeout=failure") == FailureSpec(
        kind="return_below", threshold=-400, timeout="failure"
    )
    assert FailureSpec.parse("info=crashed").key == "crashed"
    assert FailureSpec.parse("terminated") == FailureSpec()
    with pytest.raises(ValueError, match="unknown part 'below=3'"):
        FailureSpec.parse("below=3")
    with pytest.raises(ValueError, match=r"^',' names no rule \(give one of terminated"):
        FailureSpec.parse(",")
    with pytest.raises(ValueError, match=r"^return_below: 'low' is not a number$"):
        FailureSpec.parse("return_below=low")
    with pytest.raises(ValueError, match="needs threshold"):
        FailureSpec(kind="return_below")


def test_an_environment_that_only_times_out_is_told_apart() -> None:
    """Pendulum never terminates (the default failure rule can never fire); the inverted
    pendulum falls within a few random steps."""
    from gc_lib.benchmarks.gym_env import terminated_episodes

    assert terminated_episodes(gym.make("Pendulum-v1"), 3) == 0
    assert terminated_episodes(gym.make("InvertedPendulum-v5"), 3) == 3
