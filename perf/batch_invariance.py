"""Does a policy's action for an observation depend on the batch it is computed in?

`gc_lib.rl.rollout.RolloutPool` calls the policy once per step on the observations of the
environments still running, as many as are left: were the policy called on that batch as it
is, the same observation would meet batches of different shapes in the GA's population, in an
evaluation and in a one-environment replay. This prints, for a policy (a fresh agent of the
preset, or ``--checkpoint`` an epoch directory), called directly, the largest difference
between an observation's action computed in a batch of ``n`` rows and in a batch of 128, for
several ``n``; and, at the fixed shape of 128, the largest difference when the other rows
change or the rows are permuted. Rollouts and replays therefore call policies through
`gc_lib.rl.policies.act`, on blocks of exactly 128 rows.

    python perf/batch_invariance.py --preset paper --backend sbx
    python perf/batch_invariance.py --checkpoint runs/.../epochs/0056

A difference above zero at other shapes means rollouts of one scenario by one policy can
diverge (chaotically, in LunarLander) with the batch they run in.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from stable_baselines3.common.vec_env import DummyVecEnv

from gc_lib.benchmarks import make_env
from gc_lib.rl.agents import load_agent, make_agent
from gc_lib.rl.policies import POLICY_ROWS, SB3Policy
from gc_lib.system.threads import single_core
from schemas.presets import build_config

SIZES = (1, 2, 4, 8, 16, 32, 64, 100)
FULL = POLICY_ROWS


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--preset", default="paper")
    parser.add_argument("--backend", default="sbx", choices=("sb3", "sbx"))
    parser.add_argument("--checkpoint", type=Path, help="An epoch directory (policy.zip).")
    args = parser.parse_args()
    single_core()
    config = build_config("lunar-lander", args.preset, overrides={"agent.backend": args.backend})
    if args.checkpoint is not None:
        model = load_agent(config.agent, args.checkpoint)
    else:
        model = make_agent(config.agent, DummyVecEnv([lambda: make_env("lunar-lander")]), seed=0)
    policy = SB3Policy(model)
    rng = np.random.default_rng(0)
    obs = rng.uniform(-1, 1, size=(FULL, 8)).astype(np.float32)
    full = policy(obs)
    print(f"{args.checkpoint or f'fresh {args.preset} agent'} on {args.backend}")
    print("| rows in the batch | largest |action difference| against 128 rows |")
    print("|---:|---:|")
    for n in SIZES:
        print(f"| {n} | {float(np.abs(policy(obs[:n]) - full[:n]).max()):.2e} |")
    worst = 0.0
    for _ in range(20):
        other = rng.uniform(-1, 1, size=(FULL, 8)).astype(np.float32)
        keep = int(rng.integers(1, FULL))
        other[:keep] = obs[:keep]
        worst = max(worst, float(np.abs(policy(other)[:keep] - full[:keep]).max()))
    perm = rng.permutation(FULL)
    permuted = float(np.abs(policy(obs[perm]) - full[perm]).max())
    print(f"\nat {FULL} rows: other rows changed {worst:.2e}, rows permuted {permuted:.2e}")


if __name__ == "__main__":
    main()
