//! The adaptive balance-spine in the reduced model: lag compensation puts the actual spine
//! at `R(t_b)` at mid-stance, the CoM estimate moves the right way from a wrong robot
//! file, and switching controllers live never makes the command jump.

use ratbot_core::RobotDescription;
use ratbot_core::spine::ControllerKind;
use ratbot_sim::closed_loop::ClosedLoop;
use ratbot_sim::joints::SPINE;
use ratbot_sim::{SimModel, SimParams};

const DT: f64 = 0.002;

fn is_mid_stance(phase: f64) -> bool {
    let q = phase * 4.0;
    (q - q.round()).abs() < 1e-9 && (q.round() as i64).rem_euclid(2) == 1
}

/// Worst |actual spine - plan| at the mid-stances after the first 2 s.
fn mid_stance_error(lag_compensation: bool, f: f64) -> f64 {
    let robot = RobotDescription::rat();
    let model = SimModel::new(&robot, SimParams::default());
    let mut cl =
        ClosedLoop::new(&robot, model, ControllerKind::AdaptiveBalanceSpine, f, 3).unwrap();
    cl.adaptive.cfg.lag_compensation = lag_compensation;
    cl.adaptive.cfg.com_estimation = false;
    let mut worst: f64 = 0.0;
    for k in 0..3000 {
        let s = cl.step(DT).unwrap();
        if k > 1000 && is_mid_stance(s.gait_phase) {
            let plan = s.spine.amplitude * s.spine.warped_phase.cos();
            worst = worst.max((s.sim.position[SPINE] - plan).abs());
        }
    }
    worst
}

#[test]
fn lag_compensation_puts_the_actual_spine_at_r_tb() {
    for f in [0.9, 1.3, 2.1, 2.9] {
        let without = mid_stance_error(false, f);
        let with = mid_stance_error(true, f);
        assert!(
            with < 0.01,
            "{f} Hz: {with} rad off R(t_b) with compensation"
        );
        assert!(
            without > 2.0 * with,
            "{f} Hz: {without} without, {with} with"
        );
    }
}

#[test]
fn com_estimate_moves_toward_the_true_com() {
    // The file puts the CoM 5 mm right of where it is; the robot keeps the true one.
    let truth = RobotDescription::rat();
    let mut believed = truth.clone();
    believed.body.cy += 0.005;
    let model = SimModel::new(&truth, SimParams::default());
    let mut cl = ClosedLoop::new(
        &believed,
        model,
        ControllerKind::AdaptiveBalanceSpine,
        1.0,
        5,
    )
    .unwrap();
    cl.adaptive.cfg.lag_compensation = false;
    for _ in 0..(20.0 / DT) as usize {
        cl.step(DT).unwrap();
    }
    let off = cl.adaptive.com.offset();
    assert!(cl.adaptive.com.updates() > 20);
    assert!(off.y < -0.002, "cy correction {off:?} (want toward -5 mm)");
    assert!(off.norm() <= cl.adaptive.cfg.com_max_offset + 1e-12);
}

/// Largest per-step change of the spine command over a sequence of live switches.
fn worst_step(order: &[ControllerKind]) -> f64 {
    let robot = RobotDescription::rat();
    let model = SimModel::new(&robot, SimParams::default());
    let mut cl = ClosedLoop::new(&robot, model, ControllerKind::NonSpine, 1.3, 9).unwrap();
    let mut prev: Option<f64> = None;
    let mut worst: f64 = 0.0;
    for (i, &c) in order.iter().enumerate() {
        cl.spine_inputs.controller = c;
        // Switch at odd moments of the stride.
        for _ in 0..700 + 37 * i {
            let r = cl.step(DT).unwrap().targets[SPINE];
            if let Some(p) = prev {
                worst = worst.max((r - p).abs());
            }
            prev = Some(r);
        }
    }
    worst
}

#[test]
fn controllers_switch_live_without_a_jump() {
    use ControllerKind::*;
    let with = [
        AdaptiveBalanceSpine,
        Spine,
        AdaptiveBalanceSpine,
        BalanceSpine,
        NonSpine,
        AdaptiveBalanceSpine,
        NonSpine,
    ];
    let without = with.map(|c| {
        if c == AdaptiveBalanceSpine {
            BalanceSpine
        } else {
            c
        }
    });
    let (a, b) = (worst_step(&with), worst_step(&without));
    // Continuous: a jump would be up to 2 alpha = 0.6 rad. (A switch just before a
    // quarter boundary re-aims the phase law over what is left of the quarter, so the
    // paper's controllers themselves can move R fast there; the adaptive one adds its lead,
    // fading in at 2 /s, and its CoM updates, which re-aim the phase law as a command
    // does, by at most 2 mm a half stride.)
    assert!(a < 0.05, "the command moved {a} rad in one 2 ms step");
    assert!(
        a <= 1.25 * b + 0.005,
        "adaptive {a} rad a step, balance-spine {b}"
    );
}
