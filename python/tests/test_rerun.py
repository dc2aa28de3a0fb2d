"""`monocle run --rerun FILE.rrd`, read back with Rerun's own Python package (`rerun-sdk`):
the entity paths, one camera pose per frame on the `frame` timeline, the final poses equal to
trajectory.tum, the map's size equal to map.ply's, and the file rules of single-file outputs.

The recording needs a monocle built with the `rerun` feature: $MONOCLE_RERUN_BIN names it
(CI builds it once and sets it); without it these tests skip."""

import os
import pathlib
import subprocess

import pytest

from conftest import run_cli

RERUN_BIN = os.environ.get("MONOCLE_RERUN_BIN")
if not RERUN_BIN:
    pytest.skip("MONOCLE_RERUN_BIN (a monocle built with --features rerun) is not set",
                allow_module_level=True)
from rerun.experimental import RrdReader  # noqa: E402


def chunks_by_entity(path):
    """Every chunk of the recording's first store, as record batches per entity path."""
    out = {}
    for chunk in RrdReader(str(path)).stream().to_chunks():
        out.setdefault(str(chunk.entity_path), []).append(chunk.to_record_batch())
    return out


def rows(batches, column):
    """(frame, value) of every row of `column` across `batches`, in frame order."""
    got = []
    for b in batches:
        if column not in b.schema.names:
            continue
        frames = b.column("frame").to_pylist() if "frame" in b.schema.names else [None] * b.num_rows
        for f, v in zip(frames, b.column(column).to_pylist()):
            if v is not None:
                got.append((f, v))
    return sorted(got, key=lambda fv: -1 if fv[0] is None else fv[0])


def test_a_recording_holds_the_run(rendered, tmp_path):
    rec, out = tmp_path / "run.rrd", tmp_path / "out"
    r = run_cli(pathlib.Path(RERUN_BIN), "run", rendered, "--out", out, "--rerun", rec)
    assert "rerun: " in r.stdout and "40 frames" in r.stdout
    # Readable as any file the user creates there: the mode 0666 less the umask, as trajectory.tum.
    assert rec.stat().st_mode & 0o777 == (out / "trajectory.tum").stat().st_mode & 0o777
    entities = chunks_by_entity(rec)
    for path in ["/world", "/world/camera", "/world/camera/image", "/world/camera/image/keypoints",
                 "/world/camera/image/candidates", "/world/trajectory", "/world/map", "/world/final",
                 "/world/ground_truth", "/events", "/timing/total_ms", "/timing/tracking_ms",
                 "/timing/ba_ms"]:
        assert path in entities, sorted(entities)
    # One pose and one JPEG per frame, on the frame timeline.
    poses = rows(entities["/world/camera"], "Transform3D:translation")
    assert [f for f, _ in poses] == list(range(40))
    blobs = rows(entities["/world/camera/image"], "EncodedImage:blob")
    assert len(blobs) == 40
    assert bytes(blobs[0][1][0])[:2] == b"\xff\xd8"
    pinhole = rows(entities["/world/camera/image"], "Pinhole:resolution")
    assert pinhole and pinhole[0][1][0] == [640.0, 480.0]
    # The final poses (after bundle adjustment) are trajectory.tum's, to f32's precision.
    tum = [list(map(float, line.split())) for line in (out / "trajectory.tum").read_text().splitlines()
           if line and not line.startswith("#")]
    final_t = rows(entities["/world/final"], "Transform3D:translation")
    final_q = rows(entities["/world/final"], "Transform3D:quaternion")
    assert [f for f, _ in final_t] == list(range(40)) == [f for f, _ in final_q]
    for (_, t), (_, q), want in zip(final_t, final_q, tum):
        assert t[0] == pytest.approx(want[1:4], rel=1e-6, abs=1e-6)
        assert q[0] == pytest.approx(want[4:8], rel=1e-6, abs=1e-6)
    # The last map logged is map.ply's.
    header = (out / "map.ply").read_bytes().split(b"end_header")[0].decode()
    vertices = int(next(l for l in header.splitlines() if l.startswith("element vertex")).split()[-1])
    maps = rows(entities["/world/map"], "Points3D:positions")
    assert len(maps[-1][1]) == vertices
    events = [t[0] for _, t in rows(entities["/events"], "TextLog:text")]
    assert events[0] == "map initialised" and any(e.startswith("keyframe") for e in events)


def test_a_recording_never_replaces_an_input_or_a_foreign_file(rendered, tmp_path):
    foreign = tmp_path / "notes.rrd"
    foreign.write_text("not monocle's")
    r = subprocess.run([RERUN_BIN, "run", str(rendered), "--out", str(tmp_path / "o"),
                        "--rerun", str(foreign)], capture_output=True, text=True)
    assert r.returncode != 0 and "--rerun" in r.stderr
    assert foreign.read_text() == "not monocle's"
    # Its own recording is replaced on a rerun.
    rec = tmp_path / "run.rrd"
    for _ in range(2):
        run_cli(pathlib.Path(RERUN_BIN), "run", rendered, "--out", tmp_path / "o2", "--rerun", rec)
    assert rec.read_bytes()[:4] == b"RRF2"
