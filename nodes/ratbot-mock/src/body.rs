//! The simulated body behind the mock: the reduced model (ratbot-sim) or the MuJoCo twin
//! (ratbot-twin, cargo feature `mujoco`), one step interface for both.

use anyhow::Result;
use clap::ValueEnum;
use nalgebra::{Isometry3, Translation3};
use ratbot_core::RobotDescription;
use ratbot_sim::joints::JOINT_COUNT;
use ratbot_sim::{SimInputs, SimModel, SimOutput, SimParams, SimState};

#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum SimKind {
    /// The reduced model: tipping about the stance diagonal (ratbot-sim).
    Reduced,
    /// The MuJoCo twin (ratbot-twin; build with `--features mujoco`).
    Mujoco,
}

pub enum Body {
    Reduced {
        model: Box<SimModel>,
        state: Box<SimState>,
    },
    #[cfg(feature = "mujoco")]
    Twin(Box<ratbot_twin::body::Twin>),
}

impl Body {
    pub fn new(
        kind: SimKind,
        robot: &RobotDescription,
        params: &SimParams,
        targets: &[f64; JOINT_COUNT],
        seed: u64,
    ) -> Result<Self> {
        match kind {
            SimKind::Reduced => {
                let model = SimModel::new(robot, params.clone());
                let state = SimState::new(&model, targets, seed);
                Ok(Body::Reduced {
                    model: Box::new(model),
                    state: Box::new(state),
                })
            }
            #[cfg(feature = "mujoco")]
            SimKind::Mujoco => Ok(Body::Twin(Box::new(ratbot_twin::body::Twin::new(
                robot,
                &params.imu,
                &params.initial,
                targets,
                seed,
            )?))),
            #[cfg(not(feature = "mujoco"))]
            SimKind::Mujoco => Err(ratbot_twin::TwinError::NotBuilt.into()),
        }
    }

    /// Simulated time, s.
    pub fn time(&self) -> f64 {
        match self {
            Body::Reduced { state, .. } => state.time,
            #[cfg(feature = "mujoco")]
            Body::Twin(t) => t.time(),
        }
    }

    /// The trunk (`base_link`) in `odom`: the twin's own pose, or for the reduced model its
    /// walked distance and tilt at the hip height.
    pub fn trunk_pose(&self, out: &SimOutput, hip_height: f64) -> Isometry3<f64> {
        match self {
            Body::Reduced { .. } => Isometry3::from_parts(
                Translation3::new(out.truth.x, 0.0, hip_height),
                out.truth.orientation,
            ),
            #[cfg(feature = "mujoco")]
            Body::Twin(t) => t.trunk_pose(),
        }
    }

    pub fn step(&mut self, inputs: &SimInputs, dt: f64) -> SimOutput {
        match self {
            Body::Reduced { model, state } => {
                let (next, out) = ratbot_sim::step(model, state, inputs, dt);
                **state = next;
                out
            }
            #[cfg(feature = "mujoco")]
            Body::Twin(t) => t.step(inputs, dt).0,
        }
    }
}
