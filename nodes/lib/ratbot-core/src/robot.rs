//! Robot description: geometry, legs, gait defaults and spine settings, loaded from TOML.
//!
//! Every value is checked after parsing; a refusal names the field (`body.l_S`, ...).

use std::path::Path;

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use crate::geometry::Geometry;
use crate::leg::{KneeDirection, LegLinks};

/// The checked-in description of the rat robot.
pub const DEFAULT_ROBOT_TOML: &str = include_str!("../config/rat_robot.toml");

/// Why a robot description was refused.
#[derive(Debug, thiserror::Error)]
pub enum RobotError {
    #[error("cannot read robot description {path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// Syntax errors, missing and unknown fields; toml's message names the field.
    #[error("robot description does not parse: {0}")]
    Parse(String),
    #[error("robot description field `{field}`: {reason}")]
    Invalid { field: &'static str, reason: String },
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotDescription {
    pub body: BodyConfig,
    pub legs: LegsConfig,
    pub gait: GaitConfig,
    pub spine: SpineConfig,
    /// The MuJoCo twin's physical parameters (masses, servos, spine stiffness, contact),
    /// read and checked by `ratbot-twin`; the kinematic model does not use them.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub twin: Option<toml::Table>,
}

/// The paper's constants of the robot (Fig. 3), in its frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodyConfig {
    #[serde(rename = "l_S")]
    pub l_s: f64,
    #[serde(rename = "l_HH")]
    pub l_hh: f64,
    #[serde(rename = "l_FH")]
    pub l_fh: f64,
    #[serde(rename = "l_B")]
    pub l_b: f64,
    pub cx: f64,
    pub cy: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LegsConfig {
    pub fore_thigh: f64,
    pub fore_shank: f64,
    pub hind_thigh: f64,
    pub hind_shank: f64,
    pub fore_knee: KneeDirection,
    pub hind_knee: KneeDirection,
    pub hip_limits: [f64; 2],
    pub fore_knee_limits: [f64; 2],
    pub hind_knee_limits: [f64; 2],
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitConfig {
    pub stride_length: f64,
    pub foot_lift: f64,
    pub stance_height: f64,
    pub fore_neutral_x: f64,
    pub hind_neutral_x: f64,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SpineConfig {
    pub alpha: f64,
    pub limits: [f64; 2],
    pub phi: f64,
    pub amplitude_rate: f64,
    /// The spine servo's lag (first-order time constant), s: where the adaptive
    /// controller's estimate starts.
    #[serde(default = "default_servo_lag")]
    pub servo_lag: f64,
}

fn default_servo_lag() -> f64 {
    1.0 / 30.0
}

impl RobotDescription {
    /// The checked-in rat robot.
    pub fn rat() -> Self {
        // The embedded file is validated by a unit test, so this cannot fail at run time.
        Self::from_toml_str(DEFAULT_ROBOT_TOML).expect("checked-in robot description is valid")
    }

    /// The description in `path`, or the checked-in rat robot without one.
    pub fn load(path: Option<&Path>) -> Result<Self, RobotError> {
        match path {
            Some(p) => Self::from_file(p),
            None => Ok(Self::rat()),
        }
    }

    pub fn from_toml_str(text: &str) -> Result<Self, RobotError> {
        let robot: Self = toml::from_str(text).map_err(|e| RobotError::Parse(e.to_string()))?;
        robot.validate()?;
        Ok(robot)
    }

    pub fn from_file(path: &Path) -> Result<Self, RobotError> {
        let text = std::fs::read_to_string(path).map_err(|source| RobotError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Self::from_toml_str(&text)
    }

    pub fn geometry(&self) -> Geometry {
        let b = &self.body;
        Geometry {
            l_s: b.l_s,
            l_hh: b.l_hh,
            l_fh: b.l_fh,
            l_b: b.l_b,
            com: Point2::new(b.cx, b.cy),
        }
    }

    pub fn fore_links(&self) -> LegLinks {
        LegLinks {
            thigh: self.legs.fore_thigh,
            shank: self.legs.fore_shank,
            knee: self.legs.fore_knee,
            hip_limits: self.legs.hip_limits,
            knee_limits: self.legs.fore_knee_limits,
        }
    }

    pub fn hind_links(&self) -> LegLinks {
        LegLinks {
            thigh: self.legs.hind_thigh,
            shank: self.legs.hind_shank,
            knee: self.legs.hind_knee,
            hip_limits: self.legs.hip_limits,
            knee_limits: self.legs.hind_knee_limits,
        }
    }

    /// Refuses NaN, negative and mutually inconsistent values, naming the field.
    pub fn validate(&self) -> Result<(), RobotError> {
        let b = &self.body;
        positive("body.l_S", b.l_s)?;
        non_negative("body.l_HH", b.l_hh)?;
        non_negative("body.l_FH", b.l_fh)?;
        non_negative("body.l_B", b.l_b)?;
        finite("body.cx", b.cx)?;
        finite("body.cy", b.cy)?;
        let hips_x = -(b.l_b + b.l_s);
        if !(hips_x < b.cx && b.cx < 0.0) {
            return invalid(
                "body.cx",
                format!(
                    "the CoM must lie between the hips (x = {hips_x}) and the shoulders (x = 0), got {}",
                    b.cx
                ),
            );
        }
        let half_width = b.l_hh.max(b.l_fh);
        if b.cy.abs() >= half_width {
            return invalid(
                "body.cy",
                format!(
                    "the CoM must lie between the left and right legs (|cy| < {half_width}), got {}",
                    b.cy
                ),
            );
        }

        let l = &self.legs;
        positive("legs.fore_thigh", l.fore_thigh)?;
        positive("legs.fore_shank", l.fore_shank)?;
        positive("legs.hind_thigh", l.hind_thigh)?;
        positive("legs.hind_shank", l.hind_shank)?;
        limits("legs.hip_limits", l.hip_limits)?;
        limits("legs.fore_knee_limits", l.fore_knee_limits)?;
        limits("legs.hind_knee_limits", l.hind_knee_limits)?;

        let g = &self.gait;
        positive("gait.stride_length", g.stride_length)?;
        non_negative("gait.foot_lift", g.foot_lift)?;
        positive("gait.stance_height", g.stance_height)?;
        finite("gait.fore_neutral_x", g.fore_neutral_x)?;
        finite("gait.hind_neutral_x", g.hind_neutral_x)?;
        if g.foot_lift >= g.stance_height {
            return invalid(
                "gait.foot_lift",
                format!(
                    "must be below gait.stance_height ({}), got {}",
                    g.stance_height, g.foot_lift
                ),
            );
        }

        let s = &self.spine;
        limits("spine.limits", s.limits)?;
        non_negative("spine.alpha", s.alpha)?;
        finite("spine.phi", s.phi)?;
        positive("spine.amplitude_rate", s.amplitude_rate)?;
        non_negative("spine.servo_lag", s.servo_lag)?;
        if s.servo_lag > 0.2 {
            return invalid(
                "spine.servo_lag",
                format!("must be at most 0.2 s, got {}", s.servo_lag),
            );
        }
        if s.alpha > s.limits[1] || -s.alpha < s.limits[0] {
            return invalid(
                "spine.alpha",
                format!(
                    "the spine swings to +-alpha, which must lie inside spine.limits {:?}, got {}",
                    s.limits, s.alpha
                ),
            );
        }
        if s.limits[0] < -std::f64::consts::FRAC_PI_2 || s.limits[1] > std::f64::consts::FRAC_PI_2 {
            return invalid(
                "spine.limits",
                format!("the model holds for R in [-pi/2, pi/2], got {:?}", s.limits),
            );
        }

        self.check_stride_reachable()
    }

    /// Every foot position of a default stride must be reachable within the joint limits.
    fn check_stride_reachable(&self) -> Result<(), RobotError> {
        let g = &self.gait;
        let legs = [
            ("legs.fore_*", self.fore_links(), g.fore_neutral_x),
            ("legs.hind_*", self.hind_links(), g.hind_neutral_x),
        ];
        const SAMPLES: usize = 64;
        for (field, links, neutral) in legs {
            for i in 0..=SAMPLES {
                let u = i as f64 / SAMPLES as f64;
                let (x, height) =
                    crate::trajectory::foot_trajectory(g.stride_length, g.foot_lift, u);
                let foot = Point2::new(neutral + x, -(g.stance_height - height));
                if let Err(e) = links.inverse(foot) {
                    return Err(RobotError::Invalid {
                        field,
                        reason: format!(
                            "the default stride (gait.stride_length {}, gait.foot_lift {}, gait.stance_height {}) is not reachable: {e}",
                            g.stride_length, g.foot_lift, g.stance_height
                        ),
                    });
                }
            }
        }
        Ok(())
    }
}

fn invalid<T>(field: &'static str, reason: String) -> Result<T, RobotError> {
    Err(RobotError::Invalid { field, reason })
}

fn finite(field: &'static str, v: f64) -> Result<(), RobotError> {
    if v.is_finite() {
        Ok(())
    } else {
        invalid(field, format!("must be a finite number, got {v}"))
    }
}

fn non_negative(field: &'static str, v: f64) -> Result<(), RobotError> {
    finite(field, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        invalid(field, format!("must not be negative, got {v}"))
    }
}

fn positive(field: &'static str, v: f64) -> Result<(), RobotError> {
    finite(field, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        invalid(field, format!("must be greater than zero, got {v}"))
    }
}

fn limits(field: &'static str, [lo, hi]: [f64; 2]) -> Result<(), RobotError> {
    finite(field, lo)?;
    finite(field, hi)?;
    if lo < hi {
        Ok(())
    } else {
        invalid(
            field,
            format!("needs [min, max] with min < max, got [{lo}, {hi}]"),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn refused(edit: impl Fn(&str) -> String) -> String {
        let text = edit(DEFAULT_ROBOT_TOML);
        match RobotDescription::from_toml_str(&text) {
            Ok(_) => panic!("accepted a bad description:\n{text}"),
            Err(e) => e.to_string(),
        }
    }

    #[test]
    fn default_description_is_valid() {
        RobotDescription::from_toml_str(DEFAULT_ROBOT_TOML).unwrap();
    }

    #[test]
    fn missing_field_is_named() {
        let msg = refused(|t| t.replace("l_S = 0.075\n", ""));
        assert!(msg.contains("l_S"), "{msg}");
    }

    #[test]
    fn negative_field_is_named() {
        let msg = refused(|t| t.replace("l_HH = 0.035", "l_HH = -0.035"));
        assert!(
            msg.contains("body.l_HH") && msg.contains("negative"),
            "{msg}"
        );
    }

    #[test]
    fn nan_field_is_named() {
        let msg = refused(|t| t.replace("cx = -0.050", "cx = nan"));
        assert!(msg.contains("body.cx") && msg.contains("finite"), "{msg}");
    }

    #[test]
    fn com_outside_body_is_refused() {
        let msg = refused(|t| t.replace("cx = -0.050", "cx = -0.2"));
        assert!(msg.contains("body.cx"), "{msg}");
    }

    #[test]
    fn alpha_beyond_spine_limits_is_refused() {
        let msg = refused(|t| t.replace("alpha = 0.3", "alpha = 0.9"));
        assert!(msg.contains("spine.alpha"), "{msg}");
    }

    #[test]
    fn unreachable_stride_is_refused() {
        let msg = refused(|t| t.replace("stride_length = 0.04", "stride_length = 0.2"));
        assert!(
            msg.contains("legs.fore_*") && msg.contains("stride"),
            "{msg}"
        );
    }

    #[test]
    fn swapped_limits_are_refused() {
        let msg = refused(|t| t.replace("hip_limits = [-1.4, 1.4]", "hip_limits = [1.4, -1.4]"));
        assert!(msg.contains("legs.hip_limits"), "{msg}");
    }

    #[test]
    fn unknown_field_is_named() {
        let msg = refused(|t| t.replace("cy = 0.0", "cy = 0.0\ncz = 0.0"));
        assert!(msg.contains("cz"), "{msg}");
    }

    #[test]
    fn lift_above_height_is_refused() {
        let msg = refused(|t| t.replace("foot_lift = 0.012", "foot_lift = 0.06"));
        assert!(msg.contains("gait.foot_lift"), "{msg}");
    }
}
