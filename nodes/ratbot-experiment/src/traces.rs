//! Time series for the figures: single runs with an observer, and the pure model.

use ratbot_core::RobotDescription;
use ratbot_core::gait::{self, GaitGeneratorState, GaitParams, Leg};
use ratbot_core::geometry::{dis, hind_displacement};
use ratbot_core::spine::ControllerKind;
use ratbot_sim::SimModel;
use ratbot_sim::closed_loop::{RunSpec, run, run_seed};

/// `(t/T, dis mm)` over one stride.
pub struct DisTrace {
    /// The paper's model with the gait's targets and R = 0.
    pub model: Vec<(f64, f64)>,
    /// The simulation without the spine (actual servo positions), one settled stride.
    pub simulated: Vec<(f64, f64)>,
    pub sim_frequency: f64,
}

pub struct FlexionTrace {
    pub frequency: f64,
    /// `(t s, R rad)` commanded, per controller (spine, balance-spine).
    pub commanded: Vec<(ControllerKind, Vec<(f64, f64)>)>,
    /// Actual spine servo position, per controller.
    pub actual: Vec<(ControllerKind, Vec<(f64, f64)>)>,
    /// `(t_b, R(t_b))`: the solver's signed flexion at each mid-stance.
    pub mid_stances: Vec<(f64, f64)>,
}

pub struct FootTrace {
    pub frequency: f64,
    /// RH foot `(l_hx m, height m)` per controller: the hind foot's x displacement from
    /// the paper's Eq. 1/3 (the leg's stride offset plus the spine's flexion) and its
    /// height above the ground, from the actual servo positions, one settled stride.
    pub per_controller: Vec<(ControllerKind, Vec<(f64, f64)>)>,
    /// The gait's own foot path (R = 0, exact tracking).
    pub configured: Vec<(f64, f64)>,
}

fn spec(controller: ControllerKind, f: f64, seed: u64, strides: f64, dt: f64) -> RunSpec {
    RunSpec {
        controller,
        stride_frequency: f,
        seed: run_seed(seed, controller, u32::MAX, 0),
        duration: strides / f,
        dt,
        settle_half_strides: 2,
    }
}

pub fn dis_trace(
    robot: &RobotDescription,
    model: &SimModel,
    seed: u64,
    dt: f64,
) -> anyhow::Result<DisTrace> {
    let geo = robot.geometry();
    let params = GaitParams::from_robot(robot);
    let n = 400;
    let model_curve = (0..=n)
        .map(|i| {
            let phase = (i as f64 / n as f64).min(1.0 - 1e-12);
            let mut s = GaitGeneratorState::at_phase(phase);
            s.stride_frequency = 1.0;
            let out = gait::evaluate(&params, &s);
            let d = s.support_diagonal();
            let (l_f, l_h) = out.diagonal_offsets(d);
            (phase, dis(&geo, d, l_f, l_h, 0.0) * 1000.0)
        })
        .collect();
    let f = 0.9;
    let mut simulated = Vec::new();
    run(
        robot,
        model,
        &spec(ControllerKind::NonSpine, f, seed, 5.0, dt),
        |s| {
            if (4.0..5.0).contains(&s.gait_phase) {
                if let Some(d) = s.sim.truth.dis {
                    simulated.push((s.gait_phase - 4.0, d * 1000.0));
                }
            }
        },
    )?;
    Ok(DisTrace {
        model: model_curve,
        simulated,
        sim_frequency: f,
    })
}

pub fn flexion_trace(
    robot: &RobotDescription,
    model: &SimModel,
    seed: u64,
    dt: f64,
) -> anyhow::Result<FlexionTrace> {
    let f = 1.3;
    let (from, to) = (3.0, 5.0);
    let mut commanded = Vec::new();
    let mut actual = Vec::new();
    let params = GaitParams::from_robot(robot);
    let (l_f, l_h) = params.mid_stance_offsets();
    let targets = ratbot_core::balance_targets(&robot.geometry(), l_f, l_h, robot.spine.alpha)?;
    let wanted = [targets[0].r_tb, targets[1].r_tb];
    for c in [ControllerKind::Spine, ControllerKind::BalanceSpine] {
        let (mut cmd, mut act) = (Vec::new(), Vec::new());
        run(robot, model, &spec(c, f, seed, to, dt), |s| {
            if (from..to).contains(&s.gait_phase) {
                let t = s.gait_phase / f;
                cmd.push((t, s.spine.flexion));
                act.push((t, s.sim.position[ratbot_sim::SPINE]));
            }
        })?;
        commanded.push((c, cmd));
        actual.push((c, act));
    }
    // Mid-stances (2n+1)/4 strides; LF+RH on even half strides.
    let mid_stances = (0..)
        .map(|n: i64| (2 * n + 1) as f64 / 4.0)
        .skip_while(|p| *p < from)
        .take_while(|p| *p < to)
        .map(|p| {
            let half = (p * 2.0).floor() as i64;
            (p / f, wanted[(half.rem_euclid(2)) as usize])
        })
        .collect();
    Ok(FlexionTrace {
        frequency: f,
        commanded,
        actual,
        mid_stances,
    })
}

pub fn foot_trace(
    robot: &RobotDescription,
    model: &SimModel,
    seed: u64,
    dt: f64,
) -> anyhow::Result<FootTrace> {
    let f = 1.3;
    let geo = robot.geometry();
    let mut per_controller = Vec::new();
    for c in ControllerKind::PAPER {
        let mut pts = Vec::new();
        run(robot, model, &spec(c, f, seed, 5.0, dt), |s| {
            if (4.0..5.0).contains(&s.gait_phase) {
                let feet = model.feet(&s.sim.position);
                let foot = feet[Leg::Rh as usize];
                let r = s.sim.position[ratbot_sim::SPINE];
                // RH is on the right: side +1 in the paper's Eq. 1/3.
                let d = hind_displacement(&geo, 1.0, foot.x, r);
                pts.push((d.x, foot.y));
            }
        })?;
        per_controller.push((c, pts));
    }
    let g = &robot.gait;
    let configured = (0..=200)
        .map(|i| {
            let u = (i as f64 / 200.0).min(1.0 - 1e-12);
            let (x, h) = gait::foot_trajectory(g.stride_length, g.foot_lift, u);
            (g.hind_neutral_x + x, h)
        })
        .collect();
    Ok(FootTrace {
        frequency: f,
        per_controller,
        configured,
    })
}

/// A hind foot's path over the ground, per controller: `(x from the window's start m,
/// height of the foot's bottom above the floor m, touching)`. Only the MuJoCo twin has
/// feet on a floor.
#[cfg(feature = "mujoco")]
pub struct FootPath {
    pub frequency: f64,
    pub per_controller: Vec<(ControllerKind, Vec<FootPoint>)>,
}

/// `(x m, height m, touching)`.
#[cfg(feature = "mujoco")]
pub type FootPoint = (f64, f64, bool);
