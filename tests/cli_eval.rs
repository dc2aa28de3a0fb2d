//! End-to-end tests of `monocle eval`: known errors, evo where it is installed, and evo's own
//! test trajectories.

mod common;

use common::{data_dir, line, monocle, text};

/// `monocle eval`: a copy of the ground truth moved by a similarity evaluates to ATE 0 under
/// Sim(3) alignment; a known offset gives that offset without alignment; and where evo is
/// installed, the ATE and RPE agree with `evo_ape` / `evo_rpe` to 1e-6.
#[test]
fn eval_measures_known_errors_and_agrees_with_evo() {
    let dir = tempfile::tempdir().unwrap();
    let seq = dir.path().join("seq");
    assert!(monocle(&[
        "render",
        "--motion",
        "handheld",
        "--frames",
        "40",
        seq.to_str().unwrap()
    ])
    .status
    .success());
    let gt = std::fs::read_to_string(seq.join("poses.txt")).unwrap();
    // Scale by 2, shift, and offset by (0.1, 0, 0): the Sim(3) copy and the offset copy.
    let transform = |scale: f64, offset: f64| -> String {
        gt.lines()
            .map(|l| {
                let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
                let mut w = v.clone();
                for (k, t) in [(3, 1.0 + offset), (7, -2.0), (11, 0.5)] {
                    w[k] = scale * v[k] + t;
                }
                w.iter()
                    .map(|x| format!("{x}"))
                    .collect::<Vec<_>>()
                    .join(" ")
            })
            .collect::<Vec<_>>()
            .join("\n")
    };
    let sim = dir.path().join("sim.txt");
    std::fs::write(&sim, transform(2.0, 0.0)).unwrap();
    let out = monocle(&[
        "eval",
        sim.to_str().unwrap(),
        seq.join("poses.txt").to_str().unwrap(),
    ]);
    let (stdout, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    let rmse = |s: &str| -> f64 {
        let l = line(s, "ATE   rmse");
        l.split_whitespace().nth(2).unwrap().parse().unwrap()
    };
    assert!(rmse(&stdout) < 1e-9, "{stdout}");
    assert!(
        line(&stdout, "poses").contains("scale 0.500000"),
        "{stdout}"
    );
    // Unaligned, a copy shifted by (1.1, -2, 0.5) is off by that vector at every pose.
    let shifted = dir.path().join("shifted.txt");
    std::fs::write(&shifted, transform(1.0, 0.1)).unwrap();
    let out = monocle(&[
        "eval",
        shifted.to_str().unwrap(),
        seq.join("poses.txt").to_str().unwrap(),
        "--align",
        "none",
    ]);
    let expected = (1.1f64 * 1.1 + 4.0 + 0.25).sqrt();
    assert!(
        (rmse(&text(&out).0) - expected).abs() < 1e-6,
        "{}",
        text(&out).0
    );

    // evo, where installed, on a run of the pipeline (TUM both sides).
    let evo = std::process::Command::new("evo_ape").arg("--help").output();
    if !evo.is_ok_and(|o| o.status.success()) {
        eprintln!("skipped the evo comparison: evo_ape is not installed (pip install evo)");
        return;
    }
    let run = dir.path().join("run");
    assert!(
        monocle(&["run", seq.to_str().unwrap(), "--out", run.to_str().unwrap()])
            .status
            .success()
    );
    let est = run.join("trajectory.tum");
    // The ground truth in TUM, with the same timestamps (frame i at i / fps).
    let stamps: Vec<String> = std::fs::read_to_string(&est)
        .unwrap()
        .lines()
        .map(|l| l.split_whitespace().next().unwrap().to_string())
        .collect();
    let gt_tum: String = gt
        .lines()
        .zip(&stamps)
        .map(|(l, t)| {
            let v: Vec<f64> = l.split_whitespace().map(|x| x.parse().unwrap()).collect();
            let r = nalgebra::Matrix3::new(v[0], v[1], v[2], v[4], v[5], v[6], v[8], v[9], v[10]);
            let q = nalgebra::UnitQuaternion::from_matrix(&r);
            format!(
                "{t} {} {} {} {} {} {} {}\n",
                v[3], v[7], v[11], q.i, q.j, q.k, q.w
            )
        })
        .collect();
    let gt_path = dir.path().join("gt.tum");
    std::fs::write(&gt_path, gt_tum).unwrap();
    let ours = text(&monocle(&[
        "eval",
        est.to_str().unwrap(),
        gt_path.to_str().unwrap(),
    ]))
    .0;
    let evo_rmse = |tool: &str| -> f64 {
        let out = std::process::Command::new(tool)
            .args([
                "tum",
                gt_path.to_str().unwrap(),
                est.to_str().unwrap(),
                "-as",
            ])
            .output()
            .unwrap();
        let s = String::from_utf8_lossy(&out.stdout).to_string();
        let l = s
            .lines()
            .find(|l| l.trim_start().starts_with("rmse"))
            .unwrap_or_else(|| panic!("{tool}: {s}"));
        l.split_whitespace().nth(1).unwrap().parse().unwrap()
    };
    let ape = evo_rmse("evo_ape");
    assert!(
        (rmse(&ours) - ape).abs() < 1e-6,
        "ours {} evo {ape}\n{ours}",
        rmse(&ours)
    );
    let rpe: f64 = line(&ours, "RPE 1 frame")
        .split_whitespace()
        .nth(5)
        .unwrap()
        .parse()
        .unwrap();
    let evo_rpe = evo_rmse("evo_rpe");
    assert!((rpe - evo_rpe).abs() < 1e-6, "ours {rpe} evo {evo_rpe}");
}

/// `monocle eval` on evo's own test trajectories gives evo's figures (evo 1.38, recorded in
/// `evo_test/SOURCE.txt`), matching poses by evo's rule; swapped lines do not change the
/// result, and a bad `--max-dt` is refused.
#[test]
fn eval_matches_evo_on_its_own_test_data() {
    let Some(data) = data_dir() else { return };
    let dir = data.join("evo_test");
    let eval = |est: &str, gt: &str, align: &str| -> (String, String) {
        let (e, g) = (dir.join(est), dir.join(gt));
        let out = monocle(&[
            "eval",
            e.to_str().unwrap(),
            g.to_str().unwrap(),
            "--align",
            align,
        ]);
        let (stdout, stderr) = text(&out);
        assert!(out.status.success(), "{est}: {stderr}");
        let ate = line(&stdout, "ATE   rmse")
            .split_whitespace()
            .nth(2)
            .unwrap()
            .to_string();
        (ate, line(&stdout, "matched").to_string())
    };
    for (est, gt, align, ate) in [
        ("KITTI_00_ORB.txt", "KITTI_00_gt.txt", "se3", "1.303450"),
        ("KITTI_00_ORB.txt", "KITTI_00_gt.txt", "sim3", "0.937709"),
        ("KITTI_00_SPTAM.txt", "KITTI_00_gt.txt", "se3", "3.738488"),
        (
            "fr2_desk_ORB.txt",
            "fr2_desk_groundtruth.txt",
            "se3",
            "0.008119",
        ),
        (
            "fr2_desk_ORB_kf_mono.txt",
            "fr2_desk_groundtruth.txt",
            "sim3",
            "0.007729",
        ),
        (
            "freiburg1_xyz-ORB_kf_mono.txt",
            "freiburg1_xyz-groundtruth.txt",
            "sim3",
            "0.009755",
        ),
        (
            "freiburg1_xyz-rgbdslam.txt",
            "freiburg1_xyz-groundtruth.txt",
            "se3",
            "0.013470",
        ),
    ] {
        assert_eq!(eval(est, gt, align).0, ate, "{est} --align {align}");
    }
    let (ate, matched) = eval("V102.txt", "V102_groundtruth.csv", "se3");
    assert_eq!(ate, "0.091727");
    assert!(matched.starts_with("matched 798 "), "{matched}");

    // Two lines swapped: the same figures as the file in order.
    let tmp = tempfile::tempdir().unwrap();
    let text_of_file = std::fs::read_to_string(dir.join("fr2_desk_ORB.txt")).unwrap();
    let mut lines: Vec<&str> = text_of_file.lines().collect();
    let first_pose = lines.iter().position(|l| !l.starts_with('#')).unwrap();
    lines.swap(first_pose + 10, first_pose + 11);
    let swapped = tmp.path().join("swapped.txt");
    std::fs::write(&swapped, lines.join("\n") + "\n").unwrap();
    let gt = dir.join("fr2_desk_groundtruth.txt");
    let out = monocle(&[
        "eval",
        swapped.to_str().unwrap(),
        gt.to_str().unwrap(),
        "--align",
        "se3",
    ]);
    assert!(line(&text(&out).0, "ATE   rmse").contains("0.008119"));
    for bad in ["--max-dt=-1", "--max-dt=NaN"] {
        let out = monocle(&["eval", swapped.to_str().unwrap(), gt.to_str().unwrap(), bad]);
        assert!(!out.status.success());
        assert!(text(&out).1.contains("--max-dt"), "{}", text(&out).1);
    }
}

/// Sim(3) alignment onto a reference that never moves is an error (not "scale 0, ATE 0"); a
/// repeated timestamp is warned about.
#[test]
fn eval_refuses_a_motionless_reference_and_warns_on_repeated_stamps() {
    let dir = tempfile::tempdir().unwrap();
    let still: String = (0..10).map(|i| format!("{i} 1 2 3 0 0 0 1\n")).collect();
    let moving: String = (0..10)
        .map(|i| format!("{i} {} 0 0 0 0 0 1\n", i as f64 * 0.3))
        .collect();
    let (est, gt) = (dir.path().join("est.tum"), dir.path().join("gt.tum"));
    std::fs::write(&est, &moving).unwrap();
    std::fs::write(&gt, &still).unwrap();
    let out = monocle(&["eval", est.to_str().unwrap(), gt.to_str().unwrap()]);
    let (stdout, stderr) = text(&out);
    assert!(!out.status.success(), "{stdout}");
    assert!(stderr.contains("does not move"), "{stderr}");
    let se3 = monocle(&[
        "eval",
        est.to_str().unwrap(),
        gt.to_str().unwrap(),
        "--align",
        "se3",
    ]);
    assert!(se3.status.success(), "{}", text(&se3).1);

    let mut repeated = moving.clone();
    repeated.push_str("9 2.7 0.1 0 0 0 0 1\n");
    std::fs::write(&est, &repeated).unwrap();
    std::fs::write(&gt, &moving).unwrap();
    let out = monocle(&["eval", est.to_str().unwrap(), gt.to_str().unwrap()]);
    let (_, stderr) = text(&out);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("est.tum") && stderr.contains("repeat the timestamp"),
        "{stderr}"
    );
}
