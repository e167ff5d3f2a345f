"""The README's picture of MLflow's chart view: two smoke runs (gc and base, 3 epochs) in a
fresh store, an MLflow server over it, and headless Chromium's screenshot of the experiment's
chart view, written to docs/results/mlflow-ui-charts.png.

    apt-get install chromium                 # Debian's; the script runs it headless
    python docs/screenshot_mlflow_ui.py [--out docs/results/mlflow-ui-charts.png]

It shows what `schemas/metrics.py` arranges: the sections in alphabetical order of the metric
groups, so the chart view opens with the final test (failure rate, reward) and then the
per-epoch failure rate and reward (``robustness/``).
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from gc_lib.system.ports import free_port

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, default=ROOT / "docs/results/mlflow-ui-charts.png")
    args = parser.parse_args()
    chromium = shutil.which("chromium") or shutil.which("chromium-browser")
    if chromium is None:
        sys.exit("no chromium on PATH (Debian: apt-get install chromium)")
    with tempfile.TemporaryDirectory() as tmp:
        store = f"sqlite:///{tmp}/mlflow.db"
        env = {**os.environ, "MLFLOW_TRACKING_URI": store, "PYTHONPATH": str(ROOT)}
        for method in ("gc", "base"):
            subprocess.run(
                [sys.executable, "-m", "gcurriculum", "train", "--preset", "smoke", "--method",
                 method, "--set", "epochs=3", "--no-register"],
                cwd=tmp, env=env, check=True, capture_output=True,
            )  # fmt: skip
        port = free_port()
        server = subprocess.Popen(
            [str(Path(sys.executable).with_name("mlflow")), "server", "--backend-store-uri",
             store, "--host", "127.0.0.1", "--port", str(port)],
            cwd=tmp, env={**env, "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"},
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True,
        )  # fmt: skip
        try:
            time.sleep(20)
            from mlflow import MlflowClient

            experiment = MlflowClient(f"http://127.0.0.1:{port}").get_experiment_by_name(
                "gcurriculum-lunar-lander"
            )
            url = (
                f"http://127.0.0.1:{port}/#/experiments/{experiment.experiment_id}/runs"
                "?compareRunsMode=CHART&workflowType=machine_learning"
            )
            args.out.parent.mkdir(parents=True, exist_ok=True)
            subprocess.run(
                [chromium, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                 "--no-first-run", "--disable-background-networking",
                 "--disable-component-update", "--disable-sync", f"--user-data-dir={tmp}/chrome",
                 "--window-size=1500,1400", "--virtual-time-budget=25000",
                 f"--screenshot={args.out}", url],
                check=True, capture_output=True, timeout=180,
            )  # fmt: skip
        finally:
            os.killpg(server.pid, 15)
            server.wait(timeout=60)
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
