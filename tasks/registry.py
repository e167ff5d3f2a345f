"""The MLflow model registry: one registered model per benchmark and method, a version per
finished run (its validation-selected policy), and the aliases of re-training.

- ``champion``: the deployed policy; ``previous-champion``: the one it replaced.
- A version carries its **lineage** as tags: ``parent`` (the version it was warm-started from,
  ``from scratch``, or the checkpoint it started from), ``git_commit`` (the code that trained
  it), ``config_hash``, ``curricula`` (the artifact path of its curricula), ``seed``,
  ``preset``, ``epoch`` (the selected epoch), ``benchmark``, ``environment``, its validation
  and final-test failure rates; a gate adds ``gate`` (promoted / rejected / stale), its
  p-values, its seed stream and the archive version it played.
- How ``champion`` moves, and the history of its moves: `tasks.champion`.

Registration is idempotent: a finished run registers one version, however often its last
task is retried or resumed, and the version is linked to the logged model (``model_id``).
"""

from __future__ import annotations

import importlib.metadata
import json
import logging
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mlflow
import numpy as np
from mlflow.entities.model_registry import ModelVersion
from mlflow.exceptions import MlflowException
from mlflow.models import infer_signature

from gc_lib.benchmarks.options import env_kwargs_of_record, env_record
from gc_lib.results.run_store import RunStore
from gc_lib.rl.agents import load_policy_file
from gc_lib.rl.checkpoint_files import POLICY_FILE
from gc_lib.system.code_version import code_version
from schemas.config import RunConfig
from schemas.naming import registered_model_name
from tasks.tracking import client, tracking_uri

POLICY_MODEL_CODE = Path(__file__).with_name("policy_model.py")
CHAMPION = "champion"
PREVIOUS = "previous-champion"


class RegistryError(ValueError):
    """An unknown model, version or alias (one-line message)."""


_REQUIREMENTS: dict[str, tuple[str, ...]] = {
    "sb3": ("stable-baselines3", "torch", "numpy", "gymnasium"),
    "sbx": ("sbx-rl", "jax", "jaxlib", "flax", "stable-baselines3", "torch", "numpy", "gymnasium"),
}
"""What the logged model needs to load, by backend (SBX builds on SB3, which needs torch)."""


def _requirements(backend: str) -> list[str]:
    return [f"{name}=={importlib.metadata.version(name)}" for name in _REQUIREMENTS[backend]]


def _existing_version(name: str, run_id: str, epoch: int) -> ModelVersion | None:
    try:
        versions = client().search_model_versions(f"name = '{name}' and run_id = '{run_id}'")
    except MlflowException:
        return None
    same = [v for v in versions if v.tags.get("epoch") == str(epoch)]
    return same[0] if same else None


def log_policy_model(
    run_id: str,
    policy_zip: Path,
    config: RunConfig,
    obs_example: np.ndarray,
    epoch: int,
    results: dict[str, float] | None = None,
) -> str:
    """Log the policy of ``epoch`` as a pyfunc model and register it (once), with its lineage
    tags (and ``results``, e.g. its validation and test failure rates); its models:/ URI."""
    mlflow_client = client()
    name = registered_model_name(config.benchmark, config.method)
    existing = _existing_version(name, run_id, epoch)
    if existing is not None:
        return f"models:/{name}/{existing.version}"
    model = load_policy_file(policy_zip)
    environment = env_record(config)
    actions, _ = model.predict(obs_example, deterministic=True)
    signature = infer_signature(obs_example, np.asarray(actions, dtype=np.float32))
    mlflow.set_tracking_uri(tracking_uri())
    # MLflow logs its validation of the input example at INFO; a normal run stays quiet.
    pyfunc_logger = logging.getLogger("mlflow.pyfunc")
    level = pyfunc_logger.level
    pyfunc_logger.setLevel(logging.WARNING)
    try:
        with mlflow.start_run(run_id=run_id):
            info = mlflow.pyfunc.log_model(
                name="policy",
                python_model=str(POLICY_MODEL_CODE),
                artifacts={"policy": str(policy_zip)},
                model_config={
                    "algorithm": config.agent.algorithm,
                    "backend": config.agent.backend,
                    "benchmark": config.benchmark,
                    "environment": environment,
                },
                signature=signature,
                input_example=obs_example,
                pip_requirements=_requirements(config.agent.backend),
            )
    finally:
        pyfunc_logger.setLevel(level)
    try:
        mlflow_client.get_registered_model(name)
    except MlflowException:
        mlflow_client.create_registered_model(
            name, description=f"Policies trained by {config.method} on {config.benchmark}."
        )
    version = mlflow_client.create_model_version(
        name,
        source=info.model_uri,
        run_id=run_id,
        model_id=info.model_id,
        tags={
            "seed": str(config.seed),
            "preset": config.preset,
            "epoch": str(epoch),
            "benchmark": config.benchmark,
            "environment": json.dumps(environment, sort_keys=True),
            "parent": "from scratch"
            if config.init_from is None
            else f"checkpoint {config.init_from}",
            "git_commit": code_version(),
            "config_hash": config.config_hash(),
            "curricula": f"runs:/{run_id}/curricula",
            **{key: f"{value:.6g}" for key, value in (results or {}).items()},
        },
    )
    return f"models:/{name}/{version.version}"


@dataclass(frozen=True)
class VersionInfo:
    name: str
    version: str
    run_id: str
    benchmark: str
    epoch: int
    run_dir: str | None
    env_options: dict[str, Any] = field(default_factory=dict)
    """What the run's environments were made with (`gc_lib.rl.training.env_kwargs`)."""

    @property
    def uri(self) -> str:
        return f"models:/{self.name}/{self.version}"


def version_info(name: str, version: str) -> VersionInfo:
    """A registered version and where its policy came from; `RegistryError` if unknown."""
    mlflow_client = client()
    try:
        found = mlflow_client.get_model_version(name, version)
    except MlflowException:
        raise RegistryError(f"version: no version {version} of model {name!r}") from None
    run = mlflow_client.get_run(found.run_id)
    return VersionInfo(
        name=name,
        version=str(found.version),
        run_id=found.run_id,
        benchmark=found.tags.get("benchmark") or run.data.tags.get("benchmark", ""),
        epoch=int(found.tags.get("epoch", "0")),
        run_dir=run.data.tags.get("run_dir"),
        env_options=env_kwargs_of_record(json.loads(found.tags.get("environment", "{}"))),
    )


def alias_version(name: str, alias: str) -> VersionInfo | None:
    """The version an alias points at, or None (no such model or alias)."""
    try:
        found = client().get_model_version_by_alias(name, alias)
    except MlflowException:
        return None
    return version_info(name, str(found.version))


def versions(name: str) -> list[VersionInfo]:
    """Every registered version of ``name``, oldest first (none: an empty list)."""
    try:
        found = client().search_model_versions(f"name = '{name}'")
    except MlflowException:
        return []
    return [version_info(name, str(v.version)) for v in sorted(found, key=lambda v: int(v.version))]


def version_tags(name: str, version: str) -> dict[str, str]:
    return dict(client().get_model_version(name, version).tags)


def recorded_rate(name: str, version: str, key: str) -> float | None:
    """A failure rate the version's tags record (``validation_failure_rate`` or
    ``test_failure_rate``), None if it has none."""
    value = version_tags(name, version).get(key)
    return None if value is None else float(value)


def best_registered_version(name: str) -> VersionInfo | None:
    """The registered version with the lowest recorded validation failure rate (ties: the
    newest); versions without one come last. None when nothing is registered."""
    found = versions(name)
    if not found:
        return None

    def key(info: VersionInfo) -> tuple[float, int]:
        rate = recorded_rate(name, info.version, "validation_failure_rate")
        return (rate if rate is not None else 2.0, -int(info.version))

    return min(found, key=key)


def version_count(name: str) -> int:
    try:
        return len(client().search_model_versions(f"name = '{name}'"))
    except MlflowException:
        return 0


def lineage(name: str, version: str) -> list[dict[str, str]]:
    """The version, its parent, its parent's parent ... to the first ancestor: each with its
    lineage tags (``version`` and ``run_id`` added)."""
    chain: list[dict[str, str]] = []
    seen: set[str] = set()
    current: str | None = version
    while current is not None and current not in seen:
        seen.add(current)
        info = version_info(name, current)
        tags = {"version": info.version, "run_id": info.run_id, **version_tags(name, current)}
        chain.append(tags)
        parent = tags.get("parent", "")
        prefix = f"models:/{name}/"
        current = parent[len(prefix) :] if parent.startswith(prefix) else None
    return chain


def tag_version(name: str, version: str, tags: dict[str, str]) -> None:
    mlflow_client = client()
    for key, value in tags.items():
        mlflow_client.set_model_version_tag(name, version, key, value)


def policy_checkpoint(info: VersionInfo, scratch: Path) -> Path:
    """A checkpoint directory of the version's policy: its run's epoch directory when it is
    still on this machine (optimisers, and the replay buffer if kept), else the registered
    policy file downloaded into ``scratch``."""
    if info.run_dir is not None:
        local = RunStore(info.run_dir).epoch_dir(info.epoch)
        if (local / POLICY_FILE).exists():
            return local
    mlflow.set_tracking_uri(tracking_uri())
    target = scratch / f"{info.name}-{info.version}"
    target.mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        model_dir = Path(mlflow.artifacts.download_artifacts(artifact_uri=info.uri, dst_path=tmp))
        zips = list(model_dir.rglob("*.zip"))
        if not zips:
            raise RegistryError(f"version: {info.uri} holds no policy file")
        (target / POLICY_FILE).write_bytes(zips[0].read_bytes())
    return target


def resolve(model: str) -> tuple[str, str]:
    """``MODEL@alias`` or ``MODEL/version`` (a ``models:/`` prefix allowed) as (name, version);
    `RegistryError` for an unknown alias or a malformed reference."""
    reference = model.removeprefix("models:/")
    if "@" in reference:
        name, alias = reference.split("@", 1)
        found = alias_version(name, alias)
        if found is None:
            raise RegistryError(f"model: {name!r} has no alias {alias!r}")
        return name, found.version
    name, _, version = reference.rpartition("/")
    if not name or not version.isdigit():
        raise RegistryError(f"model: {model!r} is neither MODEL@alias nor MODEL/version")
    version_info(name, version)  # exists?
    return name, version
