//! The adaptive controller's feedback (`/imu/data` roll and the measured spine from
//! `/joint_states`), taken in stamp order at fixed points, so a replay of the same
//! messages gives the same bits whatever order they arrived in.
//!
//! Samples wait in stamp-ordered buffers; at each gait state the ones stamped at least
//! [`HOLD_NS`] before it are handed to the estimators, oldest first. A sample that arrives
//! later than that (older than what was already handed on) is dropped and counted.

use std::collections::{BTreeMap, VecDeque};

use ratbot_core::Geometry;
use ratbot_core::adaptive::Adaptive;
use ratbot_msgs::builtin_interfaces::Time;

/// How long a sample waits for the ones stamped before it, ns.
pub const HOLD_NS: i64 = 50_000_000;
/// Most samples a buffer holds (10 s of a 200 Hz IMU); the oldest go first.
const MAX_SAMPLES: usize = 2048;
/// A gap between IMU samples longer than this covers nothing, ns.
const MAX_GAP_NS: i64 = 100_000_000;

/// What the CoM estimator needs to know of the gait and the solver at the moment.
#[derive(Debug, Clone, Copy)]
pub struct GaitContext<'a> {
    /// The robot file's geometry.
    pub geo: &'a Geometry,
    /// Half stride, s (0 standing).
    pub half_stride_s: f64,
    /// `adaptive-balance-spine` is running.
    pub active: bool,
    /// `(l_f, l_h)` at mid-stance.
    pub mid_stance: (f64, f64),
    /// Signed `R(t_b)` per diagonal in use.
    pub r_tb: [f64; 2],
}

#[derive(Debug, Clone, Default)]
pub struct Feedback {
    imu: BTreeMap<i64, f64>,
    spine: BTreeMap<i64, f64>,
    /// Our own spine commands (stamp, value), oldest first.
    commands: VecDeque<(i64, f64)>,
    /// Gait states (stamp, unwrapped phase), oldest first.
    gait: VecDeque<(i64, f64)>,
    last_imu: Option<i64>,
    last_spine: Option<(i64, f64)>,
    /// Samples that came too late, or were not finite.
    pub dropped: u64,
}

fn bounded_insert(map: &mut BTreeMap<i64, f64>, t: i64, v: f64) {
    map.insert(t, v);
    while map.len() > MAX_SAMPLES {
        map.pop_first();
    }
}

impl Feedback {
    pub fn new() -> Self {
        Self::default()
    }

    /// A roll sample (REP-103, rad).
    pub fn on_imu(&mut self, stamp: Time, roll: f64) {
        let t = stamp.to_nanos();
        if !roll.is_finite() || self.last_imu.is_some_and(|l| t <= l) {
            self.dropped += 1;
            return;
        }
        bounded_insert(&mut self.imu, t, roll);
    }

    /// A measured spine position (rad).
    pub fn on_spine(&mut self, stamp: Time, position: f64) {
        let t = stamp.to_nanos();
        if !position.is_finite() || self.last_spine.is_some_and(|(l, _)| t <= l) {
            self.dropped += 1;
            return;
        }
        bounded_insert(&mut self.spine, t, position);
    }

    /// Our own spine command, as published.
    pub fn on_command(&mut self, stamp: Time, value: f64) {
        self.commands.push_back((stamp.to_nanos(), value));
        while self.commands.len() > MAX_SAMPLES {
            self.commands.pop_front();
        }
    }

    /// A gait state's stamp and unwrapped phase.
    pub fn on_gait(&mut self, stamp: Time, phase: f64) {
        self.gait.push_back((stamp.to_nanos(), phase));
        while self.gait.len() > MAX_SAMPLES {
            self.gait.pop_front();
        }
    }

    /// The gait phase at `t`, interpolated between the gait states around it.
    fn phase_at(&self, t: i64) -> Option<f64> {
        let k = self.gait.partition_point(|&(s, _)| s <= t);
        let (t0, p0) = *self.gait.get(k.checked_sub(1)?)?;
        let Some(&(t1, p1)) = self.gait.get(k) else {
            return (t == t0).then_some(p0);
        };
        if t1 <= t0 || p1 < p0 {
            return Some(p0);
        }
        Some(p0 + (p1 - p0) * (t - t0) as f64 / (t1 - t0) as f64)
    }

    /// The command in force at `t`.
    fn command_at(&self, t: i64) -> Option<f64> {
        let k = self.commands.partition_point(|&(s, _)| s <= t);
        self.commands.get(k.checked_sub(1)?).map(|&(_, v)| v)
    }

    /// Hands every sample stamped at or before `now - HOLD_NS` to `adaptive`, oldest
    /// first; true when the CoM estimate moved.
    pub fn drain(&mut self, now: Time, adaptive: &mut Adaptive, ctx: &GaitContext) -> bool {
        let until = now.to_nanos() - HOLD_NS;
        let cfg = adaptive.cfg;
        while let Some((&t, &a)) = self.spine.first_key_value()
            && t <= until
        {
            self.spine.pop_first();
            if let Some((t0, a0)) = self.last_spine
                && ctx.active
                && let Some(c) = self.command_at(t0)
            {
                adaptive.lag.observe(&cfg, c, a0, a, (t - t0) as f64 * 1e-9);
            }
            self.last_spine = Some((t, a));
        }
        let mut moved = false;
        while let Some((&t, &roll)) = self.imu.first_key_value()
            && t <= until
        {
            self.imu.pop_first();
            let dt = match self.last_imu {
                Some(l) if t - l <= MAX_GAP_NS => (t - l) as f64 * 1e-9,
                _ => 0.0,
            };
            self.last_imu = Some(t);
            let Some(phase) = self.phase_at(t) else {
                continue;
            };
            moved |= adaptive.com.observe(
                &cfg,
                ctx.geo,
                phase,
                roll,
                dt,
                ctx.half_stride_s,
                ctx.active,
                ctx.mid_stance,
                ctx.r_tb,
            );
        }
        // Keep what the next samples can still need.
        let keep_from = self.last_spine.map_or(until, |(t, _)| t.min(until));
        while self.commands.len() > 1 && self.commands[1].0 <= keep_from {
            self.commands.pop_front();
        }
        let keep_gait = self.last_imu.map_or(until, |t| t.min(until));
        while self.gait.len() > 2 && self.gait[1].0 <= keep_gait {
            self.gait.pop_front();
        }
        moved
    }
}

/// Roll (rad, REP-103) of a unit quaternion.
pub fn roll_of(x: f64, y: f64, z: f64, w: f64) -> f64 {
    (2.0 * (w * x + y * z)).atan2(1.0 - 2.0 * (x * x + y * y))
}
