"""The locks of shared MLflow state: one key per tracking store however its URI is spelled,
and a lock folder that must be this user's alone. (Two processes racing on the stack's
Prefect-held lock: tests/stack/test_stack.py.)"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import pytest

from tasks.locks import LockError, lock_folder, store_key


def test_every_spelling_of_one_store_is_one_key(tmp_path: Path, monkeypatch) -> None:
    """Four spellings of one server gave four file-lock keys before; one now."""
    spellings = [
        "http://localhost:5000",
        "http://127.0.0.1:5000/",
        "HTTP://127.0.0.1:5000",
        "http://localhost:5000/",
    ]
    assert {store_key(uri) for uri in spellings} == {"http://127.0.0.1:5000"}
    assert store_key("http://127.0.0.1") == "http://127.0.0.1:80"
    assert store_key("https://127.0.0.1") != store_key("http://127.0.0.1")
    assert store_key("http://127.0.0.1:5001") != store_key("http://127.0.0.1:5000")
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    monkeypatch.chdir(tmp_path / "real")
    database = tmp_path / "real" / "mlflow.db"
    same = {
        store_key("sqlite:///mlflow.db"),
        store_key(f"sqlite:///{database}"),
        store_key(f"sqlite:///{tmp_path / 'link' / 'mlflow.db'}"),
    }
    assert same == {f"sqlite:{database.resolve()}"}
    assert store_key("mlruns") == store_key(f"file://{tmp_path / 'real' / 'mlruns'}")


def test_a_lock_folder_others_may_use_is_refused(tmp_path: Path, monkeypatch) -> None:
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))
    folder = lock_folder()
    assert folder == tmp_path / f"gcurriculum-locks-{os.getuid()}"
    assert folder.stat().st_mode & 0o777 == 0o700
    folder.chmod(0o777)  # as a folder another user planted, or a umask, would leave it
    with pytest.raises(LockError, match=r"is mode 777: others may use it; chmod 700 it"):
        lock_folder()
    folder.chmod(0o700)
    assert lock_folder() == folder
    folder.rmdir()
    folder.symlink_to(tmp_path)  # a link planted at its name
    with pytest.raises(LockError, match="is not a folder; remove it"):
        lock_folder()
