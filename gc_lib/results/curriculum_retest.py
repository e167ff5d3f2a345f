"""Does training on a curriculum fix its scenarios? Each epoch's curriculum replayed by the
policy it was searched against and by the policy trained on it.

A GC-family epoch searches failures of the frozen policy of the epoch before and trains on
them. Replaying the curriculum with that frozen policy fails it again, all but a few
scenarios: the replay runs the scenarios in other batches than the GA's population did, a
policy's actions differ in their last bits with the batch's shape
(``perf/batch_invariance.py``), and an episode near the edge between landing and
crashing can go the other way. Replaying it with the epoch's own policy says how many of its
failures the training fixed.
Training seldom meets the whole curriculum (an epoch's steps run out), so the scenarios it
played and those it never met are a control group inside one curriculum: if the played ones
are fixed no more often than the unplayed ones, the gradient steps on a failure do not fix
that failure; whatever the epoch fixed, it fixed for scenarios in general. The same run's test
failures of the epoch before, failed again by the epoch's policy (`failure_overlap`'s
persistence), are the held-out comparison.

Every GC-family epoch writes ``epochs/NNNN/curriculum_retest.json`` as it is evaluated
(`retest_of`; its share failed again is the metric ``training/curriculum_failed_again``);
`retest_run` replays it for the epochs of a run directory that lack it (runs made before, from
their policies), and kept records carry the files; `experiments.retest` tabulates them.
``gcurriculum retest`` does both.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path

from gc_lib.benchmarks.options import env_kwargs
from gc_lib.methods.genetic import GeneticCurriculum
from gc_lib.methods.method import training_schedule
from gc_lib.methods.registry import get_method
from gc_lib.results.run_store import RunDirError, RunStore
from gc_lib.rl.agents import load_agent
from gc_lib.rl.evaluation import play
from gc_lib.rl.policies import SB3Policy
from gc_lib.rl.rollout import EpisodeResult
from gc_lib.rl.schedules import curriculum_of
from schemas import Curriculum
from schemas.config import RunConfig
from schemas.results import CurriculumRetest, EpochRecord, TrainStats


def training_order(config: RunConfig, curriculum: Curriculum) -> list[int]:
    """The order in which the epoch's training meets the curriculum's scenarios
    (`training_schedule`: its consumption rule).

    Args:
        config: the run's configuration (``ga.consumption``, its seed).
        curriculum: the epoch's curriculum.
    """
    schedule = curriculum_of(training_schedule(config, curriculum.epoch, curriculum.scenarios))
    return list(range(len(curriculum.scenarios))) if schedule is None else schedule.order


def replays_curricula(method: str) -> bool:
    """Whether runs of ``method`` train on GA curricula (gc and its variants), which
    `retest_run` replays.

    Args:
        method: a method's id.
    """
    return isinstance(get_method(method), GeneticCurriculum)


def retest_run(
    run_dir: Path,
    from_epoch: int = 1,
    done: Callable[[CurriculumRetest], None] | None = None,
) -> list[CurriculumRetest]:
    """Replay each committed epoch's curriculum (from ``from_epoch`` on) with the epoch
    before's policy and the epoch's own, and write what failed (`RunStore.
    write_curriculum_retest`); epochs retested before are read, not replayed. `RunDirError`
    for a run of a method without GA curricula or an epoch whose curriculum or policy is gone.

    Args:
        run_dir: the run directory.
        from_epoch: the first epoch retested.
        done: called with each epoch's retest, read or replayed (None: not called).
    """
    store = RunStore(run_dir)
    manifest = store.read_manifest()
    config = manifest.config
    if not replays_curricula(config.method):
        raise RunDirError(
            f"run_dir: {run_dir} is a {config.method} run; retest replays the curricula of "
            "gc and its variants"
        )
    retests = []
    for record in manifest.epochs:
        if record.epoch < from_epoch or record.ga.curriculum_size == 0:
            continue  # the GA found no failure: the epoch trained on random scenarios
        retest = store.read_curriculum_retest(record.epoch)
        if retest is None:
            retest = _replay(store, config, record)
            if retest is None:
                continue
            store.write_curriculum_retest(retest)
        retests.append(retest)
        if done is not None:
            done(retest)
    return retests


def _replay(store: RunStore, config: RunConfig, record: EpochRecord) -> CurriculumRetest | None:
    """One epoch's curriculum played by the policy before and after; None if it is empty."""
    epoch = record.epoch
    for path in (
        store.curriculum_path(epoch),
        store.policy_path(epoch - 1),
        store.policy_path(epoch),
    ):
        if not path.exists():
            raise RunDirError(f"run_dir: {path} does not exist (retest needs the run directory)")
    curriculum = store.read_curriculum(epoch)
    scenarios = curriculum.scenarios
    if not scenarios:
        return None
    before, after = (
        SB3Policy(load_agent(config.agent, store.epoch_dir(e))) for e in (epoch - 1, epoch)
    )
    results = play(
        config.benchmark,
        [(before, scenarios), (after, scenarios)],
        env_kwargs(config),
        config.rollout_envs,
    )
    return retest_of(config, curriculum, record.train, *results)


def retest_of(
    config: RunConfig,
    curriculum: Curriculum,
    train: TrainStats,
    before: Sequence[EpisodeResult],
    after: Sequence[EpisodeResult],
) -> CurriculumRetest:
    """The retest of ``curriculum`` from its scenarios' episodes under the frozen policy
    (``before``) and the policy trained on it (``after``), with what training played (its
    order and ``train``'s coverage).

    Args:
        config: the run's configuration (the training order).
        curriculum: the epoch's curriculum.
        train: the epoch's training stats (their curriculum coverage).
        before: the curriculum's episodes under the frozen policy it was searched against, in its
            order.
        after: its episodes under the epoch's trained policy, in its order.
    """
    scenarios = len(curriculum.scenarios)
    return CurriculumRetest(
        epoch=curriculum.epoch,
        scenarios=scenarios,
        order=training_order(config, curriculum),
        played=round((train.curriculum_coverage or 0.0) * scenarios),
        failed_before=[i for i, r in enumerate(before) if r.failed],
        failed_after=[i for i, r in enumerate(after) if r.failed],
    )
