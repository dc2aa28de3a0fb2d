"""The Python API: cameras, configs, datasets, the pipeline and evaluation, and their errors."""

import json
import threading

import numpy as np
import pytest

import monocle
from conftest import REPO, run_cli

FIXTURES = REPO / "crates" / "io" / "tests" / "fixtures" / "calibration"


def test_camera_models_project_and_unproject():
    cams = [
        monocle.Camera.pinhole(640, 480, 500.0, 500.0, 319.5, 239.5),
        monocle.Camera.radial_tangential(640, 480, 500.0, 500.0, 319.5, 239.5, -0.2, 0.05, 1e-4, -1e-4),
        monocle.Camera.kannala_brandt(640, 480, 300.0, 300.0, 319.5, 239.5, 0.01, -0.002, 0.0, 0.0),
        monocle.Camera.vamr_radial(640, 480, 500.0, 500.0, 319.5, 239.5, -1e-7, 1e-13),
        monocle.Camera.fov(640, 480, 500.0, 500.0, 319.5, 239.5, 0.9),
    ]
    pts = np.array([[0.1, -0.2, 2.0], [0.0, 0.0, 1.0], [-0.3, 0.2, 3.0]])
    for cam in cams:
        px = cam.project(pts)
        assert px.shape == (3, 2)
        bearings = cam.unproject(px)
        expected = pts / np.linalg.norm(pts, axis=1, keepdims=True)
        np.testing.assert_allclose(bearings, expected, atol=1e-9)
    assert cams[0].model == "pinhole" and cams[4].model == "fov"
    assert cams[1].distortion["model"] == "radial-tangential"
    assert cams[1].distortion["k1"] == -0.2
    assert (cams[0].width, cams[0].height, cams[0].fx, cams[0].cy) == (640, 480, 500.0, 239.5)
    assert np.isnan(cams[0].project(np.array([[0.0, 0.0, -1.0]]))).all()


def test_bad_cameras_raise_value_errors():
    with pytest.raises(ValueError, match="principal point"):
        monocle.Camera.pinhole(640, 480, 500.0, 500.0, 900.0, 239.5)
    with pytest.raises(ValueError):
        monocle.Camera.pinhole(640, 480, float("nan"), 500.0, 319.5, 239.5)
    with pytest.raises(ValueError, match="omega"):
        monocle.Camera.fov(640, 480, 500.0, 500.0, 319.5, 239.5, 4.0)
    with pytest.raises(ValueError, match=r"\(N, 3\)"):
        monocle.Camera.pinhole(640, 480, 500.0, 500.0, 319.5, 239.5).project(np.zeros((2, 2)))


def test_camera_from_every_calibration_format():
    for name in ["kalibr_camchain.yaml", "opencv_calibrate_camera.yaml", "opencv_calibrate_camera.xml",
                 "ros_camera_info.yaml", "camera.toml"]:
        cam = monocle.Camera.from_file(FIXTURES / name)
        assert (cam.width, cam.height, cam.fx) == (752, 480, 458.654), name
        assert cam.model == "radial-tangential", name
    with pytest.raises(ValueError, match="752x480"):
        monocle.Camera.from_file(FIXTURES / "ros_camera_info.yaml", 640, 480)
    with pytest.raises(ValueError, match="no such file|No such file"):
        monocle.Camera.from_file(FIXTURES / "missing.yaml")


def test_config_attributes_are_validated_like_config_files(tmp_path, cli):
    c = monocle.Config()
    assert c.seed == 0 and c.features.rows == 8 and c.features.equalize == "clahe"
    c.features.per_cell = 20
    c.seed = 7
    assert c.features.per_cell == 20 and c.seed == 7
    assert "per_cell = 20" in c.to_toml()
    # The same message as `monocle run --config` gives for the same value.
    with pytest.raises(ValueError) as python_error:
        c.tracking.window = 2
    bad = tmp_path / "bad.toml"
    bad.write_text("[tracking]\nwindow = 2\n")
    r = __import__("subprocess").run([str(cli), "run", str(REPO), "--config", str(bad)], capture_output=True, text=True)
    assert str(python_error.value) in r.stderr, (str(python_error.value), r.stderr)
    assert c.tracking.window == 21, "a refused value leaves the config as it was"
    with pytest.raises(ValueError, match="features.min_quality"):
        c.features.min_quality = float("nan")
    with pytest.raises(ValueError, match="equalize"):
        c.features.equalize = "sometimes"
    with pytest.raises(ValueError, match="tracking.levels"):
        c.tracking.levels = "three"
    with pytest.raises(AttributeError, match="bogus"):
        c.features.bogus = 1
    with pytest.raises(AttributeError, match="nothing"):
        c.nothing
    with pytest.raises(ValueError, match="section"):
        c.features = 3
    good = tmp_path / "good.toml"
    good.write_text("[features]\nper_cell = 5\n")
    assert monocle.Config.from_toml(good).features.per_cell == 5
    with pytest.raises(ValueError, match="bad.toml:2"):
        bad.write_text("[features]\nper_cel = 5\n")
        monocle.Config.from_toml(bad)


def test_dataset_frames_camera_and_ground_truth(rendered):
    ds = monocle.open_dataset(rendered)
    assert len(ds) == 40 and "image folder" in ds.layout
    assert (ds.camera.width, ds.camera.height) == (640, 480)
    frames = list(ds)
    assert [f.index for f in frames] == list(range(40))
    assert frames[3].image.dtype == np.uint8 and frames[3].image.shape == (480, 640)
    np.testing.assert_array_equal(ds[-1].image, frames[39].image)
    assert ds.timestamps[1] == frames[1].timestamp and frames[1].time == pytest.approx(0.1)
    gt = ds.ground_truth()
    assert gt.shape == (40, 4, 4)
    np.testing.assert_allclose(gt[0], np.eye(4), atol=1e-12)
    with pytest.raises(IndexError):
        ds[40]
    with pytest.raises(ValueError, match="no such file or folder"):
        monocle.open_dataset(rendered / "missing")


def test_process_accepts_gray_and_rgb_and_rejects_the_rest(rendered):
    ds = monocle.open_dataset(rendered)
    vo_gray = monocle.VisualOdometry(ds.camera)
    vo_rgb = monocle.VisualOdometry(ds.camera, monocle.Config())
    for frame in list(ds)[:12]:
        a = vo_gray.process(frame.image)
        b = vo_rgb.process(np.repeat(frame.image[:, :, None], 3, axis=2))
        np.testing.assert_array_equal(a.pose, b.pose)
    assert a.status in ("tracked", "initialised", "bootstrapping")
    assert a.pose.shape == (4, 4) and a.keypoints.shape[1] == 2 and a.landmarks.shape == (a.keypoints.shape[0], 3)
    assert set(a.times) == {"pyramid", "tracking", "localisation", "mapping", "ba", "loop_closure", "total"}
    vo = monocle.VisualOdometry(ds.camera)
    img = ds[0].image
    for bad, needle in [
        (img.astype(np.float32), "uint8"),
        (img[:, :, None].repeat(4, axis=2), "shape"),
        ("not an image", "numpy uint8"),
        (img[:, ::2], "contiguous|size|640x480"),
        (img[:100], "640x480|size"),
    ]:
        with pytest.raises(ValueError, match=needle):
            vo.process(bad)


def test_trajectory_map_and_evaluation_match_the_cli(rendered, cli, tmp_path):
    out = tmp_path / "out"
    run_cli(cli, "run", rendered, "--quiet", "--out", out)
    ds = monocle.open_dataset(rendered)
    vo = monocle.VisualOdometry(ds.camera)
    for frame in ds:
        vo.process(frame.image)
    traj = vo.trajectory()
    cli_poses = np.loadtxt(out / "trajectory.kitti").reshape(-1, 3, 4)
    np.testing.assert_allclose(traj[:, :3, :], cli_poses, atol=1e-9, rtol=0)
    assert vo.map_points().shape[1] == 3 and len(vo.map_points()) > 100
    cli_stats = json.loads((out / "stats.json").read_text())
    assert (vo.reinitialisations, vo.maps) == (cli_stats["reinitialisations"], cli_stats["maps"])
    assert vo.maps == 1
    figures = monocle.evaluate(traj, ds.ground_truth())
    cli_figures = json.loads((out / "eval.json").read_text())
    assert figures["ate"]["rmse"] == pytest.approx(cli_figures["ate"]["rmse"], abs=1e-9)
    assert set(figures) == set(cli_figures)
    assert monocle.evaluate(ds.ground_truth(), ds.ground_truth(), align="se3")["ate"]["rmse"] < 1e-9
    with pytest.raises(ValueError, match="align"):
        monocle.evaluate(traj, ds.ground_truth(), align="sim4")
    with pytest.raises(ValueError, match="estimated poses"):
        monocle.evaluate(traj[:10], ds.ground_truth())
    with pytest.raises(ValueError, match="shape"):
        monocle.evaluate(np.zeros((5, 2, 4)), np.zeros((5, 2, 4)))


def test_a_saved_map_is_started_from_and_a_wrong_file_refused(rendered, cli, tmp_path):
    ds = monocle.open_dataset(rendered)
    vo = monocle.VisualOdometry(ds.camera)
    for frame in ds:
        vo.process(frame.image)
    path = tmp_path / "seq.map"
    saved = vo.save_map(path)
    assert saved > 0
    again = monocle.VisualOdometry(ds.camera, map=path)
    for frame in ds:
        again.process(frame.image)
    assert again.maps == 1
    np.testing.assert_allclose(again.trajectory()[:, :3, 3], vo.trajectory()[:, :3, 3], atol=0.05)
    # Extended by the same frames: the map as it was, and next to nothing more.
    extended = tmp_path / "extended.map"
    assert saved <= again.save_map(extended, extend=True) <= saved + 3
    with pytest.raises(ValueError, match="extend=True needs a map"):
        vo.save_map(extended, extend=True)
    # The CLI reads the same file.
    run_cli(cli, "run", rendered, "--quiet", "--out", tmp_path / "o", "--map", path)
    notes = tmp_path / "notes.txt"
    notes.write_text("mine")
    with pytest.raises(ValueError, match="notes.txt: exists and is not a monocle map"):
        vo.save_map(notes)
    assert notes.read_text() == "mine"
    with pytest.raises(ValueError, match="notes.txt: not a monocle map"):
        monocle.VisualOdometry(ds.camera, map=notes)


def test_process_runs_on_a_worker_thread(rendered):
    ds = monocle.open_dataset(rendered)
    frames = [f.image for f in list(ds)[:8]]
    results = []
    vo = monocle.VisualOdometry(ds.camera)
    worker = threading.Thread(target=lambda: results.extend(vo.process(f) for f in frames))
    worker.start()
    worker.join()
    assert [r.index for r in results] == list(range(8))


def test_the_first_100_parking_frames_match_the_cli(data_dir, cli, tmp_path):
    parking = data_dir / "parking"
    out = tmp_path / "parking"
    run_cli(cli, "run", parking, "--frames", "0..100", "--quiet", "--out", out)
    ds = monocle.open_dataset(parking)
    vo = monocle.VisualOdometry(ds.camera)
    for i in range(100):
        vo.process(ds[i].image)
    traj = vo.trajectory()
    cli_poses = np.loadtxt(out / "trajectory.kitti").reshape(-1, 3, 4)
    assert traj.shape == (100, 4, 4) and cli_poses.shape == (100, 3, 4)
    np.testing.assert_allclose(traj[:, :3, 3], cli_poses[:, :, 3], atol=1e-9, rtol=0)


def test_config_floats_read_as_written():
    c = monocle.Config()
    assert c.features.kappa == 0.04 and c.features.min_quality == 0.01
    c.features.kappa = 0.05
    assert c.features.kappa == 0.05
    assert monocle.Config.from_toml_str("[features]\nkappa = 0.05\n") == c


def test_evaluate_takes_what_the_pipeline_gives_on_a_long_run(data_dir):
    # Poses composed over many frames are rotations to about 1e-6: evaluate takes them.
    ds = monocle.open_dataset(data_dir / "parking")
    vo = monocle.VisualOdometry(ds.camera)
    for i in range(60):
        vo.process(ds[i].image)
    figures = monocle.evaluate(vo.trajectory(), ds.ground_truth()[:60])
    assert 0.0 < figures["ate"]["rmse"] < 1.0
    bent = vo.trajectory()
    bent[5, :3, :3] *= 1.1
    with pytest.raises(ValueError, match=r"estimate\[5\]"):
        monocle.evaluate(bent, ds.ground_truth()[:60])


def test_a_mask_keeps_tracks_off_its_black_pixels(rendered):
    ds = monocle.open_dataset(rendered)
    assert ds.mask is None
    mask = np.full((480, 640), 255, np.uint8)
    mask[:, :200] = 0
    vo = monocle.VisualOdometry(ds.camera, mask=mask)
    for frame in list(ds)[:15]:
        r = vo.process(frame.image)
        for pts in (r.keypoints, r.candidates):
            assert (pts[:, 0] >= 200).all()
    with pytest.raises(ValueError, match="mask is 100x480"):
        monocle.VisualOdometry(ds.camera, mask=mask[:, :100].copy())
    with pytest.raises(ValueError, match="nothing to track"):
        monocle.VisualOdometry(ds.camera, mask=np.zeros((480, 640), np.uint8))


def test_a_bag_opens_with_its_topic_and_exact_stamps():
    bag = REPO / "crates/datasets/tests/fixtures/bags/lz4.bag"
    with pytest.raises(ValueError, match="--topic"):
        monocle.open_dataset(bag)
    ds = monocle.open_dataset(bag, topic="/cam0/image_raw")
    frames = list(ds)
    assert len(frames) == 3
    assert frames[1].timestamp == "1403636579.050000001"
    # make_bags.py: grey 10 * i + 3 * x + 7 * y.
    assert int(frames[2].image[1, 2]) == 20 + 6 + 7
