//! The binary end to end on a small sweep: the files it promises, the columns, and the
//! same bytes twice (deterministic whatever the thread scheduling).

use std::path::Path;
use std::process::Command;

fn run(out: &Path, threads: &str) {
    let status = Command::new(env!("CARGO_BIN_EXE_ratbot-experiment"))
        .args(["--out", out.to_str().unwrap()])
        .args([
            "--repeats",
            "2",
            "--frequencies",
            "0.9,2.1",
            "--duration",
            "2",
            "--quiet",
        ])
        .env("RAYON_NUM_THREADS", threads)
        .status()
        .expect("run ratbot-experiment");
    assert!(status.success());
}

#[test]
fn writes_csv_summary_and_figures_deterministically() {
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    run(a.path(), "1");
    run(b.path(), "2");
    let csv_a = std::fs::read_to_string(a.path().join("runs.csv")).unwrap();
    let csv_b = std::fs::read_to_string(b.path().join("runs.csv")).unwrap();
    assert_eq!(csv_a, csv_b, "runs.csv depends on the thread count");
    let header: Vec<&str> = csv_a.lines().next().unwrap().split(',').collect();
    for col in [
        "controller",
        "stride_frequency",
        "repeat",
        "seed",
        "mean_roll",
        "mean_pitch",
    ] {
        assert!(header.contains(&col), "missing column {col}: {header:?}");
    }
    // 3 controllers x 2 frequencies x 2 repeats.
    assert_eq!(csv_a.lines().count(), 1 + 12);
    for c in ["non-spine", "spine", "balance-spine"] {
        assert!(
            csv_a.lines().any(|l| l.starts_with(&format!("{c},"))),
            "{c}"
        );
    }
    let summary = std::fs::read_to_string(a.path().join("summary.md")).unwrap();
    assert!(summary.contains("| 2.1 | balance-spine |"), "{summary}");
    for fig in [
        "fig_dis_area",
        "fig_angles",
        "fig_spine_flexion",
        "fig_foot_path",
    ] {
        for ext in ["png", "svg"] {
            let p = a.path().join(format!("{fig}.{ext}"));
            let len = std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0);
            assert!(len > 1000, "{} missing or empty", p.display());
        }
    }
}

#[test]
fn bad_arguments_are_refused() {
    let out = Command::new(env!("CARGO_BIN_EXE_ratbot-experiment"))
        .args(["--frequencies", "0.9,-1", "--bench", "1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--frequencies"));
}

/// `--sim mujoco`: a 3-run smoke of the twin sweep (one frequency, one repeat per
/// controller), its columns, the twin's figures, and the same bytes with 1 and 2 threads.
#[cfg(feature = "mujoco")]
#[test]
fn twin_smoke_sweep() {
    let run = |out: &Path, threads: &str| {
        let status = Command::new(env!("CARGO_BIN_EXE_ratbot-experiment"))
            .args(["--sim", "mujoco", "--out", out.to_str().unwrap()])
            .args([
                "--repeats",
                "1",
                "--frequencies",
                "1.3",
                "--duration",
                "3",
                "--quiet",
            ])
            .env("RAYON_NUM_THREADS", threads)
            .status()
            .expect("run ratbot-experiment");
        assert!(status.success());
    };
    let a = tempfile::tempdir().unwrap();
    let b = tempfile::tempdir().unwrap();
    run(a.path(), "1");
    run(b.path(), "2");
    let csv_a = std::fs::read_to_string(a.path().join("runs.csv")).unwrap();
    let csv_b = std::fs::read_to_string(b.path().join("runs.csv")).unwrap();
    assert_eq!(csv_a, csv_b, "twin runs.csv depends on the thread count");
    let header: Vec<&str> = csv_a.lines().next().unwrap().split(',').collect();
    for col in [
        "mean_roll",
        "mean_speed",
        "stance_duty_lf",
        "stance_duty_rh",
        "hind_swing",
        "fell",
    ] {
        assert!(header.contains(&col), "missing column {col}: {header:?}");
    }
    assert_eq!(csv_a.lines().count(), 1 + 3);
    // Every run walks forward at 1.3 Hz.
    let speed = header.iter().position(|c| *c == "mean_speed").unwrap();
    for line in csv_a.lines().skip(1) {
        let v: f64 = line.split(',').nth(speed).unwrap().parse().unwrap();
        assert!(v > 0.02, "{line}");
    }
    let summary = std::fs::read_to_string(a.path().join("summary.md")).unwrap();
    assert!(
        summary.contains("## The paper's claims and ours"),
        "{summary}"
    );
    for fig in ["fig_angles", "fig_vel", "fig_foot_path"] {
        let p = a.path().join(format!("{fig}.png"));
        assert!(
            std::fs::metadata(&p).map(|m| m.len()).unwrap_or(0) > 1000,
            "{}",
            p.display()
        );
    }
}

#[cfg(not(feature = "mujoco"))]
#[test]
fn twin_without_the_feature_says_how_to_get_it() {
    let out = Command::new(env!("CARGO_BIN_EXE_ratbot-experiment"))
        .args(["--sim", "mujoco", "--bench", "1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("fetch-mujoco.sh") && err.contains("--features mujoco"),
        "{err}"
    );
}
