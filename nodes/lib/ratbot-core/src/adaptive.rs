//! Beyond the paper: the adaptive balance-spine controller's two estimators and its lead.
//!
//! The paper's balance-spine is feed-forward: it aims the commanded flexion at `R(t_b)`,
//! solved from the robot file's CoM. Two things stand between that and a balanced robot:
//! the spine servo lags its command, and the real CoM is not the file's. This module adds,
//! each switchable:
//!
//! - **Lag compensation.** The servo is taken as first order, `a' = (c - a) / tau`. Its
//!   inverse, `c = d + tau d'`, makes the actual flexion `a` follow the planned `d`. `d'`
//!   is the plan's own slope over the last few ms (no differentiation of measured data),
//!   so the command stays continuous where the plan's slope jumps (at every mid-stance,
//!   `k1 -> k2`). `tau` is estimated online by least squares on
//!   `(a_k - a_{k-1}) / dt = (c - a_{k-1}) / tau` over the measured spine positions, with
//!   exponential forgetting ([`LagEstimator`]): one division per sample, no window to keep,
//!   and samples inside the servo's deadband (which say nothing about `tau`) left out.
//! - **CoM estimation.** Over each half stride the body's mean roll says on which side of
//!   the support line the CoM stayed. The estimate moves along the support line's normal
//!   by a gain times that mean roll ([`ComEstimator`]); the two diagonals' normals differ,
//!   so alternating half strides correct both `cx` and `cy` (a Kaczmarz iteration). It
//!   converges to the CoM that gives zero mean roll per half stride: the effective CoM,
//!   the file's plus whatever the dynamics add. Bounded inside the body, frozen while the
//!   IMU is stale or the robot stands.
//!
//! Everything here is a pure step: values and time steps in, state out, no clock.

use nalgebra::{Point2, Vector2};
use serde::{Deserialize, Serialize};

use crate::geometry::{Diagonal, Geometry, footholds};
use crate::spine::SpineOutput;

/// The horizon of the plan's backward slope in the lead, s: short against the lag
/// (33 ms), long against a control step (2-5 ms).
pub const LEAD_HORIZON: f64 = 0.008;

/// Settings of the adaptive controller; each part can be switched off for comparisons.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct AdaptiveConfig {
    /// Lead the command by the estimated servo lag.
    pub lag_compensation: bool,
    /// Correct the CoM from the IMU.
    pub com_estimation: bool,
    /// The servo lag before any estimate, s (robot file `spine.servo_lag`).
    pub default_lag: f64,
    /// Largest lag the estimate may take, s.
    pub max_lag: f64,
    /// Forgetting factor per servo sample (0.998: a memory of about 500 samples).
    pub lag_forgetting: f64,
    /// Command-minus-position below which a sample says nothing (servo deadband), rad.
    pub lag_min_error: f64,
    /// CoM correction per radian of mean half-stride roll, m/rad.
    pub com_gain: f64,
    /// How far inside the body's edges the estimate stays, m.
    pub com_margin: f64,
    /// Most the estimate moves in one half stride, m: its balance targets, and with them
    /// the command's slope, change by a bounded amount.
    pub com_max_step: f64,
    /// How far from the robot file's CoM the estimate may go, m (a trust region: the
    /// file is wrong by a battery or a cable, not by the body's length).
    pub com_max_offset: f64,
    /// The estimate moves only at stride frequencies up to this, Hz. Mean roll over a half
    /// stride follows the CoM's side of the support line only well below the body's tilt
    /// mode (2.1 Hz in ratbot-sim's reduced model); above it the roll lags the forcing by
    /// more than a quarter period and the sign of the relation flips. The CoM is a
    /// property of the robot, so the estimate made at a slow trot is kept for fast ones.
    pub com_max_stride_frequency: f64,
    /// A half stride counts only if the IMU covered this share of it.
    pub min_coverage: f64,
    /// How fast the lead fades in and out when the controller is switched, 1/s.
    pub lead_slew: f64,
}

impl Default for AdaptiveConfig {
    fn default() -> Self {
        Self {
            lag_compensation: true,
            com_estimation: true,
            default_lag: 0.033,
            max_lag: 0.2,
            lag_forgetting: 0.998,
            lag_min_error: 0.01,
            com_gain: 0.1,
            com_margin: 0.005,
            com_max_offset: 0.02,
            com_max_step: 0.002,
            com_max_stride_frequency: 1.5,
            min_coverage: 0.8,
            lead_slew: 2.0,
        }
    }
}

/// Least-squares estimate of a first-order servo's time constant.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LagEstimator {
    sxy: f64,
    syy: f64,
    samples: u64,
}

impl LagEstimator {
    pub fn new() -> Self {
        Self {
            sxy: 0.0,
            syy: 0.0,
            samples: 0,
        }
    }

    /// One measured interval: `command` in force over it, the position `before` and
    /// `after` it, `dt` s long.
    pub fn observe(
        &mut self,
        cfg: &AdaptiveConfig,
        command: f64,
        before: f64,
        after: f64,
        dt: f64,
    ) {
        let x = command - before;
        if !(dt > 0.0 && dt < 0.1 && x.is_finite() && after.is_finite())
            || x.abs() < cfg.lag_min_error
        {
            return;
        }
        let y = (after - before) / dt;
        // Regress x on y: tau = sum(x y) / sum(y y) minimises the error in x = tau y.
        let l = cfg.lag_forgetting;
        self.sxy = l * self.sxy + x * y;
        self.syy = l * self.syy + y * y;
        self.samples += 1;
    }

    /// The estimate, s; the default until enough samples came.
    pub fn lag(&self, cfg: &AdaptiveConfig) -> f64 {
        if self.samples < 50 || self.syy <= 0.0 {
            return cfg.default_lag;
        }
        (self.sxy / self.syy).clamp(0.0, cfg.max_lag)
    }

    pub fn samples(&self) -> u64 {
        self.samples
    }
}

impl Default for LagEstimator {
    fn default() -> Self {
        Self::new()
    }
}

/// Why the CoM estimate did not move at a half stride's end.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Frozen {
    /// Updating.
    No,
    /// Switched off, or another controller is running.
    Off,
    /// The robot stands.
    Standing,
    /// The stride is too fast for the roll to say where the CoM is.
    TooFast,
    /// Too few IMU samples over the half stride.
    ImuStale,
}

/// The CoM offset from the robot file's, in the paper frame (x forward, +y right), m.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ComEstimator {
    offset: Vector2<f64>,
    half: Option<i64>,
    roll_dt: f64,
    covered: f64,
    updates: u64,
    frozen: Frozen,
}

impl ComEstimator {
    pub fn new() -> Self {
        Self {
            offset: Vector2::zeros(),
            half: None,
            roll_dt: 0.0,
            covered: 0.0,
            updates: 0,
            frozen: Frozen::Off,
        }
    }

    pub fn offset(&self) -> Vector2<f64> {
        self.offset
    }
    pub fn updates(&self) -> u64 {
        self.updates
    }
    pub fn frozen(&self) -> Frozen {
        self.frozen
    }

    /// One IMU roll sample (REP-103: positive = right side down) at unwrapped gait phase
    /// `gait_phase`, covering `dt` s. At the end of each half stride the estimate moves.
    /// `half_stride_s` is the half stride's duration (0 = standing); `enabled` is false
    /// while another controller runs; `geo` is the file's geometry and `r_tb` the signed
    /// mid-stance flexions in use.
    #[allow(clippy::too_many_arguments)]
    pub fn observe(
        &mut self,
        cfg: &AdaptiveConfig,
        geo: &Geometry,
        gait_phase: f64,
        roll: f64,
        dt: f64,
        half_stride_s: f64,
        enabled: bool,
        mid_stance: (f64, f64),
        r_tb: [f64; 2],
    ) -> bool {
        if !(gait_phase.is_finite() && roll.is_finite() && dt.is_finite() && dt >= 0.0) {
            return false;
        }
        let half = (gait_phase * 2.0).floor() as i64;
        let mut moved = false;
        if let Some(h) = self.half
            && h != half
        {
            self.frozen = if !(enabled && cfg.com_estimation) {
                Frozen::Off
            } else if half_stride_s.is_nan() || half_stride_s <= 0.0 {
                Frozen::Standing
            } else if 0.5 / half_stride_s > cfg.com_max_stride_frequency {
                Frozen::TooFast
            } else if self.covered < cfg.min_coverage * half_stride_s || h + 1 != half {
                Frozen::ImuStale
            } else {
                Frozen::No
            };
            if self.frozen == Frozen::No {
                let mean_roll = self.roll_dt / self.covered;
                let d = Diagonal::of_half_stride(h.rem_euclid(2) as u64);
                let n = support_normal(geo, self.offset, d, mid_stance, r_tb[d.index()]);
                let step = cfg.com_gain * mean_roll;
                let step = step.clamp(-cfg.com_max_step, cfg.com_max_step);
                let mut next = self.offset + n * step;
                if next.norm() > cfg.com_max_offset {
                    next *= cfg.com_max_offset / next.norm();
                }
                self.offset = clamp_to_body(geo, next, cfg.com_margin);
                self.updates += 1;
                moved = true;
            }
            self.roll_dt = 0.0;
            self.covered = 0.0;
        }
        self.half = Some(half);
        self.roll_dt += roll * dt;
        self.covered += dt;
        moved
    }

    /// Back to the robot file's CoM.
    pub fn reset(&mut self) {
        *self = Self::new();
    }
}

impl Default for ComEstimator {
    fn default() -> Self {
        Self::new()
    }
}

/// The unit normal of the support line at mid-stance, pointing to where `dis` grows.
fn support_normal(
    geo: &Geometry,
    offset: Vector2<f64>,
    d: Diagonal,
    (l_f, l_h): (f64, f64),
    r: f64,
) -> Vector2<f64> {
    let g = with_offset(geo, offset);
    let f = footholds(&g, d, l_f, l_h, r);
    let (a, b) = (f.hind.y - f.fore.y, f.fore.x - f.hind.x);
    let n = Vector2::new(a, b);
    let norm = n.norm();
    if norm > 0.0 {
        n / norm
    } else {
        Vector2::zeros()
    }
}

/// `geo` with its CoM moved by `offset`.
pub fn with_offset(geo: &Geometry, offset: Vector2<f64>) -> Geometry {
    Geometry {
        com: Point2::from(geo.com.coords + offset),
        ..*geo
    }
}

/// Keeps the CoM between the hips and the shoulders and between the legs.
fn clamp_to_body(geo: &Geometry, offset: Vector2<f64>, margin: f64) -> Vector2<f64> {
    let hips_x = -(geo.l_b + geo.l_s);
    let half_width = geo.l_fh.min(geo.l_hh);
    let cx = (geo.com.x + offset.x).clamp(hips_x + margin, -margin);
    let cy = (geo.com.y + offset.y).clamp(-half_width + margin, half_width - margin);
    Vector2::new(cx - geo.com.x, cy - geo.com.y)
}

/// The adaptive part of `adaptive-balance-spine`: the two estimators and the lead.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Adaptive {
    pub cfg: AdaptiveConfig,
    pub lag: LagEstimator,
    pub com: ComEstimator,
    /// How much of the lead is in effect, 0..1 (fades when the controller is switched).
    lead_weight: f64,
    plan: PlanHistory,
}

/// The plan's last values over [`LEAD_HORIZON`], for its backward slope.
#[derive(Debug, Clone, Copy, PartialEq)]
struct PlanHistory {
    /// (age s, value) newest first.
    samples: [(f64, f64); 16],
    len: usize,
}

impl PlanHistory {
    fn new() -> Self {
        Self {
            samples: [(0.0, 0.0); 16],
            len: 0,
        }
    }
    /// Adds the plan's value after `dt`; returns its slope over the horizon (0 at first).
    fn push(&mut self, dt: f64, value: f64) -> f64 {
        for s in &mut self.samples[..self.len] {
            s.0 += dt;
        }
        // Keep one sample at or past the horizon, drop the older ones.
        if let Some(k) = self.samples[..self.len]
            .iter()
            .position(|s| s.0 >= LEAD_HORIZON)
        {
            self.len = k + 1;
        }
        self.len = (self.len + 1).min(self.samples.len());
        self.samples.copy_within(0..self.len - 1, 1);
        self.samples[0] = (0.0, value);
        let (age, old) = self.samples[self.len - 1];
        if age > 0.0 { (value - old) / age } else { 0.0 }
    }
}

impl Adaptive {
    pub fn new(cfg: AdaptiveConfig) -> Self {
        Self {
            cfg,
            lag: LagEstimator::new(),
            com: ComEstimator::new(),
            lead_weight: 0.0,
            plan: PlanHistory::new(),
        }
    }

    /// The commanded flexion: the phase law's `out.flexion` plus `tau d'`, with `d'` the
    /// plan's slope over the last [`LEAD_HORIZON`] (a backward difference of the plan's
    /// own values, no measured data): exact up to each mid-stance, where the plan's slope
    /// jumps (`k1 -> k2`), and continuous after it. The lead fades in while `active` (and
    /// lag compensation is on) and out otherwise at `lead_slew`, so switching never makes
    /// `R` jump.
    pub fn command(&mut self, out: &SpineOutput, active: bool, dt: f64) -> f64 {
        let dt = if dt.is_finite() { dt.max(0.0) } else { 0.0 };
        let slope = self.plan.push(dt, out.flexion);
        let want = if active && self.cfg.lag_compensation {
            1.0
        } else {
            0.0
        };
        let max = self.cfg.lead_slew * dt;
        self.lead_weight += (want - self.lead_weight).clamp(-max, max);
        if self.lead_weight == 0.0 {
            return out.flexion;
        }
        let lead = self.lag.lag(&self.cfg) * slope;
        if lead.is_finite() {
            out.flexion + self.lead_weight * lead
        } else {
            out.flexion
        }
    }

    pub fn lead_weight(&self) -> f64 {
        self.lead_weight
    }

    /// The geometry the balance solver should use: the file's, with the estimated CoM.
    pub fn geometry(&self, file: &Geometry) -> Geometry {
        with_offset(file, self.com.offset())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::robot::RobotDescription;

    #[test]
    fn lag_estimate_converges_on_a_first_order_servo() {
        let cfg = AdaptiveConfig::default();
        let mut est = LagEstimator::new();
        let tau = 0.045;
        let (mut a, dt) = (0.0f64, 0.002);
        for k in 0..5000 {
            let c = 0.3 * (std::f64::consts::TAU * 2.0 * k as f64 * dt).cos();
            let next = a + (c - a) * (1.0 - (-dt / tau).exp());
            est.observe(&cfg, c, a, next, dt);
            a = next;
        }
        let got = est.lag(&cfg);
        // Exact discretisation of a first-order lag: (1 - e^(-dt/tau)) / dt = 1 / tau_eff.
        let tau_eff = dt / (1.0 - (-dt / tau).exp());
        assert!((got - tau_eff).abs() < 1e-6, "{got} vs {tau_eff}");
    }

    #[test]
    fn lag_estimate_stays_bounded_on_noise() {
        let cfg = AdaptiveConfig::default();
        let mut est = LagEstimator::new();
        let mut s = 12345u64;
        for _ in 0..10_000 {
            s = s
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            let u = |s: u64| (s >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
            est.observe(
                &cfg,
                u(s),
                u(s.rotate_left(17)),
                u(s.rotate_left(31)),
                0.002,
            );
            let l = est.lag(&cfg);
            assert!((0.0..=cfg.max_lag).contains(&l), "{l}");
        }
    }

    #[test]
    fn com_estimate_stays_in_the_body_and_freezes_without_imu() {
        let robot = RobotDescription::rat();
        let geo = robot.geometry();
        let cfg = AdaptiveConfig {
            com_gain: 1.0,
            ..AdaptiveConfig::default()
        };
        let mut est = ComEstimator::new();
        // A huge constant roll: the estimate runs to the body's edge and stops there.
        for k in 0..20_000 {
            let p = k as f64 * 0.001;
            est.observe(
                &cfg,
                &geo,
                p,
                0.5,
                0.002,
                0.5,
                true,
                (0.0, 0.0),
                [0.18, -0.18],
            );
        }
        let c = geo.com.coords + est.offset();
        assert!(c.x < 0.0 && c.x > -(geo.l_b + geo.l_s), "{c:?}");
        assert!(c.y.abs() < geo.l_fh.min(geo.l_hh), "{c:?}");
        assert!(est.offset().norm() <= cfg.com_max_offset + 1e-12);
        // Too fast a trot: the estimate holds.
        let held = est.offset();
        for k in 0..2000 {
            est.observe(
                &cfg,
                &geo,
                50.0 + k as f64 * 0.004,
                -0.5,
                0.002,
                0.25,
                true,
                (0.0, 0.0),
                [0.18, -0.18],
            );
        }
        assert_eq!((est.offset(), est.frozen()), (held, Frozen::TooFast));
        // An IMU dropout: half strides with too few samples do not move it.
        let before = est.offset();
        for k in 0..200 {
            let p = 100.0 + k as f64 * 0.05;
            est.observe(
                &cfg,
                &geo,
                p,
                -0.5,
                0.002,
                0.5,
                true,
                (0.0, 0.0),
                [0.18, -0.18],
            );
        }
        assert_eq!(est.offset(), before);
        assert_eq!(est.frozen(), Frozen::ImuStale);
        // Standing: frozen.
        let mut e2 = ComEstimator::new();
        for k in 0..2000 {
            e2.observe(
                &cfg,
                &geo,
                k as f64 * 0.001,
                0.5,
                0.002,
                0.0,
                true,
                (0.0, 0.0),
                [0.0, 0.0],
            );
        }
        assert_eq!(e2.offset(), Vector2::zeros());
        assert_eq!(e2.frozen(), Frozen::Standing);
    }

    #[test]
    fn com_estimate_converges_on_a_synthetic_roll() {
        // The synthetic robot rolls in proportion to the true dis at mid-stance, which
        // is n . (c_true - c_est) on each diagonal.
        let robot = RobotDescription::rat();
        let geo = robot.geometry();
        let cfg = AdaptiveConfig::default();
        let truth = Vector2::new(-0.01, 0.005);
        let mut est = ComEstimator::new();
        let r_tb = [0.18, -0.18];
        let (dt, half_s) = (0.002, 0.5);
        let mut p = 0.0;
        for _ in 0..400 {
            let half = (p * 2.0f64).floor() as i64;
            let d = Diagonal::of_half_stride(half.rem_euclid(2) as u64);
            let n = support_normal(&geo, est.offset(), d, (0.0, 0.0), r_tb[d.index()]);
            // About the reduced model's sensitivity: 2 deg of mean roll per 5 mm of dis.
            let roll = n.dot(&(truth - est.offset())) / 0.14;
            for _ in 0..250 {
                est.observe(&cfg, &geo, p, roll, dt, half_s, true, (0.0, 0.0), r_tb);
                p += dt / (2.0 * half_s);
            }
        }
        let err = (est.offset() - truth).norm();
        assert!(err < 2e-4, "estimate {:?}, truth {truth:?}", est.offset());
    }
}
