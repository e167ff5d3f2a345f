"""The re-training flow: champion and challenger, the failure archive, a two-test gate.

1. The champion is the ``champion`` alias of ``gcurriculum-<benchmark>-<method>``. With none
   yet, the best registered version on validation becomes it (recorded as a bootstrap, gated
   against nothing); with nothing registered, the flow refuses and names the command that
   trains one. Before anything trains, the flow states what its gate can detect
   (`gc_lib.results.promotion.power_statement`, from the champion's recorded failure rate).
2. The challenger warm-starts from the champion's checkpoint (policy and optimisers, and the
   replay buffer where its run still keeps one) and trains ``epochs`` more epochs of the
   method, in a run of its own (seed: the number of versions registered so far).
3. The gate (`schemas.promotion`): on fresh held-out scenarios of its own seed stream (the
   challenger's version number), the challenger must fail significantly less and keep the
   reward margin; on the failure archive as it was before this run (less the two policies' own
   test failures), it must be shown not worse than the champion by more than a margin (the
   test only warns below ``archive_min_size`` scenarios). Then ``champion`` moves to it by
   compare-and-swap: if the champion changed meanwhile (a hand ``promote``), the decision is
   ``stale`` and nothing moves.
4. The challenger run's failures join the archive (a new version).

The decision is on the challenger's version (tags, with its lineage: ``parent``, git commit,
config hash ...), its MLflow run (tags ``gate_*``, metrics ``gate/*``), the model's champion
history and a Prefect markdown artifact. Scheduled through ``prefect.yaml`` (a process work
pool, at most one re-training at a time) or ``gcurriculum serve --retrain``.
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

from prefect import flow

from flows.genetic_curriculum import genetic_curriculum
from gc_lib.methods.registry import configure
from gc_lib.rl.backends import zip_identity
from gc_lib.rl.checkpoint_files import POLICY_FILE
from schemas.benchmark import slug
from schemas.naming import registered_model_name
from schemas.promotion import RetrainConfig, RetrainResult
from tasks import archive_store, registry
from tasks.retrain import (
    champion_checkpoint,
    champion_task,
    gate_task,
    power_task,
    update_archive,
)


@flow(name="retrain", log_prints=False)
def retrain(request: RetrainConfig, run_dir: str | None = None) -> RetrainResult:
    """Warm-start a challenger from the champion, train it, and promote it only if it passes
    the gate (`schemas.promotion`).

    Args:
        request: Benchmark, method, preset, epochs K, overrides, gate and archive settings.
        run_dir: The challenger's run directory (default: a new one under ``runs_root``).
    """
    name = registered_model_name(request.benchmark, request.method)
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = run_dir or str(
        Path(request.runs_root) / slug(request.benchmark) / f"retrain-{request.method}-{stamp}"
    )
    champion_version, bootstrapped = champion_task(request)
    archive = archive_store.load_archive(request.benchmark, request.archive_cap)
    power_task(request, champion_version, archive)
    checkpoint = champion_checkpoint(request, champion_version, str(Path(run_dir) / "champion"))
    overrides = {**request.overrides, "epochs": request.epochs, "init_from": checkpoint}
    if "agent.backend" not in request.overrides:
        # the challenger continues the champion's networks, so it trains on their backend
        overrides["agent.backend"] = zip_identity(Path(checkpoint) / POLICY_FILE)[0]
    config = configure(
        request.benchmark,
        request.preset,
        method=request.method,
        seed=registry.version_count(name),
        overrides=overrides,
    )
    summary = genetic_curriculum(config, run_dir, True)
    assert summary.model_uri is not None
    decision = gate_task(request, champion_version, summary.model_uri, archive)
    archive_version = update_archive(request, run_dir)
    after = registry.alias_version(name, registry.CHAMPION)
    assert after is not None
    return RetrainResult(
        challenger=summary.model_uri,
        champion_before=f"models:/{name}/{champion_version}",
        champion_after=after.uri,
        bootstrapped=bootstrapped,
        decision=decision,
        archive_version_used=archive.version,
        archive_version=archive_version,
        run_dir=run_dir,
    )
