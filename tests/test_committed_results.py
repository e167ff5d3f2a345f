"""Every committed experiment report is rebuilt from the run records committed beside it.

An experiment folder under ``docs/results/`` that holds a ``spec.toml``, a ``runs/`` folder of
records (written by ``gcurriculum report --keep``) and a ``results.md`` must give back exactly
that ``results.md`` when ``gcurriculum report --spec ... --records .../runs`` runs on a clean
clone: the published tables come from the repository alone, and a record that is missing, doubled
or of another config fails here (the pooling refuses it). A partial table (of an experiment
stopped or still running: its ``results.md`` says "Partial tables" and which runs it leaves out
or has unfinished) is rebuilt with ``--partial`` (and ``--unfinished``), and must name the same
gaps. A ``failures.md`` beside a ``runs/`` folder is what ``gcurriculum failures runs/*`` prints
on its records, a ``retest.md`` what ``gcurriculum retest runs/*`` prints on the curriculum
retests they keep (both with ``--from-epoch N`` where the table begins "Epochs N on."). A script
committed beside the table it prints (``<name>.py`` and ``<name>.md``)
must print that table again.
"""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from flows.cli import app

ROOT = Path(__file__).resolve().parents[1]
EXPERIMENTS = sorted(
    p.parent.relative_to(ROOT)
    for p in (ROOT / "docs" / "results").rglob("spec.toml")
    if (p.parent / "runs").is_dir() and (p.parent / "results.md").is_file()
)


def test_some_experiment_keeps_its_records() -> None:
    assert EXPERIMENTS, "no folder under docs/results holds spec.toml, runs/ and results.md"


@pytest.mark.parametrize("folder", EXPERIMENTS, ids=str)
def test_the_report_is_rebuilt_from_its_records(
    folder: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.chdir(ROOT)  # the report names each record by the path it was given
    published = (folder / "results.md").read_text()
    flags = ["--partial"] if "**Partial tables.**" in published else []
    flags += ["--unfinished"] if "Unfinished runs, tabulated" in published else []
    result = CliRunner().invoke(
        app,
        [
            "report",
            "--spec",
            str(folder / "spec.toml"),
            "--records",
            str(folder / "runs"),
            "--out",
            str(tmp_path),
            *flags,
        ],
    )
    assert result.exit_code == 0, result.output
    rebuilt = (tmp_path / "results.md").read_text()
    assert rebuilt == published


FAILURE_TABLES = sorted(
    p.parent.relative_to(ROOT)
    for p in (ROOT / "docs" / "results").rglob("failures.md")
    if (p.parent / "runs").is_dir()
)


def test_some_experiment_keeps_its_failure_lists() -> None:
    assert FAILURE_TABLES, "no folder under docs/results holds failures.md and runs/"


def _records_table(folder: Path, command: str) -> tuple[str, str]:
    """What ``gcurriculum <command> <folder>/runs/*`` prints (with ``--from-epoch N`` when the
    committed ``<command>.md`` begins "Epochs N on."), and that committed table."""
    published = (ROOT / folder / f"{command}.md").read_text()
    runs = sorted(str(p) for p in (ROOT / folder / "runs").iterdir() if p.is_dir())
    since = re.match(r"Epochs (\d+) on\.\n", published)
    options = ["--from-epoch", since[1]] if since else []
    result = CliRunner().invoke(app, [command, *runs, *options])
    assert result.exit_code == 0, result.output
    return result.stdout, published


@pytest.mark.parametrize("folder", FAILURE_TABLES, ids=str)
def test_the_failure_table_is_rebuilt_from_its_records(folder: Path) -> None:
    """``gcurriculum failures <folder>/runs/*`` prints ``<folder>/failures.md``."""
    printed, published = _records_table(folder, "failures")
    assert printed == published


RETEST_TABLES = sorted(
    p.parent.relative_to(ROOT)
    for p in (ROOT / "docs" / "results").rglob("retest.md")
    if (p.parent / "runs").is_dir()
)


@pytest.mark.parametrize("folder", RETEST_TABLES, ids=str)
def test_the_retest_table_is_rebuilt_from_its_records(folder: Path) -> None:
    """``gcurriculum retest <folder>/runs/*`` prints ``<folder>/retest.md`` from the retests
    the records keep (a record cannot replay: it has no policies)."""
    printed, published = _records_table(folder, "retest")
    assert printed == published


SCRIPTS = sorted(
    p.relative_to(ROOT)
    for p in (ROOT / "docs" / "results").glob("*/*.py")
    if p.with_suffix(".md").is_file()
)


@pytest.mark.parametrize("script", SCRIPTS, ids=str)
def test_a_committed_script_prints_its_committed_table(script: Path) -> None:
    """``docs/results/<folder>/<name>.py`` beside a ``<name>.md`` prints exactly that file."""
    printed = subprocess.run(
        [sys.executable, str(script)], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout
    assert printed == (ROOT / script).with_suffix(".md").read_text()
