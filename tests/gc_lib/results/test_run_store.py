"""The run directory commits epochs in order and prunes replay buffers resume cannot need."""

from __future__ import annotations

import pytest

from gc_lib.results.run_store import RunStore
from schemas.presets import build_config
from schemas.results import RunManifest
from tests.records import record as _record


def test_commit_in_order_and_prune_buffers(tmp_path) -> None:
    store = RunStore(tmp_path)
    config = build_config("lunar-lander", "smoke")
    store.write_manifest(RunManifest(config=config, mlflow_run_id="r", experiment_name="e"))
    for epoch in range(3):
        store.epoch_dir(epoch).mkdir(parents=True)
        (store.epoch_dir(epoch) / "policy.zip").write_bytes(b"p")
        (store.epoch_dir(epoch) / "policy.buffer.pkl").write_bytes(b"x")
        (store.epoch_dir(epoch) / "adversary.buffer.pkl").write_bytes(b"x")
    store.commit_epoch(_record(1))
    with pytest.raises(ValueError, match="cannot follow committed epoch 1"):
        store.commit_epoch(_record(3))
    manifest = store.commit_epoch(_record(2))
    assert [r.epoch for r in manifest.epochs] == [1, 2]
    assert store.read_manifest() == manifest
    buffers = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.glob("epochs/*/*.pkl"))
    assert buffers == [  # the newest two committed epochs keep theirs
        "epochs/0001/adversary.buffer.pkl",
        "epochs/0001/policy.buffer.pkl",
        "epochs/0002/adversary.buffer.pkl",
        "epochs/0002/policy.buffer.pkl",
    ]
    policies = sorted(str(p.relative_to(tmp_path)) for p in tmp_path.glob("epochs/*/*.zip"))
    assert policies == [f"epochs/000{e}/policy.zip" for e in range(3)]  # policies all kept


def test_a_run_directory_admits_one_process_at_a_time(tmp_path) -> None:
    import subprocess
    import sys

    from gc_lib.results.run_store import RunDirBusy

    store = RunStore(tmp_path / "run")
    script = (
        "import sys; from gc_lib.results.run_store import RunStore, RunDirBusy\n"
        f"try:\n    RunStore({str(store.root)!r}).lock().__enter__()\n"
        "except RunDirBusy as e:\n    print(e); sys.exit(3)\n"
    )
    with store.lock():
        other = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
        assert other.returncode == 3 and "in use by another training process" in other.stdout
        with pytest.raises(RunDirBusy):
            store.check_free()
    # released: another process takes it now
    again = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True)
    assert again.returncode == 0, again.stdout
