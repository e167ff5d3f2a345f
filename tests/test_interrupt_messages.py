"""Ctrl-C and SIGTERM during a long command: the exit code (130 / 143), one line saying what
is kept and how to continue, and SIGTERM's previous handler back afterwards."""

from __future__ import annotations

import os
import signal
import time

import pytest
import typer

from gcurriculum.support import interruptible


def test_ctrl_c_exits_130_saying_what_is_kept_how_to_continue_and_see_progress(
    capsys: pytest.CaptureFixture[str],
) -> None:
    kept = interruptible("runs are kept in d", "compare --dir d", "progress --records d")
    with pytest.raises(typer.Exit) as stopped, kept:
        raise KeyboardInterrupt
    assert stopped.value.exit_code == 130
    assert capsys.readouterr().err == (
        "interrupted: runs are kept in d; continue with `gcurriculum compare --dir d`; "
        "how far it got: `gcurriculum progress --records d`\n"
    )


def test_sigterm_exits_143_and_restores_the_previous_handler(
    capsys: pytest.CaptureFixture[str],
) -> None:
    before = signal.getsignal(signal.SIGTERM)
    with pytest.raises(typer.Exit) as stopped, interruptible("epochs are kept in r", "resume r"):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(5)  # the handler raises here, at once
    assert stopped.value.exit_code == 143
    assert capsys.readouterr().err == (
        "terminated: epochs are kept in r; continue with `gcurriculum resume r`\n"
    )
    assert signal.getsignal(signal.SIGTERM) is before
