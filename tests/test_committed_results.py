"""Every committed experiment table is rebuilt from the run records committed beside it.

``docs/results/rebuild.py`` (one command for all of them) finds what to rebuild and how; here
each of those rebuilds must give back exactly the committed text:

- an experiment folder's ``results.md`` (``spec.toml`` + ``runs/`` of records written by
  ``gcurriculum report --keep``): the published tables come from the repository alone, and a
  record that is missing, doubled or of another config fails here (the pooling refuses it). A
  partial table (of an experiment stopped or still running) is rebuilt with ``--partial`` (and
  ``--unfinished``) and must name the same gaps;
- a ``failures.md`` / ``retest.md`` beside a ``runs/`` folder: what ``gcurriculum failures`` /
  ``retest`` print on those records (a record cannot replay: retest reads the retests it keeps);
- a ``stress.md`` beside a ``stress/`` folder of stress tests: their pooled table;
- a script committed beside the table it prints (``<name>.py`` and ``<name>.md``).
"""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tests.scripts import load_script

ROOT = Path(__file__).resolve().parents[1]
rebuild = load_script(ROOT / "docs" / "results" / "rebuild.py", "docs_results_rebuild")


def _same(rebuilt) -> None:
    assert rebuilt.content.decode() == (ROOT / rebuilt.path).read_text(), rebuilt.path


def test_there_is_something_of_each_kind_to_rebuild() -> None:
    assert rebuild.experiments() and rebuild.record_tables("failures") and rebuild.scripts()
    assert rebuild.record_tables("retest") and rebuild.stress_folders()


@pytest.mark.parametrize("folder", rebuild.experiments(), ids=str)
def test_the_report_is_rebuilt_from_its_records(folder: Path) -> None:
    (results,) = [r for r in rebuild.rebuild_report(folder) if r.is_text]
    assert results.path == folder / "results.md"
    _same(results)


@pytest.mark.parametrize("folder", rebuild.record_tables("failures"), ids=str)
def test_the_failure_table_is_rebuilt_from_its_records(folder: Path) -> None:
    _same(rebuild.rebuild_records_table(folder, "failures"))


@pytest.mark.parametrize("folder", rebuild.record_tables("retest"), ids=str)
def test_the_retest_table_is_rebuilt_from_its_records(folder: Path) -> None:
    _same(rebuild.rebuild_records_table(folder, "retest"))


@pytest.mark.parametrize("folder", rebuild.stress_folders(), ids=str)
def test_the_pooled_stress_table_is_rebuilt_from_its_records(folder: Path) -> None:
    _same(rebuild.rebuild_stress_table(folder))


@pytest.mark.parametrize("script", rebuild.scripts(), ids=str)
def test_a_committed_script_prints_its_committed_table(script: Path) -> None:
    _same(rebuild.rebuild_script(script))


def test_a_partial_table_is_rebuilt_with_the_flags_it_was_written_with() -> None:
    assert rebuild.report_flags("# x\n\n| a |") == []
    partial = "**Partial tables.** Left out: gc seed 3 (no record)."
    assert rebuild.report_flags(partial) == ["--partial"]
    unfinished = "**Partial tables.** Unfinished runs, tabulated with the epochs they have: ..."
    assert rebuild.report_flags(unfinished) == ["--partial", "--unfinished"]


def test_check_names_a_table_that_differs_and_writes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """``rebuild.py --check`` on a copy of one experiment whose table was edited by hand."""
    folder = rebuild.record_tables("failures")[0]
    copy = tmp_path / "docs" / "results" / folder.name
    copy.mkdir(parents=True)
    for item in ("runs", "failures.md"):
        source = ROOT / folder / item
        if source.is_dir():
            shutil.copytree(source, copy / item)
        else:
            (copy / item).write_text(source.read_text())
    edited = (copy / "failures.md").read_text().replace("policies", "policies (edited)", 1)
    (copy / "failures.md").write_text(edited)
    monkeypatch.setattr(rebuild, "ROOT", tmp_path)
    monkeypatch.setattr(rebuild, "RESULTS", tmp_path / "docs" / "results")
    assert rebuild.main(["--check"]) == 1
    out, err = capsys.readouterr()
    assert f"differs   docs/results/{folder.name}/failures.md" in out
    assert "1 file(s) differ from their records' rebuild" in err
    assert (copy / "failures.md").read_text() == edited
    assert rebuild.main([]) == 0
    assert (copy / "failures.md").read_text() == (ROOT / folder / "failures.md").read_text()
    assert f"rewritten docs/results/{folder.name}/failures.md" in capsys.readouterr().out
    assert rebuild.main(["--check"]) == 0


def test_the_results_page_opens_with_the_paper_shaped_table_its_records_give() -> None:
    page = rebuild.rebuild_results_page()
    assert page is not None, "docs/results.md has no <!-- table: ... --> markers"
    head = (ROOT / "docs" / "results.md").read_text().splitlines()[:6]
    assert any(line.startswith("<!-- table: ") for line in head)
    _same(page)
