"""Experiment design: a comparison spec (`schemas.config.CompareConfig`, a TOML file of rows,
seeds, preset and overrides) read and checked, and expanded into the run configs of its grid,
one per row and seed (paired re-training: each seed continues its start policy)."""

from __future__ import annotations

import tomllib
from collections.abc import Collection
from pathlib import Path
from typing import Any

from gc_lib.methods.registry import configure
from schemas.config import CompareConfig, RunConfig
from schemas.presets import ConfigError


def read_spec(path: Path) -> dict[str, Any]:
    """A comparison spec (TOML: the fields of `CompareConfig`); `ConfigError` (one line) for a
    file that is missing, a folder, unreadable, not text or not TOML."""
    try:
        return tomllib.loads(path.read_text())
    except FileNotFoundError:
        raise ConfigError(f"spec: {path} does not exist") from None
    except IsADirectoryError:
        raise ConfigError(f"spec: {path} is a folder, not a TOML file") from None
    except UnicodeDecodeError:
        raise ConfigError(f"spec: {path} is not a text file (TOML is UTF-8 text)") from None
    except OSError as error:
        raise ConfigError(f"spec: {path} cannot be read ({error.strerror})") from None
    except tomllib.TOMLDecodeError as error:
        raise ConfigError(f"spec: {path} is not valid TOML ({error})") from None


def comparison_spec(
    spec: dict[str, Any] | None,
    *,
    benchmark: str | None = None,
    methods: list[str] | None = None,
    seeds: int | None = None,
    preset: str | None = None,
    overrides: dict[str, Any] | None = None,
) -> CompareConfig:
    """A comparison from a spec file's fields (None: no file) and the command line's options,
    which override the file. Without a file the rows are ``gc`` and ``base``; the benchmark
    defaults to lunar-lander. Pydantic's ValidationError for a bad field."""
    fields: dict[str, Any] = dict(spec or {})
    fields.setdefault("benchmark", "lunar-lander")
    if spec is None:
        fields["methods"] = ["gc", "base"]
    given = {"benchmark": benchmark, "seeds": seeds, "preset": preset, "methods": methods}
    fields.update({k: v for k, v in given.items() if v is not None})
    given_overrides = fields.get("overrides", {})
    if not isinstance(given_overrides, dict):
        raise ConfigError(
            f"overrides: expected a table of dotted keys (e.g. [overrides] with "
            f'"ga.mutation_prob" = 0.2), got {given_overrides!r}'
        )
    fields["overrides"] = {**given_overrides, **(overrides or {})}
    return CompareConfig.model_validate(fields)


def run_configs(
    compare: CompareConfig, only_seeds: Collection[int] | None = None
) -> list[RunConfig]:
    """Every run of the comparison, seed by seed, validated (`ConfigError` names the field);
    with ``only_seeds``, only the runs of those seeds (each must be one of the grid's)."""
    rows = compare.rows()
    all_seeds = compare.grid_seeds()
    outside = sorted(set(only_seeds or ()) - set(all_seeds))
    if only_seeds is not None and not only_seeds:
        raise ConfigError("only_seeds: no seed given")
    if outside:
        raise ConfigError(
            f"only_seeds: seed {outside[0]} is not in the comparison "
            f"(its seeds are {_seed_span(all_seeds)})"
        )
    configs = []
    for seed in all_seeds:
        if only_seeds is not None and seed not in only_seeds:
            continue
        for row in rows:
            if seed not in compare.seeds_of(row):
                continue
            overrides = {**compare.overrides, **row.overrides}
            if row.label != row.method:
                overrides["label"] = row.label
            if compare.starts:
                overrides["init_from"] = compare.starts[seed]
            try:
                config = configure(
                    compare.benchmark,
                    compare.preset,
                    method=row.method,
                    seed=seed,
                    overrides=overrides,
                )
            except ConfigError as error:
                raise ConfigError(f"{row.label}: {error}") from None
            configs.append(config)
    return configs


def _seed_span(seeds: list[int]) -> str:
    """``0..5`` for consecutive seeds from 0, else the list: ``0, 2, 3``."""
    if seeds == list(range(len(seeds))):
        return f"0..{seeds[-1]}"
    return ", ".join(map(str, seeds))
