"""``gcurriculum``: the command line, one module per command group.

- `training`: ``train``, ``resume``; `policy`: ``evaluate``, ``replay``;
- `comparisons`: ``compare``, ``report``, ``table``, ``progress``, ``repeats``, ``failures``,
  ``retest``; `configs`: ``show-config``, ``config-reference``, ``methods``; `serving`: ``serve``;
- `retrain`: ``retrain``, ``promote``, ``rollback``, ``archive ...``; `stack`: ``stack ...``.

Commands only parse and print: what a value may be and what a run does live in ``schemas``,
``gc_lib`` and ``experiments``, the flows they start in ``flows``. Every input is validated
before anything runs: a bad value prints one line naming the field and exits with code 2
(`support.fail`), with nothing written to MLflow or the run directory.

Each command imports what it runs (torch, JAX, Prefect's engine, MLflow, the simulators)
inside its own body, not at the top of its module: ``gcurriculum --help`` and a refused input
answer in about a second instead of the 4-6 s those imports take here. The command modules
say so where their imports are.
"""

from __future__ import annotations

import typer

import flows  # noqa: F401  (quiet Prefect defaults before Prefect is imported)
from gcurriculum import comparisons, configs, policy, retrain, serving, stack, training

app = typer.Typer(
    add_completion=False,
    no_args_is_help=True,
    help="Robust RL via Genetic Curriculum: train, evaluate and replay scenario genomes.",
)
for group in (training, comparisons, policy, configs, serving, retrain, stack):
    app.add_typer(group.app)


def main() -> None:
    app()
