"""Population-rollout throughput as a ratio to raw single-environment stepping.

Raw: one environment stepped with ``action_space.sample()`` in a plain loop (reset on episode
end). Population: `gc_lib.rl.rollout.RolloutPool` playing random genomes with an SB3 policy, one
batched policy forward per step. Both on one core (``torch.set_num_threads(1)``).

    python perf/rollout_throughput.py --benchmark lunar-lander --envs 100 --net 400 300

Prints steps per second of both and their ratio (target: >= 0.7).
"""

from __future__ import annotations

import argparse
import time

import numpy as np
import torch
from stable_baselines3.common.vec_env import DummyVecEnv

from gc_lib.benchmarks import make_env
from gc_lib.rl.agents import make_agent
from gc_lib.rl.policies import SB3Policy
from gc_lib.rl.rollout import RolloutPool
from gc_lib.rl.scenarios import ScenarioSampler
from schemas.config import AgentConfig


def raw_steps_per_second(benchmark: str, steps: int, seed: int) -> float:
    env = make_env(benchmark)
    env.action_space.seed(seed)
    env.reset(seed=seed)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def population_steps_per_second(
    benchmark: str, n_envs: int, episodes: int, net: list[int], seed: int
) -> float:
    algorithm = "td3" if benchmark in {"hopper", "walker"} else "sac"
    config = AgentConfig(
        algorithm=algorithm,
        net_arch=net,
        learning_rate=1e-4,
        gamma=0.99,
        batch_size=100,
        buffer_size=1000,
    )
    model = make_agent(config, DummyVecEnv([lambda: make_env(benchmark)]), seed=seed)
    sampler = ScenarioSampler(benchmark)
    rng = np.random.default_rng(seed)
    genomes = [sampler.random(rng) for _ in range(episodes)]
    pool = RolloutPool(benchmark, n_envs)
    start = time.perf_counter()
    pool.run(genomes, SB3Policy(model))
    return pool.env_steps / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--benchmark", default="lunar-lander")
    parser.add_argument("--envs", type=int, default=100, help="environments stepped together")
    parser.add_argument("--episodes", type=int, default=300, help="genomes in the population")
    parser.add_argument("--raw-steps", type=int, default=50_000)
    parser.add_argument("--net", type=int, nargs="+", default=[400, 300])
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    torch.set_num_threads(1)
    raw = raw_steps_per_second(args.benchmark, args.raw_steps, args.seed)
    population = population_steps_per_second(
        args.benchmark, args.envs, args.episodes, args.net, args.seed
    )
    print(f"benchmark            {args.benchmark}")
    print(f"raw single env       {raw:10.0f} steps/s (random actions)")
    print(
        f"population rollout   {population:10.0f} steps/s "
        f"({args.envs} envs, net {args.net}, {args.episodes} episodes)"
    )
    print(f"ratio                {population / raw:10.2f}  (target >= 0.70)")


if __name__ == "__main__":
    main()
