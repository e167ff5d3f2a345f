"""POET: paired open-ended trailblazer (Wang, Lehman, Clune & Stanley 2019), simplified.

(The whole method in one module, evolution and training of the pairs, as its paper describes
them together; it is the longest baseline.)

POET keeps a population of (environment, agent) pairs and nests training inside the
evolution of environments:

- every pair's agent trains on its own environment;
- every ``poet_interval`` epochs: parents whose agent scores at least the lower reward
  threshold on their environment produce ``MUTATION_TRIALS`` mutated children; a child is
  admissible if its parent's agent scores within the minimal criterion [lower, upper] on it
  (LunarLander 100–250, BipedalWalker 50–300, Hopper/Walker 1000–2000, as in the paper); the
  most novel admissible child (mean distance to its 5 nearest neighbours in the archive of all
  environments ever admitted) joins, paired with the best of the current agents on it; the
  oldest pairs retire beyond ``poet_max_pairs``; then every pair adopts another pair's agent if
  that agent scores better on its environment (transfer);
- the run reports the best agent in terms of reward (the paper's rule for POET), chosen here
  on a validation set of random scenarios and written as the epoch's ``policy.zip``.

An environment is a difficulty per gene group of the benchmark's fixed-length encoder
(`gc_lib.genome.encoders`: 0 the easy end, 1 the stock distribution), starting at all zeros (POET's
flat start); mutation adds ``N(0, poet_mutation_std)`` to each group with probability 1/2 (at
least one). Simplified from the source: agents are the run's SB3 SAC / TD3 (not ES-trained
MLPs); each epoch's ``steps_per_epoch`` are split evenly across the active pairs (so POET
trains no more than the other methods per epoch); scores are mean returns over
``EVALUATION_EPISODES`` scenarios; a transferred agent brings its replay buffer along.
"""

from __future__ import annotations

import shutil
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gc_lib.benchmarks.options import env_kwargs
from gc_lib.ga.stats import search_stats
from gc_lib.genome.encoders import FixedLengthEncoder, encoder
from gc_lib.genome.seeding import agent_seed, genome_seed, stream
from gc_lib.rl.agents import load_agent
from gc_lib.rl.checkpoint_files import BUFFER_SUFFIX, POLICY
from gc_lib.rl.interface import (
    CheckpointResolver,
    CurriculumRequest,
    CurriculumResult,
    ProgressFn,
    TrainingRequest,
)
from gc_lib.rl.policies import SB3Policy
from gc_lib.rl.rollout import RolloutPool
from gc_lib.rl.scenarios import validation_scenarios
from gc_lib.rl.schedules import CurriculumSchedule
from gc_lib.rl.training import continue_agent, scheduled_env
from gc_lib.system.durable import replacing
from schemas import Genome
from schemas.config import RunConfig
from schemas.results import TrainStats

MUTATION_TRIALS = 8
NOVELTY_NEIGHBOURS = 5
EVALUATION_EPISODES = 20


@dataclass
class Pair:
    id: int
    difficulty: list[float]
    source_epoch: int
    """Epoch directory whose checkpoint the pair's agent starts the epoch from."""
    source_agent: str
    """Checkpoint name there (``poet_<id>``, or ``policy`` for the run's initial agent)."""

    @property
    def agent(self) -> str:
        return f"poet_{self.id}"


@dataclass
class POETState:
    pairs: list[Pair]
    archive: list[list[float]]
    next_id: int

    def to_dict(self) -> dict[str, Any]:
        return {
            "pairs": [vars(p) for p in self.pairs],
            "archive": self.archive,
            "next_id": self.next_id,
        }

    @classmethod
    def from_dict(cls, data: dict[str, Any] | None, groups: int) -> POETState:
        """The state as `to_dict` wrote it (None or empty: one pair, the run's initial agent on the
        flat start).

        Args:
            data: a `to_dict` record, or None.
            groups: the encoder's gene groups (the flat start's length).
        """
        if not data:
            start = [0.0] * groups
            return cls([Pair(0, start, 0, POLICY)], [start], 1)
        return cls([Pair(**p) for p in data["pairs"]], data["archive"], data["next_id"])


def env_genomes(
    enc: FixedLengthEncoder, difficulty: list[float], n: int, rng: np.random.Generator
) -> list[Genome]:
    """``n`` scenarios of the environment with this difficulty per gene group.

    Args:
        enc: the benchmark's fixed-length encoder.
        difficulty: one difficulty in [0, 1] per gene group.
        n: how many scenarios.
        rng: draws their contexts and seeds.
    """
    d = np.asarray(difficulty)
    return [
        enc.genome(enc.interpolate(d, rng.random(enc.length)), genome_seed(rng)) for _ in range(n)
    ]


def novelty(candidate: list[float], archive: list[list[float]]) -> float:
    """Mean Euclidean distance to the ``NOVELTY_NEIGHBOURS`` nearest archived environments.

    Args:
        candidate: an environment (its difficulties).
        archive: the environments ever admitted (not empty).
    """
    distances = np.sort(np.linalg.norm(np.asarray(archive) - np.asarray(candidate), axis=1))
    return float(distances[:NOVELTY_NEIGHBOURS].mean())


def mutate(
    difficulty: list[float], tunable: list[int], std: float, rng: np.random.Generator
) -> list[float]:
    """Gaussian steps on a random non-empty subset of the tunable groups, clipped to [0, 1].

    Args:
        difficulty: the parent environment.
        tunable: the indices of the groups with an easy end (not empty).
        std: the steps' standard deviation (``poet_mutation_std``).
        rng: draws the subset and the steps.
    """
    child = np.asarray(difficulty, dtype=float).copy()
    mask = rng.random(len(tunable)) < 0.5
    if not mask.any():
        mask[rng.integers(len(tunable))] = True
    for take, index in zip(mask, tunable, strict=True):
        if take:
            child[index] = np.clip(child[index] + rng.normal(0.0, std), 0.0, 1.0)
    return child.round(6).tolist()


class _Scorer:
    """Mean return of an agent on an environment (rollouts on one pool).

    Each environment's ``EVALUATION_EPISODES`` scenarios are drawn once, the first time it is
    scored, and every agent scored on it plays those same scenarios: the comparisons (who
    transfers, who pairs with a new environment) are between agents on common scenarios.
    """

    def __init__(
        self,
        config: RunConfig,
        pool: RolloutPool,
        checkpoint: CheckpointResolver,
        rng: np.random.Generator,
    ) -> None:
        self.config = config
        self.pool = pool
        self.checkpoint = checkpoint
        self.rng = rng
        self.enc = encoder(config.benchmark)
        self._policies: dict[str, SB3Policy] = {}
        self._scenarios: dict[tuple[float, ...], list[Genome]] = {}

    def policy(self, pair: Pair) -> SB3Policy:
        key = f"{pair.source_epoch}/{pair.source_agent}"
        if key not in self._policies:
            directory = self.checkpoint(pair.source_epoch)
            model = load_agent(self.config.agent, directory, name=pair.source_agent)
            self._policies[key] = SB3Policy(model)
        return self._policies[key]

    def scenarios(self, difficulty: list[float]) -> list[Genome]:
        """The environment's scoring scenarios, the same for every agent."""
        key = tuple(difficulty)
        if key not in self._scenarios:
            self._scenarios[key] = env_genomes(self.enc, difficulty, EVALUATION_EPISODES, self.rng)
        return self._scenarios[key]

    def score(self, pair: Pair, difficulty: list[float]) -> float:
        results = self.pool.run(self.scenarios(difficulty), self.policy(pair))
        return float(np.mean([r.reward for r in results]))


def evolve(
    config: RunConfig,
    epoch: int,
    state: POETState,
    pool: RolloutPool,
    checkpoint: CheckpointResolver,
) -> tuple[POETState, dict[str, float]]:
    """One POET environment step (mutation, admission, transfer) if this epoch is due one.

    Args:
        config: the run's configuration (``baselines.poet_*``).
        epoch: the epoch (due a step every ``poet_interval`` epochs, never the first).
        state: the pairs after the previous epoch.
        pool: the environments the agents are scored in.
        checkpoint: the run's committed epochs (the agents are loaded from there).
    """
    enc = encoder(config.benchmark)
    settings = config.baselines
    lower, upper = settings.poet_reward_range or enc.reward_range
    rng = stream(config.seed, "ga", epoch)
    info = {"admitted": 0.0, "transfers": 0.0}
    # Every pair starts this epoch from its own agent of the previous epoch.
    pairs = [
        Pair(p.id, p.difficulty, epoch - 1, p.agent if epoch > 1 else p.source_agent)
        for p in state.pairs
    ]
    if epoch == 1 or (epoch - 1) % settings.poet_interval != 0:
        return POETState(pairs, state.archive, state.next_id), info
    scorer = _Scorer(config, pool, checkpoint, rng)
    tunable = [i for i, g in enumerate(enc.groups) if g.easy is not None]
    own = {p.id: scorer.score(p, p.difficulty) for p in pairs}
    parents = [p for p in pairs if own[p.id] >= lower]
    candidates: list[tuple[float, list[float]]] = []
    for _ in range(MUTATION_TRIALS if parents else 0):
        parent = parents[int(rng.integers(len(parents)))]
        child = mutate(parent.difficulty, tunable, settings.poet_mutation_std, rng)
        if child in state.archive:
            continue
        if lower <= scorer.score(parent, child) <= upper:  # the minimal criterion
            candidates.append((novelty(child, state.archive), child))
    archive, next_id = list(state.archive), state.next_id
    if candidates:
        _, child = max(candidates, key=lambda c: c[0])
        best = max(pairs, key=lambda p: scorer.score(p, child))
        pairs.append(Pair(next_id, child, best.source_epoch, best.source_agent))
        archive.append(child)
        next_id += 1
        info["admitted"] = 1.0
        while len(pairs) > settings.poet_max_pairs:
            pairs.pop(0)  # the oldest pair retires
    for index, pair in enumerate(pairs):  # transfer: adopt a better agent
        mine = own[pair.id] if pair.id in own else scorer.score(pair, pair.difficulty)
        others = [(scorer.score(o, pair.difficulty), o) for o in pairs if o.id != pair.id]
        if others:
            score, donor = max(others, key=lambda t: t[0])
            if score > mine:
                pairs[index] = Pair(
                    pair.id, pair.difficulty, donor.source_epoch, donor.source_agent
                )
                info["transfers"] += 1
    return POETState(pairs, archive, next_id), info


def copy_checkpoint(source_dir: Path, source: str, target_dir: Path, target: str) -> None:
    """Copy agent ``source`` (and its buffer) to ``target`` (e.g. the best agent to policy).

    Args:
        source_dir: the checkpoint directory holding ``source``.
        source: the agent's name there.
        target_dir: the checkpoint directory to copy into.
        target: the name it gets there.
    """
    for suffix in (".zip", BUFFER_SUFFIX):
        src = source_dir / f"{source}{suffix}"
        if src.exists():
            with replacing(target_dir / f"{target}{suffix}") as tmp:
                shutil.copyfile(src, tmp)


def curriculum_slices(state: POETState, size: int) -> list[tuple[int, int]]:
    """Where each pair's training scenarios lie in the epoch's curriculum list.

    Args:
        state: the pairs.
        size: the scenarios per pair (``ga.curriculum_size``).
    """
    return [(i * size, (i + 1) * size) for i in range(len(state.pairs))]


def pair_curricula(config: RunConfig, state: POETState, rng: np.random.Generator) -> list[Genome]:
    """``curriculum_size`` scenarios of each pair's environment, pair after pair.

    Args:
        config: the run's configuration (``ga.curriculum_size``).
        state: the pairs.
        rng: draws the scenarios.
    """
    enc = encoder(config.benchmark)
    return [
        genome
        for pair in state.pairs
        for genome in env_genomes(enc, pair.difficulty, config.ga.curriculum_size, rng)
    ]


def train_pairs(
    config: RunConfig,
    epoch: int,
    curriculum: list[Genome],
    state: POETState,
    checkpoint: CheckpointResolver,
    output: Path,
    progress: ProgressFn | None = None,
) -> TrainStats:
    """Train every pair's agent on its environment (the epoch's steps split evenly), then
    write the best agent on the validation set as ``policy``.

    Args:
        config: the run's configuration.
        epoch: the epoch (its agent seeds).
        curriculum: every pair's scenarios (`curriculum_slices`).
        state: the pairs.
        checkpoint: the run's committed epochs (each pair continues from its ``source_epoch``).
        output: the epoch's checkpoint directory.
        progress: each pair's training progress (None: not reported).
    """
    start = time.perf_counter()
    steps = max(1, config.steps_per_epoch // len(state.pairs))
    slices = curriculum_slices(state, config.ga.curriculum_size)
    episodes = failures = 0
    returns: list[float] = []
    distances: list[float] = []
    timesteps: dict[str, int] = {}
    for pair, (lo, hi) in zip(state.pairs, slices, strict=True):
        env = scheduled_env(config, CurriculumSchedule(curriculum[lo:hi]))
        seed = agent_seed(config.seed, epoch) + pair.id
        model = continue_agent(
            config, env, checkpoint(pair.source_epoch), output, steps, seed, progress,
            name=pair.source_agent, save_as=pair.agent,
        )  # fmt: skip
        timesteps[pair.agent] = int(model.num_timesteps)
        episodes, failures = episodes + env.episodes, failures + env.failures
        returns += env.returns
        distances.append(env.mean_genetic_distance)
    validation = validation_scenarios(config.benchmark, config.seed, EVALUATION_EPISODES)
    scores = {}
    with RolloutPool(config.benchmark, EVALUATION_EPISODES, **env_kwargs(config)) as pool:
        for pair in state.pairs:
            model = load_agent(config.agent, output, name=pair.agent)
            rewards = [r.reward for r in pool.run(validation, SB3Policy(model))]
            scores[pair.agent] = np.mean(rewards)
    best = max(scores, key=lambda agent: scores[agent])
    copy_checkpoint(output, best, output, POLICY)
    return TrainStats(
        steps=steps * len(state.pairs),
        episodes=episodes,
        failures=failures,
        mean_reward=float(np.mean(returns)) if returns else None,
        mean_genetic_distance=float(np.mean(distances)),
        total_steps=timesteps[best],
        seconds=time.perf_counter() - start,
    )


def poet_curriculum(request: CurriculumRequest) -> CurriculumResult:
    """The ``poet`` method's search: evolve the (env, agent) pairs, sample each env's scenarios.

    Args:
        request: the epoch's request (see `gc_lib.methods.method.Method.curriculum`; it needs
            ``checkpoint``).
    """
    config, pool = request.config, request.pool
    start, steps_before, episodes_before = time.perf_counter(), pool.env_steps, pool.episodes
    enc = encoder(config.benchmark)
    state = POETState.from_dict(request.state, len(enc.groups))
    if request.checkpoint is None:
        raise ValueError("poet needs the run's checkpoints (CurriculumRequest.checkpoint)")
    state, info = evolve(config, request.epoch, state, pool, request.checkpoint)
    curriculum = pair_curricula(config, state, stream(config.seed, "train", request.epoch))
    extra = {
        **info,
        "pairs": float(len(state.pairs)),
        "mean_difficulty": float(np.mean([np.mean(p.difficulty) for p in state.pairs])),
        "max_difficulty": float(max(np.mean(p.difficulty) for p in state.pairs)),
    }
    episodes = pool.episodes - episodes_before
    stats = search_stats(
        curriculum,
        iterations=1 if episodes else 0,
        episodes=episodes,
        env_steps=pool.env_steps - steps_before,
        seconds=time.perf_counter() - start,
        extra=extra,
    )
    return CurriculumResult(curriculum, stats, state=state.to_dict())


def poet_trainer(request: TrainingRequest) -> TrainStats:
    """Train every pair's agent on its environment (the `Trainer` of ``poet``).

    Args:
        request: the epoch's request (see `gc_lib.methods.method.Method.train`).
    """
    config = request.config
    state = POETState.from_dict(request.state, len(encoder(config.benchmark).groups))
    return train_pairs(
        config,
        request.epoch,
        request.curriculum,
        state,
        request.checkpoint,
        request.output,
        request.progress,
    )
