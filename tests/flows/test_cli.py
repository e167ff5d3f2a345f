"""The ``gcurriculum`` command: bad input is one line, exit code 2, nothing written; good input
evaluates and replays a trained run.

The commands run in this process (`tests.cli.invoke_cli`: typer's runner, the same app object
the console script calls); two bad inputs, a model URI that loads nothing and the evaluation
of a registered model run as real processes, where every line printed is seen."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from typer.testing import CliRunner

from flows.genetic_curriculum import genetic_curriculum
from gc_lib.results.run_store import RunStore
from gcurriculum import app
from schemas import Genome
from schemas.presets import build_config
from schemas.results import CurriculumRetest
from tests.cli import Invocation, invoke_cli, run_cli
from tests.fixtures import prepared_store
from tests.records import write_record


def _process(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    """A real ``gcurriculum`` process, for what only a process shows (every line it prints)."""
    return run_cli(*args, cwd=cwd, tracking=cwd / "mlflow.db", columns=120, timeout=300)


def _cli(*args: str, cwd: Path) -> Invocation:
    return invoke_cli(*args, cwd=cwd, tracking=cwd / "mlflow.db", columns=120)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        (["train", "--preset", "huge"], "preset: unknown preset 'huge'"),
        (["train", "--benchmark", "pong"], "benchmark: unknown benchmark 'pong'"),
        (["train", "--method", "magic"], "method: unknown method 'magic' (known: gc, base"),
        (["train", "--method", "rararl", "--set", "agent.backend=sbx"], "agent.backend: rararl"),
        (["train", "--set", "agent.backend=jax"], "agent.backend: Input should be 'sb3' or 'sbx'"),
        (["train", "--set", "init_from=/nonexistent/dir"], "init_from: no policy.zip in /nonex"),
        (["train", "--method", "poet", "--set", "init_from=x"], "init_from: poet cannot start"),
        (["train", "--set", "ga.mutation_prob=3"], "ga.mutation_prob: Input should be less"),
        (["train", "--set", "nonsense"], "--set expects KEY=VALUE"),
        (["train", "--set", "agent.net_arch=[0]"], "agent.net_arch.0: Input should be greater"),
        (["replay", "missing.json", "--checkpoint", "x.zip"], "genome_file: missing.json does"),
        (["replay", "bad.json", "--checkpoint", "x.zip"], "bad.json is not valid JSON"),
        (["replay", "nan.json", "--checkpoint", "x.zip"], "genes.1: a gene must be"),
        (["replay", "other.json", "--checkpoint", "x.zip"], "benchmark: unknown benchmark 'pong'"),
        (["replay", "ok.json"], "give exactly one of --model-uri and --checkpoint"),
        (["replay", "ok.json", "--checkpoint", "x.zip"], "checkpoint: x.zip does not exist"),
        (["evaluate", "--checkpoint", "x.zip", "--benchmark", "pong"], "benchmark: unknown"),
        (["resume", "nowhere"], "run_dir: no manifest.json in nowhere"),
        (["train", "--set", "adversary.steps_ratio=Infinity"], "adversary.steps_ratio: Input"),
        (["compare", "--spec", "none.toml"], "spec: none.toml does not exist"),
        (["compare", "--spec", "bad.json"], "spec: bad.json is not valid TOML"),
        (["compare", "--spec", "spec.toml"], "gc-x: ga.random_share: Input should be less than 1"),
        (["compare", "--spec", "spec.toml", "--seeds", "0"], "seeds: Input should be greater"),
        (["compare", "--methods", "gc,gc"], "row labels must be distinct"),
        (["compare", "--seeds", "2", "--only-seeds", "1,3"], "only_seeds: seed 3 is not in the"),
        (["compare", "--only-seeds", "one"], "only_seeds: 'one' is not a comma-separated list"),
        (["compare", "--only-seeds", ","], "only_seeds: no seed given"),
        (["report", "broken", "--out", "rep"], "broken/manifest.json: not valid JSON (EOF"),
        (["failures", "broken"], "run_dirs: broken/manifest.json: not valid JSON (EOF"),
        (["progress", "--spec", "spec.toml", "--records", "nowhere"], "records: nowhere is not"),
        (["progress", "--records", "adir"], "records: no run record (manifest.json) in adir"),
        (["progress", "--spec", "none.toml", "--records", "adir"], "spec: none.toml does not"),
        (["progress", "--spec", "spec.toml", "--records", "adir"], "gc-x: ga.random_share: In"),
        (["report", "--spec", "spec.toml", "--records", "nowhere"], "records: nowhere is not"),
        (["failures", "adir"], "run_dirs: no manifest.json in adir"),
        (["retest", "broken"], "run_dirs: broken/manifest.json: not valid JSON (EOF"),
        (["evaluate", "--checkpoint", "broken"], "checkpoint: broken/manifest.json: not valid"),
        (["resume", "broken"], "broken/manifest.json: not valid JSON"),
        (["replay", "adir", "--checkpoint", "x.zip"], "genome_file: adir cannot be read"),
        (["train", "--set", "benchmark=walker"], "benchmark: set by its own option"),
        (["train", "--env-id", "CartPole-v1"], "env_id: CartPole-v1 has a Discrete action space"),
        (["train", "--env-id", "NoSuch-v0"], "env_id: cannot make 'NoSuch-v0'"),
        (
            ["train", "--env-id", "no_such_pkg.envs:Windy-v0"],
            "env_id: cannot import 'no_such_pkg.envs' for 'no_such_pkg.envs:Windy-v0' (No module",
        ),
        (["train", "--env-id", "Pendulum-v1", "--failure", "below=3"], "failure: unknown part"),
        (
            ["train", "--env-id", "Pendulum-v1", "--failure", "return_below"],
            "failure: return_below needs a value",
        ),
        (["train", "--failure", "terminated"], "failure: only with --env-id"),
        (["train", "--env-id", "Pendulum-v1", "--method", "spdl"], "method: spdl needs a fixed"),
        (["train", "--env-id", "Pendulum-v1", "--preset", "paper"], "preset: unknown preset"),
        # strict numbers, ordered ranges, bounds that allocate
        (["train", "--set", "epochs=true"], "epochs: expected a number, got the boolean true"),
        (["train", "--set", 'agent.batch_size="64"'], "agent.batch_size: expected a number, got"),
        (
            ["train", "--set", "ga.min_iterations=50", "--set", "ga.max_iterations=3"],
            "ga.min_iterations: 50 is more than max_iterations (3)",
        ),
        (
            ["train", "--set", "baselines.poet_reward_range=[300, 100]"],
            "baselines.poet_reward_range: the lower bound 300 must be below the upper 100",
        ),
        (["train", "--set", "agent.buffer_size=1e12"], "agent.buffer_size: 1000000000000 trans"),
        (["train", "--set", "test_set_size=1e9"], "test_set_size: Input should be less than or"),
        (["train", "--set", "agent.colour=red"], "agent.colour: unknown field (known: algorithm,"),
        # output paths checked before any work
        (["train", "--run-dir", "afile"], "run_dir: afile is a file, not a folder"),
        (["train", "--run-dir", "afile/run"], "run_dir: afile/run lies under the file afile"),
        (
            ["replay", "ok.json", "--checkpoint", "x.zip", "--record", "nowhere/r.json"],
            "record: the folder nowhere does not exist",
        ),
        (["report", "--spec", "spec2.toml", "--records", "adir", "--out", "afile"], "out: afile"),
        # spec files: a folder, a binary file, a value of the wrong type
        (["compare", "--spec", "adir"], "spec: adir is a folder, not a TOML file"),
        (["compare", "--spec", "binary.toml"], "spec: binary.toml is not a text file"),
        (["compare", "--spec", "seeds.toml"], "seeds: expected a number, got the text '3'"),
        (["compare", "--spec", "overrides.toml"], "overrides: expected a table of dotted keys"),
        # schedules, archive listings and failure rules
        (["serve", "--timezone", "Mars/Olympus"], "timezone: unknown time zone 'Mars/Olympus'"),
        (["archive", "show", "--last", "-1"], "last: -1 entries; give 0 or more"),
        (["train", "--env-id", "Pendulum-v1", "--failure", ","], "failure: ',' names no rule"),
        (
            ["train", "--env-id", "Pendulum-v1", "--failure", "function=os:getcwd"],
            "env.failure.function: os:getcwd cannot be called as a failure predicate",
        ),
        (["replay", "empty.json", "--checkpoint", "x.zip"], "empty.json is a curriculum of no"),
        # what a user typed is printed as text, never read as markup
        (["train", "--preset", "[b]smoke[/b]"], "preset: unknown preset '[b]smoke[/b]'"),
        (["train", "--set", "label=A B"], "label: String should match pattern '^[a-z0-9][a-z0-9._"),
    ],
)
def test_bad_input_is_one_line_exit_2_and_writes_nothing(
    tmp_path, monkeypatch, args, message
) -> None:
    (tmp_path / "bad.json").write_text("{ not json")
    (tmp_path / "nan.json").write_text(
        '{"benchmark": "lunar-lander", "seed": 1, "genes": [0.5, NaN]}'
    )
    (tmp_path / "other.json").write_text('{"benchmark": "pong", "seed": 1, "genes": []}')
    Genome(benchmark="lunar-lander", seed=1).save(tmp_path / "ok.json")
    (tmp_path / "broken").mkdir()
    (tmp_path / "broken" / "manifest.json").write_text('{"config": {"benchmark": "lunar')
    (tmp_path / "adir").mkdir()
    (tmp_path / "afile").write_text("x")
    (tmp_path / "binary.toml").write_bytes(bytes(range(128, 256)))
    (tmp_path / "seeds.toml").write_text('benchmark = "lunar-lander"\nseeds = "3"\n')
    (tmp_path / "overrides.toml").write_text('benchmark = "lunar-lander"\noverrides = "x"\n')
    (tmp_path / "spec2.toml").write_text('benchmark = "lunar-lander"\nmethods = ["gc"]\n')
    (tmp_path / "empty.json").write_text(
        '{"benchmark": "lunar-lander", "epoch": 1, "method": "gc", "genomes": []}'
    )
    (tmp_path / "spec.toml").write_text(
        'preset = "smoke"\nmethods = ["base"]\n[[variants]]\nlabel = "gc-x"\nmethod = "gc"\n'
        'overrides = { "ga.random_share" = 1.0 }\n'
    )
    before = set(tmp_path.iterdir())
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("MLFLOW_TRACKING_URI", f"sqlite:///{tmp_path / 'mlflow.db'}")
    monkeypatch.setenv("COLUMNS", "200")
    result = CliRunner().invoke(app, args)
    assert result.exit_code == 2, result.output
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1, result.stderr
    assert lines[0].startswith("error: ") and message in lines[0]
    assert set(tmp_path.iterdir()) == before  # no mlflow.db, no runs/, nothing


def test_bad_input_from_the_installed_command_is_one_line(tmp_path) -> None:
    """The same in a real process of the console entry point: exit code 2, one line (one
    input: the messages are the in-process test's; a process costs 10-15 s of imports)."""
    args, message = ["train", "--set", "init_from=/nonexistent/dir"], "init_from: no policy.zip"
    result = _process(*args, cwd=tmp_path)
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert lines == [lines[0]] and lines[0].startswith("error: ") and message in lines[0]
    assert list(tmp_path.iterdir()) == []


def test_retest_tabulates_the_ga_runs_and_leaves_the_others_out(tmp_path) -> None:
    gc, base = (
        write_record(tmp_path, build_config("lunar-lander", "smoke", method=m, seed=0), 3)
        for m in ("gc", "base")
    )
    failed = {1: range(10), 2: [*range(5), *range(10, 25)], 3: range(10, 40)}  # 10 e of 100
    for root in (gc, base):
        for epoch, indices in failed.items():
            RunStore(root).write_test_failures(epoch, list(indices))
    manifest = RunStore(gc).read_manifest()
    for record in manifest.epochs:
        record.ga.curriculum_size = 4
    RunStore(gc).write_manifest(manifest)
    for epoch in (1, 2, 3):  # retested before: the record holds what the replays found
        RunStore(gc).write_curriculum_retest(
            CurriculumRetest(
                epoch=epoch,
                scenarios=4,
                order=[0, 1, 2, 3],
                played=2,
                failed_before=[0, 1, 2, 3],
                failed_after=[1, 3],
            )
        )
    runner = CliRunner()
    result = runner.invoke(app, ["retest", str(gc), str(base), "--from-epoch", "2"])
    assert result.exit_code == 0, result.output
    assert result.stdout.startswith("Epochs 2 on.\n")
    # epochs 2 and 3; no floor (no scenario fails at all 3 epochs); of the test failures of
    # epochs 1 and 2, 5 of 10 and 15 of 20 are failed again at the next epoch
    assert "| gc | 2 | 8 | 100.0 % (8 / 8) | 50.0 % (2 / 4) | 50.0 % (2 / 4) |" in result.stdout
    assert "| 66.7 % (20 / 30) | 50 % (50-50) |" in result.stdout
    assert f"left out: {base} (a base run: no GA curricula)" in result.stderr
    only_base = runner.invoke(app, ["retest", str(base)])
    assert only_base.exit_code == 2
    assert "run_dirs: none is a run of gc or its variants" in only_base.stderr
    late = runner.invoke(app, ["failures", str(gc), "--from-epoch", "4"])
    assert late.exit_code == 2
    assert "from_epoch: none of the runs has an epoch from 4 on" in late.stderr
    short = write_record(tmp_path, build_config("lunar-lander", "smoke", seed=1), 1)
    RunStore(short).write_test_failures(1, list(range(10)))
    both = runner.invoke(app, ["failures", str(gc), str(short), "--from-epoch", "2"])
    assert both.exit_code == 0, both.output
    assert f"left out: {short} (no epoch from 2 on)" in both.stderr
    assert "1 runs, 2 policies (run × epoch)" in both.stdout  # gc's epochs 2 and 3


def test_bad_model_uri_is_reported_in_one_line_and_writes_nothing(tmp_path) -> None:
    result = _process("evaluate", "--model-uri", "models:/no-such-model/1", cwd=tmp_path)
    assert result.returncode == 2
    assert result.stderr.startswith("error: model_uri: cannot load 'models:/no-such-model/1'")
    assert len(result.stderr.strip().splitlines()) == 1
    assert list(tmp_path.iterdir()) == []  # no mlflow.db made on the way
    (tmp_path / "mlflow.db").write_bytes(b"")  # a store that exists but holds no such model
    again = _cli("evaluate", "--model-uri", "models:/no-such-model/1", cwd=tmp_path)
    assert again.returncode == 2 and "cannot load 'models:/no-such-model/1'" in again.stderr


@pytest.fixture(scope="module")
def trained_run(tmp_path_factory):
    root = tmp_path_factory.mktemp("trained")
    os.environ["MLFLOW_TRACKING_URI"] = f"sqlite:///{prepared_store(root / 'mlflow.db', root)}"
    cwd = os.getcwd()
    os.chdir(root)
    try:
        config = build_config("lunar-lander", "smoke", overrides={"epochs": 1})
        summary = genetic_curriculum(config, str(root / "run"))
    finally:
        os.chdir(cwd)
        del os.environ["MLFLOW_TRACKING_URI"]
    return root, summary


def test_evaluate_a_registered_model_and_a_checkpoint_agree(trained_run) -> None:
    root, summary = trained_run
    # the smoke run's step budget (120) is read from the run dir; give the model URI the same
    by_model = _process(  # a real process: loading a registered model prints nothing else
        "evaluate",
        "--model-uri",
        summary.model_uri,
        "--episodes",
        "8",
        "--max-episode-steps",
        "120",
        "--json",
        cwd=root,
    )
    by_run = _cli("evaluate", "--checkpoint", "run", "--episodes", "8", "--json", cwd=root)
    assert by_model.returncode == 0, by_model.stderr
    assert by_run.returncode == 0, by_run.stderr
    model_result, run_result = json.loads(by_model.stdout), json.loads(by_run.stdout)
    assert model_result == run_result  # the registered model is the run's selected policy
    # ... and both are the run's own evaluation of that epoch on its 8 test scenarios
    selected = next(e for e in summary.epochs if e.epoch == summary.selected_epoch)
    assert run_result == selected.evaluation.model_dump()
    assert by_model.stderr == ""


def test_replay_a_curriculum_genome_records_and_renders(trained_run) -> None:
    root, _ = trained_run
    curriculum = root / "run" / "epochs" / "0001" / "curriculum.json"
    result = _cli(
        "replay",
        str(curriculum),
        "--index",
        "0",
        "--checkpoint",
        "run",
        "--record",
        "realised.json",
        "--render",
        "episode.gif",
        cwd=root,
    )
    assert result.returncode == 0, result.stderr
    assert "outcome" in result.stdout and "genes used" in result.stdout
    recorded = Genome.load(root / "realised.json")
    original = json.loads(curriculum.read_text())["genomes"][0]
    assert recorded.seed == original["seed"] and len(recorded.genes) == 17
    assert (root / "episode.gif").stat().st_size > 1000
    again = _cli("replay", "realised.json", "--checkpoint", "run", cwd=root)
    outcome = [line for line in result.stdout.splitlines() if "outcome" in line]
    assert outcome == [line for line in again.stdout.splitlines() if "outcome" in line]
    curriculum_without_index = _cli("replay", str(curriculum), "--checkpoint", "run", cwd=root)
    assert curriculum_without_index.returncode == 2
    size = len(json.loads(curriculum.read_text())["genomes"])
    assert f"pick one with --index 0..{size - 1}" in curriculum_without_index.stderr


def test_a_policy_of_another_benchmark_is_refused(trained_run) -> None:
    root, _ = trained_run
    Genome(benchmark="bipedal-walker-system", seed=1).save(root / "walker.json")
    result = _cli("replay", "walker.json", "--checkpoint", "run", cwd=root)
    assert result.returncode == 2
    assert result.stderr.strip() == (
        "error: checkpoint: this policy does not fit bipedal-walker-system (observations of "
        "shape (24,), actions of shape (4,))"
    )
    evaluated = _cli("evaluate", "--checkpoint", "run", "--benchmark", "hopper", cwd=root)
    assert evaluated.returncode == 2 and "does not fit hopper" in evaluated.stderr


def test_render_without_an_opengl_backend_is_one_line(tmp_path) -> None:
    from stable_baselines3.common.vec_env import DummyVecEnv

    from gc_lib.benchmarks import make_env
    from gc_lib.rl.agents import make_agent, save_checkpoint

    config = build_config("hopper", "smoke")
    model = make_agent(config.agent, DummyVecEnv([lambda: make_env("hopper")]), seed=0)
    save_checkpoint(model, tmp_path, with_buffer=False)
    Genome(benchmark="hopper", seed=2).save(tmp_path / "hop.json")
    env = {**os.environ, "MUJOCO_GL": "disable"}  # mujoco without any OpenGL backend
    result = subprocess.run(
        [
            sys.executable,
            "-m",
            "gcurriculum",
            "replay",
            "hop.json",
            "--checkpoint",
            "policy.zip",
            "--render",
            "hop.gif",
        ],
        cwd=tmp_path,
        env=env,
        capture_output=True,
        text=True,
        timeout=300,
    )
    assert result.returncode == 2, result.stderr
    lines = [line for line in result.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: render: cannot render hopper here")
    assert not (tmp_path / "hop.gif").exists()


def test_mark_failed_never_hides_the_original_error(monkeypatch, caplog) -> None:
    """With MLflow unreachable, closing the run raises nothing and only logs a warning."""
    import logging

    from schemas.results import RunHandle
    from tasks.finish import mark_failed

    monkeypatch.setenv("MLFLOW_TRACKING_URI", "http://127.0.0.1:9")
    monkeypatch.setenv("MLFLOW_HTTP_REQUEST_MAX_RETRIES", "0")
    monkeypatch.setenv("MLFLOW_HTTP_REQUEST_TIMEOUT", "2")
    with caplog.at_level(logging.WARNING, logger="tasks.finish"):
        mark_failed(RunHandle(run_dir="x", mlflow_run_id="0" * 32, next_epoch=1), "KILLED")
    warnings = [r for r in caplog.records if r.name == "tasks.finish"]
    assert len(warnings) == 1 and warnings[0].levelno == logging.WARNING
    assert warnings[0].getMessage().startswith(f"could not mark MLflow run {'0' * 32} KILLED: ")


def test_benchmark_is_read_from_a_registered_model_name() -> None:
    from schemas.naming import benchmark_of_model, registered_model_name

    for benchmark in ("walker", "bipedal-walker-system", "bipedal-walker-hardcore"):
        for method in ("gc", "rarl", "gc-no-mutation"):
            name = registered_model_name(benchmark, method)
            assert benchmark_of_model(f"models:/{name}/3") == benchmark
            assert benchmark_of_model(f"models:/{name}@champion") == benchmark
    assert benchmark_of_model("models:/someone-elses-model/1") is None
    assert benchmark_of_model("models:/walker-gc/1") is None


def test_report_of_a_spec_names_what_its_tables_leave_out(tmp_path: Path) -> None:
    """``report --spec`` refuses gaps; ``--partial`` tabulates what there is and says what is
    left out; ``--unfinished`` takes unfinished runs in with the epochs they have."""
    import tomllib

    from experiments.design import comparison_spec, run_configs
    from tests.records import write_record

    spec = 'benchmark = "lunar-lander"\npreset = "smoke"\nseeds = 2\nmethods = ["gc", "base"]\n'
    (tmp_path / "spec.toml").write_text(spec)
    configs = run_configs(comparison_spec(tomllib.loads(spec)))
    assert [(c.name, c.seed) for c in configs] == [("gc", 0), ("base", 0), ("gc", 1), ("base", 1)]
    records = tmp_path / "records"
    write_record(records, configs[0])
    write_record(records, configs[1], 1)
    write_record(records, configs[2])
    args = ["report", "--spec", str(tmp_path / "spec.toml"), "--records", str(records)]

    def report(*extra: str) -> tuple[int, str, str]:
        out = tmp_path / "-".join(["out", *extra])
        result = CliRunner().invoke(app, [*args, "--out", str(out), *extra])
        text = (out / "results.md").read_text() if out.exists() else ""
        return result.exit_code, result.output, text

    code, output, text = report()
    assert code == 2 and not text
    assert "records: 2 run(s) of the spec missing: base seed 1 (no record), base seed 0 (not " in (
        " ".join(output.split())
    )
    code, output, text = report("--partial")
    assert code == 0, output
    left_out = "Left out: base seed 1 (no record), base seed 0 (not finished).\n"
    assert f"**Partial tables.** {left_out}" in text
    assert "| gc | 2 |" in text and "| base |" not in text
    code, output, text = report("--partial", "--unfinished", "--keep", str(tmp_path / "kept"))
    assert code == 0, output
    assert "tabulated with the epochs they have: base seed 0 (1 of 2 epochs)." in text
    assert "Left out: base seed 1 (no record).\n" in text
    assert "| base | 1 | 0.00 ± 0.00 | 10.00 ± 0.00 | 10.0 |" in text  # epoch 1 at 0.1
    # over seeds, the finished runs only: base has none, so there is no seed-level table
    assert "## Differences over seeds" not in text
    assert sorted(p.name for p in (tmp_path / "kept").iterdir()) == [
        "base-seed0",
        "gc-seed0",
        "gc-seed1",
    ]
    # gc seed 1 restarted from scratch (its directory lost): the kept, finished record stays
    shutil.rmtree(records / "gc-seed1")
    write_record(records, configs[2], 1)
    code, output, text = report("--partial", "--unfinished", "--keep", str(tmp_path / "kept"))
    assert code == 0, output
    assert (
        f"--keep: gc-seed1 (kept: 2 epochs, {records / 'gc-seed1'}: 1) left as it was: its run "
        "is behind it"
    ) in " ".join(output.split())
    kept = RunStore(tmp_path / "kept" / "gc-seed1").read_manifest()
    assert len(kept.epochs) == 2 and kept.final_test is not None


def test_report_tabulates_existing_runs(trained_run) -> None:
    root, summary = trained_run
    result = _cli("report", "run", "--out", "report", cwd=root)
    assert result.returncode == 0, result.stderr
    text = (root / "report" / "results.md").read_text()
    final = summary.final
    assert f"| gc | 1 | {final.mean_reward:.2f} ± {final.reward_stderr:.2f} |" in text
    for figure in ("curves.png", "tsne.png"):
        assert (root / "report" / figure).stat().st_size > 1000
    # a run record (its manifest alone, as docs/results keeps one) gives the same table
    (root / "record").mkdir(exist_ok=True)
    shutil.copy(root / "run" / "manifest.json", root / "record" / "manifest.json")
    record = _cli("report", "record", "--out", "report-record", cwd=root)
    assert record.returncode == 0, record.stderr
    table = text.split("## Ablation")[0]
    assert (root / "report-record" / "results.md").read_text().split("## Ablation")[0] == table
    assert not (root / "report-record" / "tsne.png").exists()
    missing = _cli("report", "nowhere", "--out", "report2", cwd=root)
    assert missing.returncode == 2 and "no manifest.json in nowhere" in missing.stderr
    assert not (root / "report2").exists()

    twice = _cli("report", "run", "run", "--out", "report3", cwd=root)
    assert twice.returncode == 2
    assert "two runs of gc with seed 0; name them apart with --labels" in twice.stderr
    short = _cli("report", "run", "run", "--labels", "a", "--out", "report3", cwd=root)
    assert short.returncode == 2 and "labels: 1 label(s) for 2 run directories" in short.stderr
    assert not (root / "report3").exists()
    named = _cli("report", "run", "run", "--labels", "gc,gc-again", "--out", "report3", cwd=root)
    assert named.returncode == 0, named.stderr
    text = (root / "report3" / "results.md").read_text()
    row = f"1 | {final.mean_reward:.2f} ± {final.reward_stderr:.2f} |"
    assert f"| gc | {row}" in text and f"| gc-again | {row}" in text
    # listed runs: every row against the first over seeds (one run each, the same one)
    assert "| gc-again − gc | final | 1 / 1 |" in text and "| +0.00 — | — | 1 | 1.00 |" in text


def test_an_environment_that_cannot_fail_is_warned_about_before_any_work(
    tmp_path, monkeypatch
) -> None:
    """Pendulum without --failure: the warning names the --failure forms, before the first
    refusal (here, a replay buffer too large) and before anything is written."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("COLUMNS", "400")
    args = ["train", "--env-id", "Pendulum-v1", "--preset", "smoke"]
    result = CliRunner().invoke(app, [*args, "--set", "agent.buffer_size=1e12"])
    assert result.exit_code == 2
    warning, error = [line for line in result.stderr.splitlines() if line.strip()]
    assert warning.startswith("warning: Pendulum-v1 ended 4 of 4 random-action episodes at")
    assert (
        "--failure return_below=R" in warning and "--failure terminated,timeout=failure" in warning
    )
    assert error.startswith("error: agent.buffer_size:")
    assert list(tmp_path.iterdir()) == []
    quiet = CliRunner().invoke(
        app, [*args, "--failure", "return_below=-400", "--set", "agent.buffer_size=1e12"]
    )
    lines = [line for line in quiet.stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: agent.buffer_size:")
