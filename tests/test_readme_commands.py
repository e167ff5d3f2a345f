"""The README's two commands are the ones CI and users run."""

from __future__ import annotations

import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def _bash_blocks() -> list[str]:
    text = (ROOT / "README.md").read_text()
    return re.findall(r"```bash\n(.*?)```", text, flags=re.S)


def test_ci_runs_the_readme_test_command() -> None:
    blocks = _bash_blocks()
    setup_and_run, setup_and_test = blocks[0].strip(), blocks[1].strip()
    assert "gcurriculum train --preset demo" in setup_and_run
    assert setup_and_test.endswith("python -m pytest")
    ci_lines = (ROOT / ".ci" / "run").read_text().splitlines()
    assert setup_and_test in ci_lines


def test_config_reference_is_current() -> None:
    from schemas.reference import config_reference

    assert (ROOT / "docs" / "config.md").read_text() == config_reference() + "\n"


def test_metrics_reference_is_current() -> None:
    from schemas.metrics import metrics_reference

    header = (ROOT / "docs" / "metrics.md").read_text().split("\n\n| metric |")[0]
    assert (ROOT / "docs" / "metrics.md").read_text() == f"{header}\n\n{metrics_reference()}"
