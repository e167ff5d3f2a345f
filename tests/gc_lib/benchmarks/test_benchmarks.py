"""Properties every benchmark has: check_env, exact replay, stock-equal scenarios, failures."""

from __future__ import annotations

import tempfile
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from scipy import stats

from gc_lib.benchmarks import BENCHMARKS, make_env
from gc_lib.benchmarks.mujoco_payload import HopperPayload, WalkerPayload
from gc_lib.rl.replay import replay_genome
from gc_lib.rl.scenarios import ScenarioSampler
from schemas import BENCHMARK_IDS, Genome

ALL = sorted(BENCHMARK_IDS)
FULL_LENGTH = {"lunar-lander": 17, "bipedal-walker-system": 3, "hopper": 15, "walker": 21}


def _genome(benchmark: str, seed: int = 0, genes: tuple[float, ...] = ()) -> Genome:
    return Genome(benchmark=benchmark, seed=seed, genes=genes)


def _play(genome: Genome, actions: np.ndarray, max_steps: int) -> tuple[np.ndarray, Genome]:
    env = make_env(genome.benchmark, max_episode_steps=max_steps)
    obs, _ = env.reset(options={"genome": genome})
    rows = [np.append(obs, 0.0)]
    for action in actions:
        obs, reward, terminated, truncated, _ = env.step(action)
        rows.append(np.append(obs, reward))
        if terminated or truncated:
            break
    return np.concatenate(rows), env.recorded_genome()


def test_registry_matches_schema_and_gym_ids() -> None:
    assert sorted(BENCHMARKS) == ALL
    for spec in BENCHMARKS.values():
        assert spec.gym_id in gym.registry
        assert spec.algorithm in {"sac", "td3"}


@pytest.mark.parametrize("benchmark", ALL)
def test_check_env(benchmark: str) -> None:
    env = gym.make(BENCHMARKS[benchmark].gym_id)
    check_env(env.unwrapped, skip_render_check=True)


@pytest.mark.parametrize("benchmark", ALL)
def test_random_genome_length_and_exact_replay_of_short_genomes(benchmark: str) -> None:
    sampler = ScenarioSampler(benchmark)
    genome = sampler.random(np.random.default_rng(3))
    if benchmark in FULL_LENGTH:
        assert len(genome) == FULL_LENGTH[benchmark]
    else:  # the obstacle course: variable length
        lengths = {len(sampler.random(np.random.default_rng(s))) for s in range(20)}
        assert len(lengths) > 3 and min(lengths) > 20
    env = make_env(benchmark)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(150, env.action_space.shape[0]))
    for n_genes in (0, len(genome) // 2, len(genome) + 4):
        short = genome.with_genes(genome.genes[:n_genes] + (0.5,) * max(0, n_genes - len(genome)))
        original, recorded = _play(short, actions, max_steps=150)
        again, recorded_again = _play(short, actions, max_steps=150)
        assert np.array_equal(original, again)
        replayed, _ = _play(recorded, actions, max_steps=150)
        assert np.array_equal(original, replayed)
        assert recorded_again == recorded


@pytest.mark.parametrize(
    ("benchmark", "stock_id"), [("hopper", "Hopper-v5"), ("walker", "Walker2d-v5")]
)
def test_mujoco_empty_genome_starts_in_the_stock_initial_state(
    benchmark: str, stock_id: str
) -> None:
    stock = gym.make(stock_id).unwrapped
    ours = make_env(benchmark)
    for seed in range(20):
        assert np.array_equal(stock.reset(seed=seed)[0], ours.reset(seed=seed)[0])


def _course_features(env) -> list[float]:
    heights = np.array(env.terrain_y)
    return [len(env.terrain), heights.max() - heights.min(), float(np.abs(np.diff(heights)).max())]


def test_hardcore_random_courses_follow_the_stock_distribution() -> None:
    sampler = ScenarioSampler("bipedal-walker-hardcore")
    rng = np.random.default_rng(5)
    ours = make_env("bipedal-walker-hardcore")
    stock = gym.make("BipedalWalkerHardcore-v3").unwrapped
    a, b = [], []
    for i in range(300):
        ours.reset(options={"genome": sampler.random(rng)})
        a.append(_course_features(ours))
        stock.reset(seed=10_000 + i)
        b.append(_course_features(stock))
    a, b = np.array(a), np.array(b)
    for column in range(a.shape[1]):
        assert stats.ks_2samp(a[:, column], b[:, column]).pvalue > 1e-3, column


def test_hardcore_genes_shape_the_course_and_roughness_does_not() -> None:
    env = make_env("bipedal-walker-hardcore")
    genome = ScenarioSampler("bipedal-walker-hardcore").random(np.random.default_rng(0))
    env.reset(options={"genome": genome})
    course = env.course
    env.reset(options={"genome": genome.model_copy(update={"seed": genome.seed + 1})})
    other_noise = env.course
    assert len(other_noise) == len(course)
    assert other_noise != course  # roughness follows the seed's noise stream
    first_type = min(int(genome.genes[1] * 3), 2)  # the first obstacle: stump, stairs or pit
    other_type = ((first_type + 1) % 3 + 0.5) / 3
    env.reset(
        options={"genome": genome.with_genes((genome.genes[0], other_type, *genome.genes[2:]))}
    )
    assert env.course != course
    env.reset(options={"genome": genome})
    assert env.course == course


def test_system_course_is_fixed_and_the_failure_varies() -> None:
    env = make_env("bipedal-walker-system")
    sampler = ScenarioSampler("bipedal-walker-system")
    rng = np.random.default_rng(2)
    courses, failures = set(), []
    for _ in range(300):
        env.reset(options={"genome": sampler.random(rng)})
        courses.add(tuple(env.course))
        failures.append((env.failure.step, env.failure.index, env.failure.severity))
    assert len(courses) == 1
    steps, servos, severity = (np.array(x) for x in zip(*failures, strict=True))
    assert steps.min() >= 0 and steps.max() < 1000
    assert stats.chisquare(np.bincount(servos, minlength=4)).pvalue > 1e-3
    assert stats.kstest(severity, stats.uniform(0.6, 0.4).cdf).pvalue > 1e-3


@pytest.mark.parametrize("benchmark", ["bipedal-walker-system", "hopper", "walker"])
def test_failed_actuator_is_capped_from_its_step_on(benchmark: str) -> None:
    env = make_env(benchmark)
    n = FULL_LENGTH[benchmark]
    genes = (0.5,) * (n - 3) + (0.1, 0.0, 0.0)  # failure early, actuator 0, lowest severity
    env.reset(options={"genome": _genome(benchmark, genes=genes)})
    low = {"bipedal-walker-system": 0.6}.get(benchmark, 0.75)
    assert env.failure.index == 0 and env.failure.severity == pytest.approx(low)
    action = -np.ones(env.action_space.shape)
    assert env._transform_action(action, env.failure.step - 1)[0] == -1.0
    capped = env._transform_action(action, env.failure.step)
    assert capped[0] == pytest.approx(-low) and np.all(capped[1:] == -1.0)


@pytest.mark.parametrize(("cls", "size"), [(HopperPayload, 0.75), (WalkerPayload, 0.5)])
def test_payload_is_in_the_model_with_its_mass(cls, size: float) -> None:
    import mujoco

    env = cls()
    model = env.model
    torso = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "torso")
    payload = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "payload")
    assert model.body_parentid[payload] == torso
    assert model.body_mass[payload] == pytest.approx(size * model.body_mass[torso] + 0.01, rel=1e-4)


def test_the_payload_models_folder_cannot_shadow_the_package_for_python_m() -> None:
    """The models are written once into a folder of the temporary directory; a folder there
    called ``gcurriculum`` made ``python -m gcurriculum`` started in it import that folder (a
    namespace package) instead of the installed package. The folder's name is no identifier."""
    from gc_lib.benchmarks.mujoco_payload import _stock_xml, payload_model

    path = payload_model(_stock_xml(HopperPayload.STOCK_XML), 0.75)
    assert path.exists() and path.parent.parent == Path(tempfile.gettempdir())
    assert not path.parent.name.isidentifier()


@pytest.mark.parametrize(
    ("benchmark", "action", "outcome"),
    [
        ("bipedal-walker-hardcore", [1, -1, 1, -1], "fell"),
        ("bipedal-walker-system", [1, -1, 1, -1], "fell"),
        ("hopper", [0, 0, 0], "payload_on_ground"),
        ("walker", [0, 0, 0, 0, 0, 0], "payload_on_ground"),
    ],
)
def test_failure_outcomes(benchmark: str, action: list[float], outcome: str) -> None:
    policy = lambda obs: np.tile(np.asarray(action, dtype=np.float32), (len(obs), 1))  # noqa: E731
    result = replay_genome(_genome(benchmark), policy, max_episode_steps=600)
    assert (result.outcome, result.failed) == (outcome, True)
    short = replay_genome(_genome(benchmark), policy, max_episode_steps=5)
    success = {"hopper": "survived", "walker": "survived"}.get(benchmark, "timeout")
    assert short.outcome == success and short.failed == (success == "timeout")


@pytest.mark.parametrize("benchmark", ALL)
def test_a_genome_of_another_benchmark_is_refused(benchmark: str) -> None:
    other = next(b for b in ALL if b != benchmark)
    env = make_env(benchmark)
    with pytest.raises(ValueError, match=f"genome is for benchmark '{other}'"):
        env.reset(options={"genome": Genome(benchmark=other, seed=0)})
    with pytest.raises(ValueError, match="genes"):
        env.reset(options={"genome": {"benchmark": benchmark, "seed": 0, "genes": [2.0]}})


@pytest.mark.parametrize("benchmark", ["bipedal-walker-hardcore", "bipedal-walker-system"])
@pytest.mark.parametrize(
    ("where", "outcome", "failed"), [("end", "finished", False), ("start", "out_of_bounds", True)]
)
def test_walker_reaching_the_end_finishes_and_walking_off_the_start_fails(
    benchmark: str, where: str, outcome: str, failed: bool
) -> None:
    """The walker is carried (its hull and legs moved) past the end of the course, or back off
    its start; the next step ends the episode with that outcome."""
    from gymnasium.envs.box2d.bipedal_walker import TERRAIN_GRASS, TERRAIN_LENGTH, TERRAIN_STEP

    env = make_env(benchmark)
    env.reset(options={"genome": _genome(benchmark)})
    end = (TERRAIN_LENGTH - TERRAIN_GRASS) * TERRAIN_STEP
    shift = (end + 1.0 - env.hull.position[0]) if where == "end" else -(env.hull.position[0] + 1.0)
    for body in [env.hull, *env.legs]:
        body.position = (body.position[0] + shift, body.position[1] + 2.0)
    _, _, terminated, truncated, info = env.step(np.zeros(4, dtype=np.float32))
    assert terminated and not truncated
    assert (info["outcome"], info["failure"]) == (outcome, failed)
