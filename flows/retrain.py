"""The re-training flow: champion and challenger, the failure archive, a promotion gate.

1. The champion is the ``champion`` alias of ``gcurriculum-<benchmark>-<method>``. The
   challenger warm-starts from its checkpoint (policy and optimisers, and the replay buffer
   where its run still keeps one) and trains ``epochs`` more epochs of the method, in a run of
   its own (seed: the number of versions registered so far, so every re-training differs).
2. Champion and challenger play the same scenarios: the held-out test set and the failure
   archive as it was before this run. The gate (`gc_lib.results.promotion`) promotes the challenger
   only when it fails significantly less (exact McNemar) without losing reward; then
   ``champion`` moves to it and the former champion becomes ``previous-champion``.
   Otherwise the challenger is tagged ``gate=rejected``. With no champion yet, the new
   version becomes the champion.
3. The challenger run's failures join the archive (a new version).

The decision is on the challenger's version (tags), its MLflow run (tags ``gate_*`` and
metrics) and in a Prefect markdown artifact. Scheduled through ``prefect.yaml`` (a process
work pool, at most one re-training at a time) or ``gcurriculum serve --flow retrain``.
"""

from __future__ import annotations

from datetime import datetime
from pathlib import Path

from prefect import flow, get_run_logger

from flows.genetic_curriculum import genetic_curriculum
from gc_lib.benchmarks.options import env_kwargs
from gc_lib.methods.registry import configure
from gc_lib.rl.agents import POLICY_FILE
from gc_lib.rl.backends import zip_identity
from schemas.benchmark import slug
from schemas.naming import registered_model_name
from schemas.promotion import RetrainConfig, RetrainResult
from tasks import archive_store, registry
from tasks.retrain import champion_checkpoint, gate_task, update_archive


@flow(name="retrain", log_prints=False)
def retrain(request: RetrainConfig, run_dir: str | None = None) -> RetrainResult:
    """Warm-start a challenger from the champion, train it, and promote it only if it is better.

    Args:
        request: Benchmark, method, preset, epochs K, overrides, gate and archive settings.
        run_dir: The challenger's run directory (default: a new one under ``runs_root``).
    """
    name = registered_model_name(request.benchmark, request.method)
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    run_dir = run_dir or str(
        Path(request.runs_root) / slug(request.benchmark) / f"retrain-{request.method}-{stamp}"
    )
    champion_version, checkpoint = champion_checkpoint(name, str(Path(run_dir) / "champion"))
    overrides = {**request.overrides, "epochs": request.epochs, "init_from": checkpoint}
    if checkpoint is not None and "agent.backend" not in request.overrides:
        # the challenger continues the champion's networks, so it trains on their backend
        overrides["agent.backend"] = zip_identity(Path(checkpoint) / POLICY_FILE)[0]
    config = configure(
        request.benchmark,
        request.preset,
        method=request.method,
        seed=registry.version_count(name),
        overrides=overrides,
    )
    archive = archive_store.load_archive(request.benchmark, request.archive_cap)
    summary = genetic_curriculum(config, run_dir, True)
    assert summary.model_uri is not None
    decision = None
    if champion_version is None:
        registry.set_champion(name, summary.model_uri.rsplit("/", 1)[1])
        get_run_logger().info("no champion yet: %s is the champion", summary.model_uri)
    else:
        test_size = config.final_test_set_size or config.test_set_size
        decision = gate_task(
            request,
            champion_version,
            summary.model_uri,
            archive,
            test_size,
            env_kwargs(config),
        )
    archive_version = update_archive(request, run_dir)
    after = registry.alias_version(name, registry.CHAMPION)
    assert after is not None
    return RetrainResult(
        challenger=summary.model_uri,
        champion_before=None if champion_version is None else f"models:/{name}/{champion_version}",
        champion_after=after.uri,
        decision=decision,
        archive_version_used=archive.version,
        archive_version=archive_version,
        run_dir=run_dir,
    )
