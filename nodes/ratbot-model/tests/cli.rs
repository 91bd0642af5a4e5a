//! Runs the real binary and recomputes its numbers from the JSON with the paper's
//! formulas, written out here independently of the library.

use std::process::Command;

use serde_json::Value;

fn run(args: &[&str]) -> (bool, String, String) {
    let out = Command::new(env!("CARGO_BIN_EXE_ratbot-model"))
        .args(args)
        .output()
        .expect("run ratbot-model");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn num(v: &Value, key: &str) -> f64 {
    v[key]
        .as_f64()
        .unwrap_or_else(|| panic!("no number `{key}` in {v}"))
}

/// Eq. 1-5 for LF+RH, straight from the paper's text.
fn paper_dis(g: &Value, l_f: f64, l_h: f64, r: f64) -> (f64, f64, f64) {
    let (l_s, l_hh, l_fh, l_b) = (num(g, "l_S"), num(g, "l_HH"), num(g, "l_FH"), num(g, "l_B"));
    let (cx, cy) = (num(g, "cx"), num(g, "cy"));
    let t: f64 = 2.0 * r;
    let l_hx = l_h * t.cos() + l_hh * t.sin() + (l_s - l_s / t * t.sin());
    let l_hy = l_s / t * (1.0 - t.cos()) + l_hh * t.cos() - l_h * t.sin();
    let a = l_hy + l_fh;
    let b = l_f + l_b + l_s - l_hx;
    let c = (l_b + l_s - l_hx) * l_fh - l_f * l_hy;
    (
        (a * cx + b * cy + c) / (a * a + b * b).sqrt(),
        l_hx - l_b - l_s,
        l_hy,
    )
}

#[test]
fn footholds_json_recomputes() {
    let (ok, out, err) = run(&[
        "footholds",
        "--fore-stride",
        "0.012",
        "--hind-stride",
        "-0.007",
        "--flexion",
        "0.21",
        "--json",
    ]);
    assert!(ok, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let i = &v["inputs"];
    let (d, hx, hy) = paper_dis(&v["geometry"], num(i, "l_f"), num(i, "l_h"), num(i, "R"));
    let o = &v["outputs"];
    assert!((num(o, "dis") - d).abs() < 1e-12);
    assert!((o["P_h"][0].as_f64().unwrap() - hx).abs() < 1e-12);
    assert!((o["P_h"][1].as_f64().unwrap() - hy).abs() < 1e-12);
    assert_eq!(o["P_f"][0].as_f64().unwrap(), 0.012);
}

#[test]
fn balance_json_recomputes() {
    let (ok, out, err) = run(&["balance", "--stride-frequency", "2.1", "--json"]);
    assert!(ok, "{err}");
    let v: Value = serde_json::from_str(&out).unwrap();
    let alpha = num(&v["inputs"], "alpha");
    let d = &v["diagonals"][0];
    let (l_f, l_h, r_tb) = (num(d, "l_f"), num(d, "l_h"), num(d, "R_tb"));
    assert!(paper_dis(&v["geometry"], l_f, l_h, r_tb).0.abs() < 1e-9);
    assert!(
        (num(d, "dis_non_spine") - paper_dis(&v["geometry"], l_f, l_h, 1e-300).0).abs() < 1e-12
    );
    let k1 = 2.0 * (num(d, "R_prime") / alpha).acos() / std::f64::consts::PI;
    assert!((num(d, "k1") - k1).abs() < 1e-12 && (num(d, "k2") - (2.0 - k1)).abs() < 1e-12);
    assert!((num(d, "R_balance") - r_tb).abs() < 1e-6);
    assert!(num(d, "dis_balance").abs() < 1e-6);
    let m = &v["diagonals"][1];
    assert_eq!(m["diagonal"], "rf-lh");
    assert!(
        num(m, "R_tb") < 0.0,
        "the mirrored diagonal bends the other way"
    );
}

#[test]
fn bad_inputs_are_refused_with_a_reason() {
    let (ok, _, err) = run(&["balance", "--stride-frequency", "-1"]);
    assert!(!ok && err.contains("--stride-frequency"), "{err}");
    let (ok, _, err) = run(&[
        "balance",
        "--stride-frequency",
        "1",
        "--stride-length",
        "0.5",
    ]);
    assert!(!ok && err.contains("stride"), "{err}");
    let dir = std::env::temp_dir().join(format!("ratbot-model-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[body]\nl_S = -1\n").unwrap();
    let (ok, _, err) = run(&[
        "--robot",
        bad.to_str().unwrap(),
        "balance",
        "--stride-frequency",
        "1",
    ]);
    assert!(!ok && err.contains("missing field"), "{err}");
}

#[test]
fn mjcf_is_generated_from_the_description_and_refuses_what_the_twin_cannot_build() {
    let (ok, out, err) = run(&["mjcf"]);
    assert!(ok, "{err}");
    assert!(out.starts_with("<mujoco model=\"ratbot\">"), "{out}");
    for part in [
        "<freejoint",
        "<fixed name=\"spine\"",
        "<accelerometer",
        "<gyro",
        "<framequat",
        "rh_foot",
    ] {
        assert!(out.contains(part), "{part}");
    }
    // A leg servo too weak to hold the robot up on two feet.
    let robot = include_str!("../../lib/ratbot-core/config/rat_robot.toml");
    let dir = std::env::temp_dir().join(format!("ratbot-model-mjcf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let weak = dir.join("weak.toml");
    std::fs::write(
        &weak,
        robot.replacen(
            "torque = 0.18\nspeed = 12.0",
            "torque = 0.01\nspeed = 12.0",
            1,
        ),
    )
    .unwrap();
    let (ok, _, err) = run(&["--robot", weak.to_str().unwrap(), "mjcf"]);
    assert!(!ok && err.contains("twin.leg_servo.torque"), "{err}");
}
