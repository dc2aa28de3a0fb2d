"""`monocle run --record FILE.mcap`, read back by an independent reader (the `mcap` and
`mcap-ros2-support` packages): message counts per topic, poses and stamps equal to
trajectory.tum, the map's size equal to map.ply's; and the file rules of single-file outputs."""

import os
import subprocess

import pytest

from conftest import run_cli

# CI installs mcap and mcap-ros2-support: there a missing reader fails, elsewhere it skips.
if not os.environ.get("CI"):
    pytest.importorskip("mcap_ros2.decoder", reason="pip install mcap mcap-ros2-support")
from mcap.reader import make_reader  # noqa: E402
from mcap_ros2.decoder import DecoderFactory  # noqa: E402


def read_ros2_messages(path):
    """(topic, decoded message) of every message in the file, in log-time order."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, _, msg in reader.iter_decoded_messages(log_time_order=True):
            yield channel.topic, msg


def test_a_recording_holds_the_run(rendered, cli, tmp_path):
    rec, out = tmp_path / "run.mcap", tmp_path / "out"
    r = run_cli(cli, "run", rendered, "--out", out, "--record", rec)
    assert "record: 40 images" in r.stdout
    tum = [list(map(float, line.split())) for line in (out / "trajectory.tum").read_text().splitlines()
           if line and not line.startswith("#")]
    header = (out / "map.ply").read_bytes().split(b"end_header")[0].decode()
    vertices = int(next(l for l in header.splitlines() if l.startswith("element vertex")).split()[-1])
    counts, poses = {}, []
    for topic, msg in read_ros2_messages(rec):
        counts[topic] = counts.get(topic, 0) + 1
        if topic == "/monocle/pose":
            p, q, s = msg.pose.position, msg.pose.orientation, msg.header.stamp
            poses.append([s.sec + s.nanosec * 1e-9, p.x, p.y, p.z, q.x, q.y, q.z, q.w])
            assert msg.header.frame_id == "world"
        elif topic == "/tf":
            (t,) = msg.transforms
            assert (t.header.frame_id, t.child_frame_id) == ("world", "camera")
        elif topic == "/monocle/path":
            assert len(msg.poses) == 40
        elif topic == "/monocle/map":
            assert msg.width == vertices and len(msg.data) == 12 * vertices
            assert [f.name for f in msg.fields] == ["x", "y", "z"]
        elif topic == "/monocle/image/compressed":
            assert msg.format == "jpeg" and msg.data[:2] == b"\xff\xd8"
    assert counts == {"/monocle/image/compressed": 40, "/monocle/pose": 40, "/tf": 40,
                      "/monocle/path": 1, "/monocle/map": 1}
    assert len(poses) == len(tum) == 40
    for got, want in zip(sorted(poses), tum):
        assert got[0] == pytest.approx(want[0], abs=1e-9)
        assert got[1:] == want[1:]


def test_a_recording_never_replaces_an_input_or_a_foreign_file(rendered, cli, tmp_path):
    rec, out = tmp_path / "run.mcap", tmp_path / "out"
    run_cli(cli, "run", rendered, "--out", out, "--record", rec, "--frames", "0..20")
    run_cli(cli, "run", rendered, "--out", out, "--record", rec, "--frames", "0..20")  # ours: fine
    foreign = tmp_path / "notes.mcap"
    foreign.write_text("mine")
    r = subprocess.run([str(cli), "run", str(rendered), "--out", str(out), "--record", str(foreign)],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "--record" in r.stderr
    assert foreign.read_text() == "mine"
    k = rendered / "K.txt"
    before = k.read_bytes()
    r = subprocess.run([str(cli), "run", str(rendered), "--out", str(out), "--record", str(k), "--force"],
                       capture_output=True, text=True)
    assert r.returncode != 0 and "refusing to overwrite" in r.stderr
    assert k.read_bytes() == before
