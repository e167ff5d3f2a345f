"""LunarLander with engine failure: stock-equal scenarios, exact replay, failure semantics."""

from __future__ import annotations

import math

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from scipy import stats

from gc_lib.benchmarks import make_env
from gc_lib.benchmarks.lunar_lander import FAILURE_STEP_RANGE, GENES_PER_SCENARIO
from gc_lib.rl.replay import replay_genome
from gc_lib.rl.scenarios import ScenarioSampler
from schemas import Genome


def _genome(seed: int = 0, genes: tuple[float, ...] = ()) -> Genome:
    return Genome(benchmark="lunar-lander", seed=seed, genes=genes)


def test_check_env_passes() -> None:
    env = gym.make("gc/LunarLanderFailure-v0")
    check_env(env.unwrapped, skip_render_check=True)
    env.close()


def test_empty_genome_reproduces_the_stock_scenario_of_its_seed() -> None:
    stock = gym.make("LunarLanderContinuous-v3").unwrapped
    ours = make_env("lunar-lander")
    for seed in range(40):
        stock_obs, _ = stock.reset(seed=seed)
        our_obs, _ = ours.reset(seed=seed)
        assert np.array_equal(stock_obs, our_obs)
        assert ours.sky_polys == stock.sky_polys  # terrain, bit for bit
    assert len(ours.recorded_genome().genes) == GENES_PER_SCENARIO


def _scenario_features(env, obs: np.ndarray, info: dict) -> list[float]:
    heights = [poly[0][1] for poly in env.sky_polys]
    return [obs[2], obs[3], heights[0], heights[2], heights[8]]


def test_random_genomes_follow_the_stock_scenario_distribution() -> None:
    """Random genomes (fresh seeds) vs the stock env on other seeds: two-sample KS per feature."""
    sampler = ScenarioSampler("lunar-lander")
    rng = np.random.default_rng(11)
    ours = make_env("lunar-lander")
    stock = gym.make("LunarLanderContinuous-v3").unwrapped
    ours_features, stock_features, failure = [], [], []
    for i in range(600):
        obs, info = ours.reset(options={"genome": sampler.random(rng)})
        ours_features.append(_scenario_features(ours, obs, info))
        failure.append((info["failure_step"], ours.failure_motor, info["failure_severity"]))
        obs, _ = stock.reset(seed=50_000 + i)
        stock_features.append(_scenario_features(stock, obs, {}))
    a, b = np.array(ours_features), np.array(stock_features)
    for column in range(a.shape[1]):
        assert stats.ks_2samp(a[:, column], b[:, column]).pvalue > 1e-3
    steps, motors, severity = (np.array(x) for x in zip(*failure, strict=True))
    assert steps.min() >= FAILURE_STEP_RANGE[0] and steps.max() < FAILURE_STEP_RANGE[1]
    assert stats.kstest(severity, stats.uniform(0.6, 0.4).cdf).pvalue > 1e-3
    assert stats.chisquare(np.bincount(motors, minlength=3)).pvalue > 1e-3


def test_genes_map_to_documented_draws() -> None:
    genes = (0.5,) * 12 + (0.0, 0.75, 0.5, 0.4, 0.25)
    env = make_env("lunar-lander")
    _, info = env.reset(options={"genome": _genome(genes=genes)})
    assert info["failure_step"] == 200  # floor(0.5 * 400)
    assert info["failure_motor"] == "left_thruster"  # floor(0.4 * 3) = 1
    assert info["failure_severity"] == pytest.approx(0.7)
    assert env.recorded_genome().genes == genes


def _play(genome: Genome, actions: np.ndarray, max_steps: int = 1000) -> np.ndarray:
    env = make_env("lunar-lander", max_episode_steps=max_steps)
    obs, _ = env.reset(options={"genome": genome})
    trajectory = [obs]
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        trajectory.append(np.append(obs, reward))
        if terminated or truncated:
            break
    return np.concatenate(trajectory), env.recorded_genome()


def test_same_genome_and_actions_replay_bit_for_bit() -> None:
    actions = np.random.default_rng(0).uniform(-1, 1, size=(300, 2))
    genome = ScenarioSampler("lunar-lander").random(np.random.default_rng(1))
    first, _ = _play(genome, actions)
    second, _ = _play(genome, actions)
    assert np.array_equal(first, second)


@pytest.mark.parametrize("n_genes", [0, 5, 16, 30])
def test_recorded_genome_of_a_short_or_long_genome_replays_exactly(n_genes: int) -> None:
    genes = tuple(np.random.default_rng(n_genes).random(n_genes))
    genome = _genome(seed=99, genes=genes)
    actions = np.random.default_rng(2).uniform(-1, 1, size=(400, 2))
    original, recorded = _play(genome, actions)
    assert len(recorded.genes) == GENES_PER_SCENARIO
    assert recorded.genes[: min(n_genes, GENES_PER_SCENARIO)] == genes[:GENES_PER_SCENARIO]
    replayed, again = _play(recorded, actions)
    assert np.array_equal(original, replayed)
    assert again == recorded


def test_outcomes_crash_out_of_bounds_timeout_and_landing(lander_heuristic, engines_off) -> None:
    genome = _genome(seed=0)
    assert replay_genome(genome, engines_off).outcome == "crashed"
    sideways = replay_genome(genome, lambda obs: np.ones((len(obs), 2), dtype=np.float32))
    assert sideways.outcome == "out_of_bounds" and sideways.failed
    landed = replay_genome(genome, lander_heuristic)
    assert (landed.outcome, landed.failed) == ("landed", False)
    timeout = replay_genome(genome, lander_heuristic, max_episode_steps=20)
    assert (timeout.outcome, timeout.failed, timeout.length) == ("timeout", True, 20)


def test_failed_motor_is_capped_at_its_severity() -> None:
    env = make_env("lunar-lander")
    env.reset(options={"genome": _genome(genes=(0.5,) * 14 + (0.0, 0.0, 0.0))})
    assert (env.failure_step, env.failure_motor, env.failure_severity) == (0, 0, 0.6)
    capped = env._limit(np.array([1.0, 0.9]))
    assert capped[0] == pytest.approx(0.2)  # main power (0.2 + 1) / 2 = 0.6 of nominal
    assert capped[1] == 0.9  # side thrusters unaffected
    assert env._limit(np.array([-0.5, 0.0]))[0] == -0.5  # engine off stays off
    env.reset(options={"genome": _genome(genes=(0.5,) * 14 + (0.0, 0.99, 0.25))})
    assert env.failure_motor == 2 and env.failure_severity == pytest.approx(0.7)
    assert env._limit(np.array([1.0, 1.0]))[1] == pytest.approx(0.7)
    assert env._limit(np.array([1.0, -1.0]))[1] == -1.0  # the left thruster still works


def test_main_engine_failure_weakens_thrust_physically() -> None:
    def climb(severity_gene: float) -> float:
        genes = (0.5,) * 12 + (0.5, 0.5, 0.0, 0.0, severity_gene)
        env = make_env("lunar-lander")
        env.reset(options={"genome": _genome(genes=genes)})
        for _ in range(30):
            obs, *_ = env.step(np.array([1.0, 0.0]))
        return float(obs[3])  # vertical velocity

    weak, nominal = climb(0.0), climb(math.nextafter(1.0, 0.0))
    assert weak < nominal - 0.1
