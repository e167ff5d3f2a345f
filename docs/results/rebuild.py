"""Rebuild every committed table and plot under docs/results from the records beside it.

One command for all of them, on a clean clone (the README's install):

    python docs/results/rebuild.py           # rewrite each file that differs, list them all
    python docs/results/rebuild.py --check   # write nothing; exit 1 naming each that differs

What it rebuilds, by what each folder holds:

- ``spec.toml``, ``runs/`` and ``results.md``: ``gcurriculum report --spec spec.toml --records
  runs`` gives ``results.md`` and ``curves.png``, with ``--partial`` where the published table
  says "**Partial tables.**" and ``--unfinished`` where it tabulates unfinished runs (an
  experiment stopped or still running);
- ``failures.md`` / ``retest.md`` beside ``runs/``: what ``gcurriculum failures runs/*`` /
  ``gcurriculum retest runs/*`` print (with ``--from-epoch N`` where the table begins "Epochs N
  on.");
- ``stress.md`` beside a ``stress/`` folder of stress tests (``gcurriculum stress --out
  stress/<run>``): `experiments.stress_table.folder_markdown`'s pooled table of them;
- ``<name>.py`` beside ``<name>.md`` in an experiment folder: what the script prints;
- the paper-shaped table at the top of docs/results.md, between ``<!-- table: TOML -->`` and
  ``<!-- /table -->``: what ``gcurriculum table --spec TOML --links results`` prints.

``tests/test_committed_results.py`` runs the same rebuilds and requires every text file to be
what is committed. ``--check`` compares the text files only, as the test does (a PNG's bytes
depend on the matplotlib build); without it the plots are rewritten too. Prose in
docs/results.md quoting these tables is not rebuilt: update it by hand.
"""

from __future__ import annotations

import argparse
import contextlib
import re
import subprocess
import sys
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from experiments.store import SPEC_FILE, ExperimentStore

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "results"


@dataclass(frozen=True)
class Rebuilt:
    """A file as its records rebuild it; ``path`` relative to the repository root."""

    path: Path
    content: bytes

    @property
    def is_text(self) -> bool:
        return self.path.suffix == ".md"

    def matches(self) -> bool:
        """The committed file is exactly this."""
        committed = ROOT / self.path
        return committed.is_file() and committed.read_bytes() == self.content


def experiments() -> list[Path]:
    """Folders (relative to the root) holding ``spec.toml``, ``runs/`` and ``results.md``."""
    return sorted(
        p.parent.relative_to(ROOT)
        for p in RESULTS.rglob(SPEC_FILE)
        if (s := ExperimentStore(p.parent)).records.root.is_dir() and s.results_path.is_file()
    )


def record_tables(command: str) -> list[Path]:
    """Folders holding a ``<command>.md`` (failures, retest) beside a ``runs/`` folder."""
    return sorted(
        p.parent.relative_to(ROOT)
        for p in RESULTS.rglob(f"{command}.md")
        if ExperimentStore(p.parent).records.root.is_dir()
    )


def scripts() -> list[Path]:
    """``docs/results/<folder>/<name>.py`` files beside a ``<name>.md``."""
    return sorted(
        p.relative_to(ROOT) for p in RESULTS.glob("*/*.py") if p.with_suffix(".md").is_file()
    )


def report_flags(published: str) -> list[str]:
    """The ``report`` options a published ``results.md`` was written with."""
    flags = ["--partial"] if "**Partial tables.**" in published else []
    return flags + (["--unfinished"] if "Unfinished runs, tabulated" in published else [])


def _cli(args: list[str]) -> str:
    """``gcurriculum ARGS`` in this process, from the repository root (reports name each
    record by the path given); its standard output. A failing command raises."""
    from typer.testing import CliRunner

    from gcurriculum import app

    with contextlib.chdir(ROOT):
        result = CliRunner().invoke(app, args)
    if result.exit_code != 0:
        raise RuntimeError(f"gcurriculum {' '.join(args)} failed:\n{result.output}")
    return result.stdout


def rebuild_report(folder: Path) -> list[Rebuilt]:
    """``folder``'s ``results.md`` and ``curves.png`` from its spec and records."""
    store = ExperimentStore(folder)
    published = (ROOT / store.results_path).read_text()
    with tempfile.TemporaryDirectory() as out:
        spec, records = str(store.spec_path), str(store.records.root)
        _cli(
            ["report", "--spec", spec, "--records", records, "--out", out, *report_flags(published)]
        )
        written = ExperimentStore(out)
        return [
            Rebuilt(folder / path.name, path.read_bytes())
            for path in (written.results_path, written.curves_path)
            if path.is_file()
        ]


def rebuild_records_table(folder: Path, command: str) -> Rebuilt:
    """``folder``'s ``<command>.md``: what ``gcurriculum <command> runs/*`` prints."""
    published = (ROOT / folder / f"{command}.md").read_text()
    runs = sorted(
        str(p) for p in (ROOT / ExperimentStore(folder).records.root).iterdir() if p.is_dir()
    )
    since = re.match(r"Epochs (\d+) on\.\n", published)
    options = ["--from-epoch", since[1]] if since else []
    return Rebuilt(folder / f"{command}.md", _cli([command, *runs, *options]).encode())


def stress_folders() -> list[Path]:
    """Folders holding a ``stress.md`` beside a ``stress/`` folder."""
    return sorted(
        p.parent.relative_to(ROOT)
        for p in RESULTS.rglob("stress.md")
        if (p.parent / "stress").is_dir()
    )


def rebuild_stress_table(folder: Path) -> Rebuilt:
    """``folder``'s ``stress.md``: the pooled table of ``folder/stress/*/stress.json``."""
    from experiments.stress_table import folder_markdown

    return Rebuilt(folder / "stress.md", folder_markdown(ROOT / folder / "stress", ROOT).encode())


def rebuild_script(script: Path) -> Rebuilt:
    """What ``python <script>`` prints, as its ``<name>.md``."""
    printed = subprocess.run(
        [sys.executable, str(script)], cwd=ROOT, capture_output=True, text=True, check=True
    ).stdout
    return Rebuilt(script.with_suffix(".md"), printed.encode())


TABLE = re.compile(r"(<!-- table: (\S+) -->\n)(.*?)(<!-- /table -->)", flags=re.S)


def rebuild_results_page(page: Path = Path("docs/results.md")) -> Rebuilt | None:
    """``page`` with the table between its markers as its spec rebuilds it (None: no page, or
    no markers in it)."""
    if not (ROOT / page).is_file():
        return None
    text = (ROOT / page).read_text()
    found = TABLE.search(text)
    if found is None:
        return None
    table = _cli(["table", "--spec", found[2], "--links", "results"])
    rebuilt = text[: found.start(3)] + table + text[found.end(3) :]
    return Rebuilt(page, rebuilt.encode())


def everything() -> Iterator[Rebuilt]:
    """Every rebuildable file under docs/results, folder by folder."""
    for folder in experiments():
        yield from rebuild_report(folder)
    for command in ("failures", "retest"):
        for folder in record_tables(command):
            yield rebuild_records_table(folder, command)
    for folder in stress_folders():
        yield rebuild_stress_table(folder)
    for script in scripts():
        yield rebuild_script(script)
    page = rebuild_results_page()
    if page is not None:
        yield page


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="Write nothing; exit 1 on a change.")
    args = parser.parse_args(argv)
    differing = []
    for rebuilt in everything():
        if args.check and not rebuilt.is_text:
            continue
        same = rebuilt.matches()
        if not same:
            differing.append(rebuilt.path)
            if not args.check:
                (ROOT / rebuilt.path).write_bytes(rebuilt.content)
        state = "same" if same else ("differs" if args.check else "rewritten")
        print(f"{state:9} {rebuilt.path}", flush=True)
    if args.check and differing:
        print(f"{len(differing)} file(s) differ from their records' rebuild", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
