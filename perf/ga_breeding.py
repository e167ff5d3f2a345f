"""What the GA breeds on: raw genomes vs realised scenarios, on LunarLander.

For each mode (``ga.breed_on`` = ``raw`` / ``realised``) and search seed, one GA search
(population 100, 5 iterations, no curriculum cap) against a fixed policy: gymnasium's heuristic
lander (it fails ~3 % of random scenarios) or an SB3 checkpoint (``--checkpoint``). Prints per
mode the failure rate of the bred populations (iterations 2-5; iteration 1 is random), the mean
genome length as bred, the share of failures with at least one draw from the seed's fallback
stream (on LunarLander that always includes the failure's severity, the 17th draw) and the
mean genetic distance between consecutive realised failures.

    python perf/ga_breeding.py --seeds 4
    python perf/ga_breeding.py --seeds 4 --checkpoint runs/.../epochs/0010
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch
from gymnasium.envs.box2d.lunar_lander import heuristic

from gc_lib.ga.curriculum import generate_curriculum
from gc_lib.rl.agents import load_policy_file
from gc_lib.rl.checkpoint_files import POLICY_FILE
from gc_lib.rl.policies import Policy, SB3Policy
from gc_lib.rl.rollout import RolloutPool
from schemas.config import GAConfig


class _Continuous:
    continuous = True


_Continuous.unwrapped = _Continuous  # heuristic() reads env.unwrapped.continuous


def heuristic_policy(observations: np.ndarray) -> np.ndarray:
    return np.stack([heuristic(_Continuous, obs) for obs in observations]).astype(np.float32)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, default=4)
    parser.add_argument("--checkpoint", type=Path, default=None, help="An epoch dir or policy.zip")
    args = parser.parse_args()
    torch.set_num_threads(1)
    policy: Policy = heuristic_policy
    if args.checkpoint is not None:
        path = args.checkpoint / POLICY_FILE if args.checkpoint.is_dir() else args.checkpoint
        policy = SB3Policy(load_policy_file(path))
    pool = RolloutPool("lunar-lander", 100)
    print("| breed on | bred failure rate (%) | genome length | fallback share | distance |")
    print("|---|---:|---:|---:|---:|")
    for mode in ("raw", "realised"):
        rates, lengths, fallback, distance = [], [], [], []
        for seed in range(args.seeds):
            config = GAConfig(
                population_size=100, curriculum_size=10_000, max_iterations=5, breed_on=mode
            )
            result = generate_curriculum(pool, policy, config, np.random.default_rng(seed))
            rates.append(np.mean(result.stats.population_failure_rates[1:]))
            lengths.append(result.stats.mean_genome_length)
            fallback.append(result.stats.fallback_share)
            distance.append(result.stats.curriculum_genetic_distance)
        print(
            f"| {mode} | {100 * np.mean(rates):.1f} | {np.mean(lengths):.1f} "
            f"| {np.mean(fallback):.2f} | {np.mean(distance):.2f} |"
        )


if __name__ == "__main__":
    main()
