"""`monocle.batch`: a LocalCluster batch equals the CLI run for run, a killed batch resumes
without redoing finished jobs, a broken dataset is one failed row, and specs are validated."""

import json
import os
import signal
import subprocess
import sys
import time

import pytest

import monocle
from conftest import run_cli

import monocle.batch as batch

if os.environ.get("CI"):
    import distributed  # CI installs "./python[batch]": these tests must run there
else:
    distributed = pytest.importorskip("distributed", reason='pip install "./python[batch]"')

WINDOW_15 = "[tracking]\nwindow = 15\n"


@pytest.fixture(scope="module")
def sequences(cli, tmp_path_factory):
    """Two small rendered sequences: forward and sideways motion."""
    root = tmp_path_factory.mktemp("batch_sequences")
    out = []
    for motion in ("forward", "sideways"):
        seq = root / motion
        run_cli(cli, "render", "--frames", "30", "--motion", motion, "--width", "320",
                "--height", "240", seq)
        out.append(seq)
    return out


@pytest.fixture(scope="module")
def window_15(tmp_path_factory):
    path = tmp_path_factory.mktemp("batch_configs") / "window15.toml"
    path.write_text(WINDOW_15)
    return path


def test_a_local_cluster_batch_equals_the_cli_run_for_run(sequences, window_15, cli, tmp_path):
    out = tmp_path / "batch"
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    with distributed.Client(cluster) as client:
        results = batch.run(sequences, configs=["default", window_15], seeds=[0, 1],
                            scheduler=client, out=out, progress=False)
    cluster.close()
    assert (results.ran, results.skipped, results.failed) == (8, 0, 0)
    assert [r["status"] for r in results.rows] == ["ok"] * 8
    lines = (out / "results.csv").read_text().splitlines()
    assert len(lines) == 9 and lines[0].split(",") == batch.COLUMNS
    frame = results.frame()
    assert len(frame) == 8 and frame["ate_sim3_m"].notna().all()
    import pandas as pd

    assert len(pd.read_parquet(out / "results.parquet")) == 8
    summary = (out / "summary.html").read_text()
    assert summary.count("report.html") == 8 and "<svg" in summary
    for row in results.rows:
        assert row["version"] == monocle.__version__ and row["threads"] == 1
        assert row["frames"] == 30 and row["ms_median"] > 0
        config = ["--config", window_15] if row["config"] == "window15" else []
        cli_out = tmp_path / "cli" / row["key"]
        run_cli(cli, "run", row["dataset_path"], "--seed", row["seed"], "--out", cli_out, *config)
        job_dir = out / row["run_dir"]
        for name in ("trajectory.tum", "trajectory.kitti", "map.ply"):
            assert (job_dir / name).read_bytes() == (cli_out / name).read_bytes(), (row["key"], name)
        assert json.loads((job_dir / "eval.json").read_text())["ate"]["rmse"] == row["ate_sim3_m"]
    # The two configs differ, the two seeds are each their own job.
    assert len({r["config_hash"] for r in results.rows}) == 2
    assert len({r["key"] for r in results.rows}) == 8


def _spec(tmp_path, sequences, window_15):
    spec = tmp_path / "spec.toml"
    spec.write_text(
        "sequences = [%s]\nconfigs = [\"default\", %s]\nseeds = [0, 1]\n"
        % (", ".join(json.dumps(str(s)) for s in sequences), json.dumps(str(window_15))))
    return spec


def test_a_killed_batch_restarts_where_it_stopped(sequences, window_15, tmp_path):
    spec, out = _spec(tmp_path, sequences, window_15), tmp_path / "batch"
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    proc = subprocess.Popen(
        [sys.executable, "-m", "monocle.batch", str(spec), "--out", str(out), "--workers", "1",
         "--quiet"], env=env, start_new_session=True,
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    deadline = time.monotonic() + 300
    while time.monotonic() < deadline and proc.poll() is None:
        if len(list((out / "jobs").glob("*.json"))) >= 2:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the batch ended before it could be killed: " + proc.stderr.read().decode()
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait()
    done = {p.name: p.stat().st_mtime_ns for p in (out / "jobs").glob("*.json")}
    assert 2 <= len(done) < 8
    assert not (out / "results.csv").exists()
    results = batch.run_spec(batch.load_spec(spec), out, scheduler="processes", progress=False)
    assert results.skipped == len(done) and results.ran == 8 - len(done)
    assert results.failed == 0 and len(results.rows) == 8
    # The finished jobs were not run again: their rows are the files the first run wrote.
    for name, mtime in done.items():
        assert (out / "jobs" / name).stat().st_mtime_ns == mtime
    again = batch.run_spec(batch.load_spec(spec), out, scheduler="processes", progress=False)
    assert (again.ran, again.skipped) == (0, 8)
    assert again.rows == results.rows


def test_a_broken_dataset_is_one_failed_row(sequences, tmp_path):
    broken = tmp_path / "broken"
    (broken / "images").mkdir(parents=True)
    for f in (sequences[0] / "images").iterdir():
        (broken / "images" / f.name).write_bytes(f.read_bytes())
    (broken / "K.txt").write_text("1 0 0\nnot a number\n")
    results = batch.run([sequences[0], broken], scheduler="processes", n_workers=2,
                        out=tmp_path / "batch", progress=False)
    assert len(results.rows) == 2 and results.failed == 1
    good, bad = results.rows
    assert good["status"] == "ok" and good["ate_sim3_m"] is not None
    assert bad["status"] == "failed" and "K.txt" in bad["error"]
    assert bad["ate_sim3_m"] is None
    assert "failed" in (tmp_path / "batch" / "summary.html").read_text()
    assert len((tmp_path / "batch" / "results.csv").read_text().splitlines()) == 3


def test_specs_and_sweeps_are_checked_with_the_key_named(sequences, tmp_path):
    spec = tmp_path / "spec.toml"
    spec.write_text('sequences = ["%s"]\nseedz = [1]\n' % sequences[0])
    with pytest.raises(ValueError, match="spec.toml: unknown key `seedz`"):
        batch.load_spec(spec)
    spec.write_text('sequences = ["%s"]\n[sweep]\n"tracking.window" = [15, -3]\n' % sequences[0])
    with pytest.raises(ValueError, match="tracking.window"):
        batch.load_spec(spec)
    with pytest.raises(ValueError, match="matches nothing"):
        batch.run([str(tmp_path / "none*")], out=tmp_path / "o")
    spec.write_text('sequences = ["%s"]\nseeds = [0, 2]\n[sweep]\n"tracking.window" = [15, 21]\n'
                    '"ba.max_iterations" = [1, 2]\n' % sequences[0])
    loaded = batch.load_spec(spec)
    assert len(loaded.configs) == 4 and loaded.seeds == (0, 2)
    assert loaded.configs[0].name == "default tracking.window=15 ba.max_iterations=1"
    assert "window = 15" in loaded.configs[0].toml


def test_run_folder_writes_what_the_cli_writes(sequences, cli, tmp_path):
    lines = monocle.run_folder(sequences[1], tmp_path / "py", seed=3, threads=2)
    assert "ATE" in lines[0]
    run_cli(cli, "run", sequences[1], "--seed", "3", "--out", tmp_path / "cli")
    for name in ("trajectory.tum", "trajectory.kitti", "map.ply"):
        assert (tmp_path / "py" / name).read_bytes() == (tmp_path / "cli" / name).read_bytes()
    with pytest.raises(ValueError, match="preset"):
        monocle.run_folder(sequences[1], tmp_path / "x", preset="slow")
    with pytest.raises(ValueError, match="no such|No such|not found|does not exist"):
        monocle.run_folder(tmp_path / "missing", tmp_path / "y")


def test_run_folder_saves_a_map_and_starts_from_it(sequences, tmp_path):
    lines = monocle.run_folder(sequences[1], tmp_path / "a", save_map=tmp_path / "m.map")
    assert any(line.startswith("map: ") for line in lines)
    assert (tmp_path / "m.map").read_bytes().startswith(b"MONOCLEM")
    monocle.run_folder(sequences[1], tmp_path / "b", map=tmp_path / "m.map")
    lines = monocle.run_folder(
        sequences[1], tmp_path / "e", map=tmp_path / "m.map", save_map=tmp_path / "e.map", extend_map=True
    )
    assert any(" of --map, " in line for line in lines)
    with pytest.raises(ValueError, match="--extend-map needs --map"):
        monocle.run_folder(sequences[1], tmp_path / "f", save_map=tmp_path / "f.map", extend_map=True)
    (tmp_path / "junk.map").write_bytes(b"not a map at all")
    with pytest.raises(ValueError, match="junk.map: not a monocle map"):
        monocle.run_folder(sequences[1], tmp_path / "c", map=tmp_path / "junk.map")
