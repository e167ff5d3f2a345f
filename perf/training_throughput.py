"""Training throughput of the backends, side by side in one run, and where the time goes.

Each case trains the project's agent (`gc_lib.rl.agents.make_agent`) on the benchmark's training
environment (random scenarios through `gc_lib.rl.schedules.ScheduledScenarios`, as ``base`` trains)
with `gc_lib.rl.training.learn_steps`, in a fresh process that claims one core
(`gc_lib.system.threads.single_core`). After ``learning_starts`` plus a warm-up (JIT compilation
included) it times ``--steps`` training steps. Every case runs ``--repeats`` times, the cases
interleaved, so machine drift hits all of them alike; the table shows the median and the range.

Cases: LunarLander SAC at [64, 64] (the demo's hyper-parameters) and [400, 300] (the paper's),
Hopper TD3 at [400, 300] (the paper's); each on SB3, on SBX with one update per step, and on
SBX with ``--fused`` updates fused every ``--fused`` steps (the same update-to-data ratio), and
SBX not pinned to a CPU (``GCURRICULUM_PIN_CPU=0``: XLA's threads on every core, what a
training with the machine to itself could take).
For LunarLander [64, 64] two more rows take one of this project's changes back out of the
fused SBX case: not pinned to a CPU (``GCURRICULUM_PIN_CPU=0``), and SBX's own SAC class
(its exploration action as two dispatches and a key split, not `gc_lib.rl.sbx_agents`'), and
SBX's CrossQ (Bhatt et al., ICLR 2024: batch renormalisation, no target networks, policy delay
3) with [256, 256] networks for actor and critics, its other hyper-parameters SBX's defaults
(the paper's 2048-wide critics are far slower on a CPU).

Where the time goes: during the timed steps the agent's ``train`` (gradient updates), its
``predict`` (the exploration action) and the environment's ``step`` are timed; "other" is the
rest of SB3's loop (replay buffer, callbacks, bookkeeping).

Against the machine's ceiling (`update_flops`, `ceiling`): for the SBX cases the update's
floating-point work is counted from its networks (every matrix product a SAC or TD3 update
computes, forward and backward, at the batch size), and the same process times a jitted chain
of XLA matrix products of exactly those shapes (forward, input gradient, weight gradient) on
its one pinned core: the GFLOP/s that core reaches on the update's shapes. The table gives the
update's GFLOP/s and its share of that ceiling; the CPU is in the header.

    python perf/training_throughput.py                 # every case, 2 repeats
    python perf/training_throughput.py --cases lunar-64 --repeats 3
    python perf/training_throughput.py --cases lunar-400 --variants sbx,sbx-unpinned
"""

from __future__ import annotations

import argparse
import itertools
import json
import os
import statistics
import subprocess
import sys
import time
from dataclasses import dataclass
from typing import Any

from gc_lib.system.threads import PIN_ENV

CASES: dict[str, dict[str, Any]] = {
    "lunar-64": {"benchmark": "lunar-lander", "preset": "demo"},
    "lunar-400": {"benchmark": "lunar-lander", "preset": "paper"},
    "hopper-400": {"benchmark": "hopper", "preset": "paper"},
}


@dataclass(frozen=True)
class Variant:
    key: str  # what --variants names it by
    label: str
    backend: str
    fused: int  # train_freq = gradient_steps
    pinned: bool = True
    stock_sbx: bool = False
    crossq: bool = False
    only: str | None = None  # the one case this variant runs on


def _timed(obj: Any, name: str, totals: dict[str, float]) -> None:
    original = getattr(obj, name)

    def wrapper(*args: Any, **kwargs: Any) -> Any:
        start = time.perf_counter()
        try:
            return original(*args, **kwargs)
        finally:
            totals[name] += time.perf_counter() - start

    setattr(obj, name, wrapper)


def _layers(sizes: list[int]) -> list[tuple[int, int]]:
    return list(itertools.pairwise(sizes))


def update_flops(algorithm: str, obs: int, act: int, arch: list[int], batch: int) -> float:
    """Floating-point operations of one gradient update (SBX's SAC or TD3, two critics): 2·b·i·o
    per matrix product of a (b, i) by (i, o) layer, three per layer trained (forward, input
    and weight gradients), two where only the input's gradient flows (the critics in the
    actor's loss). SAC: the actor on the next and the current observations, two target and two
    trained critics, both critics in the actor's loss; TD3: the target actor, two target and
    two trained critics every update, the actor and the first critic every second (policy
    delay 2). Element-wise work (activations, Adam, the entropy coefficient) is left out."""
    actor = sum(
        2 * batch * i * o for i, o in _layers([obs, *arch, act * (2 if algorithm == "sac" else 1)])
    )
    critic = sum(2 * batch * i * o for i, o in _layers([obs + act, *arch, 1]))
    if algorithm == "sac":
        return actor * (1 + 3) + critic * (2 + 2 * 3 + 2 * 2)
    critics = actor + critic * (2 + 2 * 3)
    return critics + (actor * 3 + critic * 2) / 2


def ceiling(
    algorithm: str, obs: int, act: int, arch: list[int], batch: int, repeats: int = 50
) -> float:
    """GFLOP/s of a jitted chain of the update's layer products (each layer's forward, input
    gradient and weight gradient, actor's and critic's; 8 dependent passes in one call) on this
    process's core."""
    import jax
    import jax.numpy as jnp

    heads = 2 if algorithm == "sac" else 1  # SAC's actor: the mean and the log-std
    shapes = _layers([obs, *arch, heads * act]) + _layers([obs + act, *arch, 1])
    key = jax.random.PRNGKey(0)
    operands = []
    for i, o in shapes:
        key, a, b, c = jax.random.split(key, 4)
        operands.append(
            (
                jax.random.normal(a, (batch, i)),
                jax.random.normal(b, (i, o)),
                jax.random.normal(c, (batch, o)),
            )
        )

    passes = 8  # as the 8 fused updates of one jitted call; each pass depends on the last

    @jax.jit
    def chain(operands: list[tuple[Any, Any, Any]]) -> Any:
        def one(_: int, total: Any) -> Any:
            for x, w, g in operands:
                x = x + 1e-30 * total
                total += jnp.sum(x @ w) + jnp.sum(g @ w.T) + jnp.sum(x.T @ g)
            return total

        return jax.lax.fori_loop(0, passes, one, jnp.zeros(()))

    chain(operands).block_until_ready()
    start = time.perf_counter()
    for _ in range(repeats):
        chain(operands).block_until_ready()
    seconds = (time.perf_counter() - start) / repeats
    return passes * sum(3 * 2 * batch * i * o for i, o in shapes) / seconds / 1e9


def measure(case: str, backend: str, fused: int, steps: int, model_class: str) -> dict[str, float]:
    """One case in this process: steps/s and seconds per step by part."""
    # here: each case runs in a process of its own, which imports only what the case needs
    import numpy as np
    from stable_baselines3.common.vec_env import DummyVecEnv

    from gc_lib.rl.agents import make_agent
    from gc_lib.rl.scenarios import ScenarioSampler
    from gc_lib.rl.schedules import RandomSchedule
    from gc_lib.rl.training import learn_steps, scheduled_env
    from gc_lib.system.threads import single_core
    from schemas.presets import build_config

    single_core()
    spec = CASES[case]
    config = build_config(
        spec["benchmark"],
        spec["preset"],
        method="base",
        overrides={
            "agent.backend": backend,
            "agent.train_freq": fused,
            "agent.gradient_steps": fused,
            "agent.learning_starts": 1000,
            "agent.buffer_size": 100_000,
        },
    )
    schedule = RandomSchedule(ScenarioSampler(config.benchmark), np.random.default_rng(0))
    env = scheduled_env(config, schedule)
    vec = DummyVecEnv([lambda: env])
    if model_class == "crossq":
        import sbx

        model = sbx.CrossQ(
            "MlpPolicy",
            vec,
            learning_starts=config.agent.learning_starts,
            batch_size=config.agent.batch_size,
            train_freq=fused,
            gradient_steps=fused,
            policy_kwargs={"net_arch": [256, 256]},
            seed=0,
        )
    elif model_class == "sbx-sac":
        import sbx

        model = make_agent(config.agent, vec, seed=0, cls=sbx.SAC)
    else:
        model = make_agent(config.agent, vec, seed=0)
    learn_steps(model, 1000 + 4 * fused, seed=0, progress=None)  # warm-up, JIT compiled
    totals = {"train": 0.0, "predict": 0.0, "step": 0.0}
    _timed(model, "train", totals)
    _timed(model, "predict", totals)
    _timed(env, "step", totals)
    start = time.perf_counter()
    learn_steps(model, steps, seed=1, progress=None)
    seconds = time.perf_counter() - start
    roofline = {}
    if backend == "sbx" and model_class == "project":
        obs, act = env.observation_space.shape[0], env.action_space.shape[0]
        arch, batch = list(config.agent.net_arch), config.agent.batch_size
        flops = update_flops(config.agent.algorithm, obs, act, arch, batch)
        updates = steps * config.agent.gradient_steps / config.agent.train_freq
        roofline = {
            "update_gflops": flops * updates / totals["train"] / 1e9,
            "ceiling_gflops": ceiling(config.agent.algorithm, obs, act, arch, batch),
        }
    return {
        **roofline,
        "steps_per_second": steps / seconds,
        "update_ms": 1000 * totals["train"] / steps,
        "action_ms": 1000 * totals["predict"] / steps,
        "env_ms": 1000 * totals["step"] / steps,
        "other_ms": 1000 * (seconds - sum(totals.values())) / steps,
    }


def _child(case: str, variant: Variant, steps: int) -> dict[str, float]:
    model_class = "crossq" if variant.crossq else "sbx-sac" if variant.stock_sbx else "project"
    command = [sys.executable, __file__, "--child", case, variant.backend, str(variant.fused)]
    env = {**os.environ, PIN_ENV: "1" if variant.pinned else "0"}
    out = subprocess.run(
        [*command, str(steps), model_class], capture_output=True, text=True, check=False, env=env
    )
    if out.returncode != 0:
        raise RuntimeError(f"{case} {variant.label} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--cases", default=",".join(CASES), help="comma-separated case names")
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--fused", type=int, default=8, help="fused updates every N steps")
    parser.add_argument("--steps", type=int, default=0, help="timed steps (0: per case)")
    parser.add_argument(
        "--variants",
        default="",
        help="comma-separated variant keys (default: all): sb3, sbx, sbx-unpinned, fused, "
        "fused-unpinned, stock, crossq",
    )
    parser.add_argument("--child", nargs=5, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        case, backend, fused, steps, model_class = args.child
        print(json.dumps(measure(case, backend, int(fused), int(steps), model_class)))
        return
    fused = f"SBX, {args.fused} fused"
    variants = [
        Variant("sb3", "SB3", "sb3", 1),
        Variant("sbx", "SBX", "sbx", 1),
        Variant("sbx-unpinned", "SBX, unpinned (XLA on every core)", "sbx", 1, pinned=False),
        Variant("fused", fused, "sbx", args.fused),
        Variant(
            "fused-unpinned", f"{fused}, unpinned", "sbx", args.fused, pinned=False, only="lunar-64"
        ),
        Variant("stock", f"{fused}, SBX's SAC", "sbx", args.fused, stock_sbx=True, only="lunar-64"),
        Variant("crossq", "SBX CrossQ [256, 256]", "sbx", 1, crossq=True, only="lunar-64"),
    ]
    if args.variants:
        chosen = args.variants.split(",")
        unknown = sorted(set(chosen) - {v.key for v in variants})
        if unknown:
            parser.error(f"--variants: unknown {', '.join(unknown)}")
        variants = [v for v in variants if v.key in chosen]
    cases = args.cases.split(",")
    results: dict[tuple[str, str], list[dict[str, float]]] = {}
    for repeat in range(args.repeats):
        for case in cases:
            for variant in variants:
                if variant.only not in (None, case):
                    continue
                steps = args.steps or (2000 if case == "lunar-64" else 800)
                if variant.backend == "sbx" and not variant.crossq:
                    steps *= 2
                row = _child(case, variant, steps)
                results.setdefault((case, variant.label), []).append(row)
                print(
                    f"[{repeat + 1}/{args.repeats}] {case:<10} {variant.label:<26} "
                    f"{row['steps_per_second']:7.1f} steps/s",
                    file=sys.stderr,
                )
    from gc_lib.system.host import host_description

    print(f"\n{host_description()}")
    print(
        "\n| case | backend | training steps/s (median, range) | × SB3 | update | action | env "
        "| other | update GFLOP/s | ceiling GFLOP/s | share |  (ms per step)"
        "\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|"
    )
    for case in cases:
        sb3_rows = results.get((case, "SB3"))  # not run: --variants without sb3
        sb3 = statistics.median(r["steps_per_second"] for r in sb3_rows) if sb3_rows else None
        for variant in variants:
            if (case, variant.label) not in results:
                continue
            rows = results[(case, variant.label)]
            rates = [r["steps_per_second"] for r in rows]
            median = statistics.median(rates)
            parts = [
                statistics.median(r[k] for r in rows)
                for k in ("update_ms", "action_ms", "env_ms", "other_ms")
            ]
            roof = "| — | — | — |"
            if "update_gflops" in rows[0]:
                done = statistics.median(r["update_gflops"] for r in rows)
                peak = statistics.median(r["ceiling_gflops"] for r in rows)
                roof = f"| {done:.1f} | {peak:.1f} | {done / peak:.2f} |"
            print(
                f"| {case} | {variant.label} | {median:.0f} ({min(rates):.0f}–{max(rates):.0f}) "
                f"| {'—' if sb3 is None else f'{median / sb3:.2f}'} | "
                + " | ".join(f"{p:.2f}" for p in parts)
                + f" {roof}"
            )


if __name__ == "__main__":
    main()
