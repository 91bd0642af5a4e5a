//! The MuJoCo body behind the simulation's step interface: servo targets in, the same
//! [`SimOutput`] as the reduced model out (joint positions, IMU, ground truth), plus what
//! only a physics engine has (foot contacts, the trunk's position, falls).

use std::sync::Once;

use mujoco_rs::prelude::*;
use mujoco_rs::wrappers::mj_data::MjtWarning;
use mujoco_rs::wrappers::mj_model::MjtObjBase;
use nalgebra::{Quaternion, UnitQuaternion, Vector2, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use ratbot_core::gait::Leg;
use ratbot_core::geometry::{com_distance, footholds};
use ratbot_core::{Diagonal, Geometry, RobotDescription};
use ratbot_sim::body::Support;
use ratbot_sim::frames::paper_dir_to_rep;
use ratbot_sim::imu::{ImuBias, ImuReading, draw_unit_noise};
use ratbot_sim::joints::{JOINT_COUNT, SPINE, leg_joints};
use ratbot_sim::params::{ImuParams, InitialParams};
use ratbot_sim::{SimInputs, SimOutput, Truth};

use crate::config::{TwinConfig, TwinError};
use crate::mjcf::{self, Layout};

static LOG_HOOK: Once = Once::new();

/// MuJoCo's messages go to the `log` crate (and from there to `tracing`), so it never
/// writes `MUJOCO_LOG.TXT` into the working folder.
fn install_log_hook() {
    LOG_HOOK.call_once(|| {
        // SAFETY: every MuJoCo call of this program goes through `Twin::new` first, which
        // calls this; `Once` holds every other caller until the hook is in place.
        unsafe { install_logging_hook() };
    });
}

/// What the twin adds to [`SimOutput`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TwinExtra {
    /// Feet touching the floor, `Leg::ALL` order.
    pub contacts: [bool; 4],
    /// Feet (sphere centres) in the world, m.
    pub feet: [Vector3<f64>; 4],
    /// Trunk origin (centre of the shoulder joints) in the world, m.
    pub trunk: Vector3<f64>,
    /// The trunk, spine or hind body touches the floor.
    pub body_contact: bool,
    /// MuJoCo reported an unstable step (bad accelerations) and reset.
    pub unstable: bool,
}

/// Everything of the twin: model, data and the run's random state.
pub struct Twin {
    data: MjData<Box<MjModel>>,
    geometry: Geometry,
    fore: ratbot_core::leg::LegLinks,
    hind: ratbot_core::leg::LegLinks,
    imu: ImuParams,
    imu_bias: ImuBias,
    rng: ChaCha8Rng,
    timestep: f64,
    time: f64,
    /// qpos/qvel address of each simulated joint (`JOINT_NAMES` order; the spine is the
    /// sum of its hinges, the first of them here).
    qpos: [usize; JOINT_COUNT],
    qvel: [usize; JOINT_COUNT],
    spine_qpos: Vec<usize>,
    spine_qvel: Vec<usize>,
    foot_geoms: [usize; 4],
    body_geoms: Vec<usize>,
    floor: usize,
    start_x: f64,
    leg_speed: f64,
    spine_speed: f64,
    bad_qacc: i32,
}

impl Twin {
    /// The twin of `robot` with its servos near `targets`, initial state from `seed`
    /// (servo offsets, the trunk's angular velocity, IMU biases), like the reduced model.
    pub fn new(
        robot: &RobotDescription,
        imu: &ImuParams,
        initial: &InitialParams,
        targets: &[f64; JOINT_COUNT],
        seed: u64,
    ) -> Result<Self, TwinError> {
        install_log_hook();
        let cfg = TwinConfig::from_robot(robot)?;
        let layout = Layout::new(robot, &cfg)?;
        let xml = mjcf::generate(robot, &cfg)?;
        let model = MjModel::from_xml_string(&xml).map_err(|e| TwinError::Load(e.to_string()))?;
        let model = Box::new(model);
        let id = |kind: MjtObjBase, name: &str| -> Result<usize, TwinError> {
            model
                .name_to_id(kind, name)
                .ok_or_else(|| TwinError::Load(format!("generated model has no {name}")))
        };
        let jnt = |name: &str| -> Result<(usize, usize), TwinError> {
            let j = id(MjtObjBase::mjOBJ_JOINT, name)?;
            Ok((
                model.jnt_qposadr()[j] as usize,
                model.jnt_dofadr()[j] as usize,
            ))
        };
        let mut qpos = [0; JOINT_COUNT];
        let mut qvel = [0; JOINT_COUNT];
        for (i, name) in ratbot_sim::JOINT_NAMES.iter().enumerate().take(SPINE) {
            (qpos[i], qvel[i]) = jnt(name)?;
        }
        let mut spine_qpos = Vec::new();
        let mut spine_qvel = Vec::new();
        for k in 0..cfg.spine_hinges as usize {
            let (p, v) = jnt(&mjcf::spine_hinge_name(k))?;
            spine_qpos.push(p);
            spine_qvel.push(v);
        }
        (qpos[SPINE], qvel[SPINE]) = (spine_qpos[0], spine_qvel[0]);
        let foot_geoms = [
            id(MjtObjBase::mjOBJ_GEOM, "lf_foot")?,
            id(MjtObjBase::mjOBJ_GEOM, "rf_foot")?,
            id(MjtObjBase::mjOBJ_GEOM, "lh_foot")?,
            id(MjtObjBase::mjOBJ_GEOM, "rh_foot")?,
        ];
        let floor = id(MjtObjBase::mjOBJ_GEOM, "floor")?;
        let mut body_geoms = vec![
            id(MjtObjBase::mjOBJ_GEOM, "front_body")?,
            id(MjtObjBase::mjOBJ_GEOM, "hind_body")?,
        ];
        // The vertebrae's geoms: every geom of a vertebra body.
        for k in 0..cfg.spine_hinges as usize {
            let b = id(MjtObjBase::mjOBJ_BODY, &format!("vertebra_{}", k + 1))?;
            for (g, body) in model.geom_bodyid().iter().enumerate() {
                if *body as usize == b {
                    body_geoms.push(g);
                }
            }
        }
        if model.ffi().nsensordata != 13 {
            return Err(TwinError::Load(format!(
                "generated model has {} sensor values, expected 13",
                model.ffi().nsensordata
            )));
        }

        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut uniform = |a: f64| {
            if a > 0.0 {
                rng.random_range(-a..=a)
            } else {
                0.0
            }
        };
        let start = targets.map(|t| if t.is_finite() { t } else { 0.0 });
        let start: [f64; JOINT_COUNT] =
            std::array::from_fn(|i| start[i] + uniform(initial.joint_offset));
        let spin = Vector3::new(uniform(initial.tilt_rate), uniform(initial.tilt_rate), 0.0);
        let imu_bias = ImuBias::draw(imu, &mut rng);

        let mut data = MjData::new(model);
        {
            let q = data.qpos_mut();
            // A little above the floor so that no foot starts inside it.
            q[2] = layout.stand_height + 0.002;
            for i in 0..SPINE {
                q[qpos[i]] = start[i];
            }
            for p in &spine_qpos {
                q[*p] = 2.0 * start[SPINE] / spine_qpos.len() as f64;
            }
        }
        {
            let v = data.qvel_mut();
            v[3] = spin.x;
            v[4] = spin.y;
        }
        data.ctrl_mut().copy_from_slice(&ctrl_of(&start));
        data.forward();
        let start_x = data.qpos()[0];
        Ok(Twin {
            data,
            geometry: robot.geometry(),
            fore: robot.fore_links(),
            hind: robot.hind_links(),
            imu: *imu,
            imu_bias,
            rng,
            timestep: cfg.timestep,
            time: 0.0,
            qpos,
            qvel,
            spine_qpos,
            spine_qvel,
            foot_geoms,
            body_geoms,
            floor,
            start_x,
            leg_speed: cfg.leg_servo.speed,
            spine_speed: cfg.spine_servo.speed,
            bad_qacc: 0,
        })
    }

    pub fn time(&self) -> f64 {
        self.time
    }

    /// Forward distance walked since the start (world x of the trunk origin), m.
    pub fn distance(&self) -> f64 {
        self.data.qpos()[0] - self.start_x
    }

    /// The trunk (its origin, the centre of the shoulder joints) in the world.
    pub fn trunk_pose(&self) -> nalgebra::Isometry3<f64> {
        let q = self.data.qpos();
        nalgebra::Isometry3::from_parts(
            nalgebra::Translation3::new(q[0], q[1], q[2]),
            UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[4], q[5], q[6])),
        )
    }

    /// The spine's flexion R: half the total bend.
    fn flexion(&self, q: &[f64]) -> f64 {
        self.spine_qpos.iter().map(|&p| q[p]).sum::<f64>() / 2.0
    }

    fn flexion_rate(&self, v: &[f64]) -> f64 {
        self.spine_qvel.iter().map(|&p| v[p]).sum::<f64>() / 2.0
    }

    /// Sets the joints (legs and the spine's flexion, spread evenly over the hinges) and
    /// the trunk's pose, and computes positions: for kinematic checks.
    pub fn set_pose(&mut self, joints: &[f64; JOINT_COUNT]) {
        let qpos = self.qpos;
        let spine = self.spine_qpos.clone();
        let q = self.data.qpos_mut();
        for i in 0..SPINE {
            q[qpos[i]] = joints[i];
        }
        for p in &spine {
            q[*p] = 2.0 * joints[SPINE] / spine.len() as f64;
        }
        self.data.kinematics();
    }

    /// The feet's sphere centres in the trunk frame (REP-103, from the shoulder centre).
    pub fn feet_in_trunk(&self) -> [Vector3<f64>; 4] {
        let xpos = self.data.site_xpos();
        let q = self.data.qpos();
        let origin = Vector3::new(q[0], q[1], q[2]);
        let rot = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[4], q[5], q[6]));
        // Sites: imu, then one foot site per leg in the model's leg order (lf, rf, lh, rh).
        std::array::from_fn(|i| {
            let p = xpos[1 + i];
            rot.inverse() * (Vector3::new(p[0], p[1], p[2]) - origin)
        })
    }

    /// One step of `dt` seconds (whole MuJoCo steps of `twin.timestep`; `dt` is rounded to
    /// a multiple of it, at least one).
    pub fn step(&mut self, inputs: &SimInputs, dt: f64) -> (SimOutput, TwinExtra) {
        let n = if dt.is_finite() && dt > 0.0 {
            ((dt / self.timestep).round() as usize).max(1)
        } else {
            1
        };
        let before = self.data.qpos().to_vec();
        let targets: [f64; JOINT_COUNT] = std::array::from_fn(|i| {
            let t = inputs.targets[i];
            if t.is_finite() && !inputs.faults.stuck[i] {
                t
            } else if i == SPINE {
                self.flexion(&before)
            } else {
                before[self.qpos[i]]
            }
        });
        self.data.ctrl_mut().copy_from_slice(&ctrl_of(&targets));
        for _ in 0..n {
            self.data.step();
        }
        let bad = self.data.warning()[MjtWarning::mjWARN_BADQACC as usize].number;
        let unstable = bad != self.bad_qacc;
        self.bad_qacc = bad;
        self.time += n as f64 * self.timestep;
        let (out, mut extra) = self.output(inputs);
        extra.unstable = unstable;
        (out, extra)
    }

    fn output(&mut self, inputs: &SimInputs) -> (SimOutput, TwinExtra) {
        let q = self.data.qpos().to_vec();
        let v = self.data.qvel().to_vec();
        let mut position = [0.0; JOINT_COUNT];
        let mut velocity = [0.0; JOINT_COUNT];
        for i in 0..SPINE {
            position[i] = q[self.qpos[i]];
            velocity[i] = v[self.qvel[i]];
        }
        position[SPINE] = self.flexion(&q);
        velocity[SPINE] = self.flexion_rate(&v);
        let rate_limited: [bool; JOINT_COUNT] = std::array::from_fn(|i| {
            let limit = if i == SPINE {
                self.spine_speed
            } else {
                self.leg_speed
            };
            velocity[i].abs() >= 0.9 * limit
        });

        let s = self.data.sensordata();
        let acc = Vector3::new(s[0], s[1], s[2]);
        let gyro = Vector3::new(s[3], s[4], s[5]);
        let quat = UnitQuaternion::from_quaternion(Quaternion::new(s[6], s[7], s[8], s[9]));
        let vel_local = Vector3::new(s[10], s[11], s[12]);

        let trunk_rot = UnitQuaternion::from_quaternion(Quaternion::new(q[3], q[4], q[5], q[6]));
        let (roll, pitch, _) = trunk_rot.euler_angles();
        let trunk = Vector3::new(q[0], q[1], q[2]);

        let mut contacts = [false; 4];
        let mut body_contact = false;
        for c in self.data.contact() {
            let (g1, g2) = (c.geom[0] as usize, c.geom[1] as usize);
            let other = if g1 == self.floor {
                g2
            } else if g2 == self.floor {
                g1
            } else {
                continue;
            };
            if let Some(k) = self.foot_geoms.iter().position(|&g| g == other) {
                contacts[k] = true;
            } else if self.body_geoms.contains(&other) {
                body_contact = true;
            }
        }
        let gx = self.data.geom_xpos();
        let feet = self
            .foot_geoms
            .map(|g| Vector3::new(gx[g][0], gx[g][1], gx[g][2]));

        // Support and dis as the reduced model defines them, from the actual joints.
        let fk = |leg: Leg| {
            let (h, k) = leg_joints(leg);
            let links = if leg.is_fore() {
                &self.fore
            } else {
                &self.hind
            };
            links.forward(ratbot_core::leg::LegJoints {
                hip: position[h],
                knee: position[k],
            })
        };
        let diag = |d: Diagonal| match d {
            Diagonal::LfRh => (Leg::Lf, Leg::Rh),
            Diagonal::RfLh => (Leg::Rf, Leg::Lh),
        };
        let down = |d: Diagonal| {
            let (f, h) = diag(d);
            contacts[f as usize] && contacts[h as usize]
        };
        let (support, stance) = match (down(Diagonal::LfRh), down(Diagonal::RfLh)) {
            (true, true) => (Support::Four, None),
            (false, false) => (Support::Four, None),
            (a, _) => {
                let d = if a { Diagonal::LfRh } else { Diagonal::RfLh };
                let (f, h) = diag(d);
                let fh = footholds(&self.geometry, d, fk(f).x, fk(h).x, position[SPINE]);
                let dis = com_distance(&self.geometry, &fh);
                let axis = paper_dir_to_rep(fh.fore - fh.hind);
                let axis = if axis.norm() > 0.0 {
                    axis.normalize()
                } else {
                    Vector2::x()
                };
                (Support::Line { axis, dis }, Some(d))
            }
        };
        let dis = match support {
            Support::Line { dis, .. } => Some(dis),
            Support::Four => None,
        };
        // IMU: the twin's sensors plus the configured noise and biases.
        let u = draw_unit_noise(&mut self.rng);
        let extra = inputs.faults.extra_imu_noise;
        let p = &self.imu;
        let b = &self.imu_bias;
        let noise = |k: usize, sigma: f64| Vector3::new(u[k], u[k + 1], u[k + 2]) * (sigma + extra);
        let orientation =
            quat * UnitQuaternion::from_scaled_axis(b.orientation + noise(0, p.orientation_noise));
        let reading = ImuReading {
            orientation,
            angular_velocity: gyro + b.gyro + noise(3, p.gyro_noise),
            linear_acceleration: acc + b.accel + noise(6, p.accel_noise),
        };
        let vx = (trunk_rot * vel_local).x;
        let out = SimOutput {
            time: self.time,
            position,
            velocity,
            rate_limited,
            imu: reading,
            truth: Truth {
                orientation: trunk_rot,
                roll,
                pitch,
                // A free joint's angular velocity is in the body frame already.
                angular_velocity: Vector3::new(v[3], v[4], v[5]),
                x: q[0] - self.start_x,
                vx,
                support,
                stance,
                dis,
            },
        };
        (
            out,
            TwinExtra {
                contacts,
                feet,
                trunk,
                body_contact,
                unstable: false,
            },
        )
    }
}

/// Actuator controls from servo targets: the 8 leg joints, then the spine's tendon, whose
/// length is the total bend `2 R`.
fn ctrl_of(targets: &[f64; JOINT_COUNT]) -> [f64; JOINT_COUNT] {
    let mut c = *targets;
    c[SPINE] = 2.0 * targets[SPINE];
    c
}
