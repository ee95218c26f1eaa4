"""``python -m blurnav eval|sweep --ray``: the same rows as ``blurnav eval``,
every trial exactly once when a worker, the second node or the driver is
killed, failed trials reported by id.

The cluster is a head and a second node of one CPU each on 127.0.0.1 in a
network namespace with only ``lo`` (ray_netns.py), started once for the
session; the drivers run in that namespace as child processes. CI
(BLURNAV_TESTS_REQUIRE=ray) fails instead of skipping when it cannot be
made. The test that kills the second node runs last in this file.
"""

from __future__ import annotations

import contextlib
import csv
import io
import json
import os
import re
import signal
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
import ray_netns
from conftest import _required, run_cli

import blurnav
from blurnav import _blurnav

# Short trials at a small resolution: these tests check the plumbing.
SMALL = "[trial]\ntime_limit_s = 6.0\n"
# Trunks that cannot be spaced this far apart at the dense level.
TOO_DENSE = SMALL + "[scene]\nmin_spacing_m = 2.8\n"
EVAL = ["--trials", "6", "--methods", "gt-depth,defocus", "--resolution", "96x72", "--threads", "1"]
SWEEP = ["--param", "aperture", "--values", "1.6,22", "--trials", "2", "--resolution", "96x72"]
SWEEP += ["--threads", "1"]
JOBS = 12  # EVAL's trials × methods
# EVAL at the default 640×480, for the node-loss test: its tasks must
# outlast the start of a worker on the second node. At 96×72 one node can
# fly all twelve before the other's worker is up, and then no task ever
# runs there to be killed.
EVAL_SLOW = [*EVAL[:4], "--resolution", "640x480", *EVAL[6:]]
# The longest any wait here may take before a test fails.
PATIENCE_S = 300


@pytest.fixture(scope="session")
def cluster() -> Iterator[ray_netns.Cluster]:
    why = ray_netns.usable()
    if why is not None:
        if _required("ray"):
            pytest.fail(f"BLURNAV_TESTS_REQUIRE names ray but {why}")
        pytest.skip(why)
    with ray_netns.Cluster(nodes=2, cpus=1, patience_s=PATIENCE_S) as c:
        yield c


@pytest.fixture(scope="module")
def configs(tmp_path_factory) -> dict[str, Path]:
    d = tmp_path_factory.mktemp("configs")
    (d / "small.toml").write_text(SMALL)
    (d / "dense.toml").write_text(TOO_DENSE)
    return {"small": d / "small.toml", "dense": d / "dense.toml"}


@pytest.fixture(scope="module")
def reference(cli, configs, tmp_path_factory) -> Path:
    """The local `blurnav eval` of EVAL: the files Ray must reproduce."""
    out = tmp_path_factory.mktemp("cli-eval")
    run_cli(cli, "eval", *EVAL, "--config", configs["small"], "--out", out, "--quiet")
    return out


@pytest.fixture(scope="module")
def reference_slow(cli, configs, tmp_path_factory) -> Path:
    """The local `blurnav eval` of EVAL_SLOW."""
    out = tmp_path_factory.mktemp("cli-eval-slow")
    run_cli(cli, "eval", *EVAL_SLOW, "--config", configs["small"], "--out", out, "--quiet")
    return out


def driver(
    cluster: ray_netns.Cluster, kind: str, args: list[str], out: Path, *extra: str
) -> list[str]:
    """The command line of a driver on `cluster`."""
    return [
        sys.executable,
        "-m",
        "blurnav",
        kind,
        "--ray",
        cluster.address,
        *args,
        "--out",
        os.fspath(out),
        *extra,
    ]


def finish(proc: subprocess.Popen[str], code: int = 0) -> str:
    """Wait for `proc` (bounded); its stderr. It must exit with `code`."""
    try:
        stdout, stderr = proc.communicate(timeout=PATIENCE_S)
    except subprocess.TimeoutExpired:
        proc.kill()
        stdout, stderr = proc.communicate()
        pytest.fail(f"the driver ran past {PATIENCE_S} s:\n{stderr}")
    assert proc.returncode == code, f"exit {proc.returncode}:\n{stdout}\n{stderr}"
    return stderr


def run_driver(cluster, kind, args, out, *extra, code=0) -> str:
    proc = cluster.popen(
        driver(cluster, kind, args, out, *extra), stdout=subprocess.PIPE, stderr=subprocess.PIPE
    )
    return finish(proc, code)


def reproducible(path: Path) -> list[dict[str, str]]:
    """A results.csv's rows, wall-clock columns left out."""
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    return [{k: r[k] for k in blurnav.REPRODUCIBLE_COLUMNS} for r in rows]


def summary_figures(out: Path) -> list[tuple]:
    """summary.json's reproducible figures, per method."""
    methods = json.loads((out / "summary.json").read_text())["methods"]
    keys = ("method", "density", "trials", "success_rate_pct", "pli_pct", "collisions", "timeouts")
    return [tuple(m[k] for k in keys) for m in methods]


def records(out: Path) -> list[dict]:
    """checkpoint.jsonl's records (the header line left out)."""
    lines = (out / "checkpoint.jsonl").read_text().splitlines()
    return [json.loads(line) for line in lines[1:]]


def assert_same_benchmark(out: Path, reference: Path) -> None:
    """`out` holds the files of `reference`, equal but for timings, and
    its checkpoint one record per trial × method."""
    assert sorted(p.name for p in out.iterdir()) == sorted(p.name for p in reference.iterdir())
    assert reproducible(out / "results.csv") == reproducible(reference / "results.csv")
    assert len(reproducible(out / "results.csv")) == JOBS
    assert summary_figures(out) == summary_figures(reference)
    for png in ("trajectories.png", "sr_by_density.png"):
        assert (out / png).read_bytes() == (reference / png).read_bytes(), png
    # The same checkpoint header: either can resume the other's run.
    header = [(d / "checkpoint.jsonl").read_text().splitlines()[0] for d in (out, reference)]
    assert header[0] == header[1]
    jobs = [(r["trial"]["index"], r["method"]) for r in records(out)]
    assert sorted(jobs) == sorted(set(jobs)) and len(jobs) == JOBS, jobs
    assert all("error" not in r for r in records(out))


# --- without a cluster -------------------------------------------------


def test_without_ray_the_command_says_how_to_install_it(tmp_path):
    # `ray` made unimportable, as in an install without the extra.
    script = (
        "import sys; sys.modules['ray'] = None\n"
        "from blurnav.__main__ import main\n"
        f"sys.exit(main(['eval', '--ray', 'local', '--out', {os.fspath(tmp_path)!r}]))\n"
    )
    proc = subprocess.run(
        [sys.executable, "-c", script], capture_output=True, text=True, timeout=60, check=False
    )
    assert proc.returncode == 2, proc.stderr
    assert "pip install 'blurnav[ray]'" in proc.stderr
    assert not (tmp_path / "checkpoint.jsonl").exists()


def cli_options(cli: Path, kind: str) -> list[tuple[str, str]]:
    """(option, value name) of every option `blurnav KIND --help` lists."""
    text = run_cli(cli, kind, "--help")
    found = re.findall(r"^\s+(?:-\w, )?(--[a-z][a-z-]*)(?: <([A-Za-z]+)>)?", text, re.M)
    return [(o, v) for o, v in found if o not in ("--help", "--version")]


@pytest.mark.parametrize("kind", ["eval", "sweep"])
def test_every_cli_option_is_accepted(cli, kind, tmp_path):
    config = tmp_path / "c.toml"
    config.write_text(SMALL)
    model = tmp_path / "m.onnx"
    model.write_bytes(b"")
    samples = {
        "--trials": "3",
        "--forests": "2",
        "--seed": "5",
        "--methods": "gt-depth,defocus",
        "--density": "sparse,medium",
        "--config": os.fspath(config),
        "--resolution": "96x72",
        "--onnx-model": os.fspath(model),
        "--threads": "2",
        "--param": "aperture",
        "--values": "1.6,22",
        "--method": "defocus",
        "--sensor": "ideal",
        "--materials": "photo",
    }
    options = cli_options(cli, kind)
    assert ("--out", "DIR") in options and ("--resume", "") in options
    # What every command line needs; each option is then tried on top.
    required = {"--out": os.fspath(tmp_path / "o")}
    if kind == "sweep":
        required.update({"--param": samples["--param"], "--values": samples["--values"]})
    for option, value in options:
        assert option in samples or option in required or not value, (
            f"no sample value for {option} <{value}>"
        )
        given = {**required, option: samples.get(option, required.get(option)) if value else None}
        argv = [x for o, v in given.items() for x in ([o] if v is None else [o, v])]
        try:
            parsed = _blurnav.parse_args(kind, argv)
        except ValueError as e:
            # Accepted by the parser, refused by the plan (an ONNX model in a
            # build without the onnx feature): not an unknown option.
            assert option == "--onnx-model", f"{option}: {e}"
            continue
        assert "exit" not in parsed, f"{option}: {parsed.get('message')}"
    # The driver's own help lists the CLI's options and its Ray options.
    from blurnav.distributed import _command

    proc = subprocess.run(
        [sys.executable, "-m", "blurnav", kind, "--help"],
        capture_output=True,
        text=True,
        timeout=60,
        check=True,
    )
    for option, _ in options:
        assert option in proc.stdout
    for option in ("--ray", "--trials-per-task", "--max-retries"):
        assert option in proc.stdout
    assert callable(_command(kind))


def test_tasks_keep_a_trials_methods_together():
    jobs = [{"trial": {"index": i}, "method": m} for i in range(5) for m in ("a", "b")]
    from blurnav.distributed import tasks_of

    groups = list(tasks_of("eval", jobs, 2))
    assert [len(g) for g in groups] == [4, 4, 2]
    assert [j for g in groups for j in g] == jobs


# --- on the cluster ----------------------------------------------------


def test_ray_rows_equal_the_local_cli(cluster, configs, reference, tmp_path):
    out = tmp_path / "ray"
    stderr = run_driver(
        cluster, "eval", [*EVAL, "--config", os.fspath(configs["small"])], out,
        "--trials-per-task", "1",
    )  # fmt: skip
    assert f"{JOBS}/{JOBS} trials × methods" in stderr
    assert_same_benchmark(out, reference)


def test_sweep_on_ray_equals_the_local_cli(cluster, cli, configs, tmp_path):
    local, out = tmp_path / "cli", tmp_path / "ray"
    args = [*SWEEP, "--config", os.fspath(configs["small"])]
    run_cli(cli, "sweep", *args, "--out", local, "--quiet")
    run_driver(cluster, "sweep", args, out, "--quiet")
    for name in ("sweep.csv", "sweep.json", "grid.png", "sr.png", "sharpness_ratio.png"):
        assert (out / name).read_bytes() == (local / name).read_bytes(), name
    assert len(records(out)) == 4


def test_a_killed_worker_is_retried_and_every_trial_appears_once(
    cluster, configs, reference, tmp_path
):
    out = tmp_path / "ray"
    proc = cluster.popen(
        driver(
            cluster, "eval", [*EVAL, "--config", os.fspath(configs["small"])], out,
            "--trials-per-task", "1", "--quiet",
        ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        worker = cluster.wait_pid("ray::_run_task")
        os.kill(worker, signal.SIGKILL)
    except BaseException:
        proc.kill()
        raise
    finish(proc)
    assert_same_benchmark(out, reference)


def test_a_killed_driver_resumed_gives_the_same_files(cluster, configs, reference, tmp_path):
    out = tmp_path / "ray"
    args = [*EVAL, "--config", os.fspath(configs["small"])]
    proc = cluster.popen(
        driver(cluster, "eval", args, out, "--trials-per-task", "1", "--quiet"),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    checkpoint = out / "checkpoint.jsonl"
    end = time.monotonic() + PATIENCE_S
    try:
        while not checkpoint.exists() or len(checkpoint.read_text().splitlines()) < 1 + 2:
            assert proc.poll() is None, f"the driver ended before the kill:\n{proc.stderr}"
            assert time.monotonic() < end, "no checkpoint records"
            time.sleep(0.02)
    finally:
        proc.kill()
        proc.communicate(timeout=60)
    assert not (out / "results.csv").exists(), "killed before the report"
    done = len(records(out))
    assert 2 <= done < JOBS, done
    run_driver(cluster, "eval", args, out, "--trials-per-task", "1", "--quiet", "--resume")
    # Only the missing trials flew.
    assert_same_benchmark(out, reference)


def test_failed_trials_on_ray_are_reported_by_id(cluster, configs, tmp_path):
    out = tmp_path / "ray"
    args = ["--trials", "2", "--density", "sparse,dense", "--methods", "defocus"]
    args += ["--resolution", "96x72", "--config", os.fspath(configs["dense"])]
    stderr = run_driver(cluster, "eval", args, out, "--quiet", code=1)
    assert "2 trial(s) failed with an error" in stderr
    assert "failed: trial 0 (dense), defocus: could not place" in stderr
    assert [
        r["density"] for r in csv.DictReader(io.StringIO((out / "results.csv").read_text()))
    ] == [
        "sparse",
        "sparse",
    ]
    assert "trial 1 (dense), defocus" in (out / "summary.md").read_text()


def test_the_second_node_killed_its_tasks_run_again(cluster, configs, reference_slow, tmp_path):
    # Last in this file: the cluster has one node after it.
    assert len(cluster.raylets) == 2
    node = cluster.raylets[1]
    out = tmp_path / "ray"
    proc = cluster.popen(
        driver(
            cluster, "eval", [*EVAL_SLOW, "--config", os.fspath(configs["small"])], out,
            "--trials-per-task", "1", "--quiet",
        ),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    )  # fmt: skip
    try:
        # Once a task runs on the second node, the node goes as a machine
        # would: its raylet, then the processes it started (a worker left
        # alone could still finish its task before it noticed).
        cluster.wait_pid("ray::_run_task", parent=node)
        children = cluster.pids("", parent=node)
        os.kill(node, signal.SIGKILL)
        cluster.raylets.remove(node)
        for pid in children:
            with contextlib.suppress(ProcessLookupError):
                os.kill(pid, signal.SIGKILL)
    except BaseException:
        proc.kill()
        raise
    finish(proc)
    assert_same_benchmark(out, reference_slow)
