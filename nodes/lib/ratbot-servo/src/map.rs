//! The servo map file: which servo drives which joint, and how radians become ticks.
//!
//! ```toml
//! [bus]
//! port = "/dev/ttyUSB0"
//! baud = 1000000
//! return_delay_us = 0
//!
//! [[joint]]
//! name = "lf_hip"
//! id = 1
//! model = "xl330-m288"
//! zero_ticks = 2048      # tick reading at 0 rad
//! direction = 1          # +1: +rad = +ticks; -1: mirrored mounting
//! min_rad = -1.0
//! max_rad = 1.0
//! ```

use std::{collections::HashSet, f64::consts::TAU, path::Path};

use serde::Deserialize;

use crate::{
    control_table::{MAX_ID, baud_code},
    models::{BridgeRegisters, Model},
};

/// Errors loading or validating a servo map.
#[derive(Debug, thiserror::Error)]
pub enum MapError {
    /// The file could not be read.
    #[error("cannot read servo map {path}: {source}")]
    Read {
        /// File.
        path: String,
        /// Cause.
        source: std::io::Error,
    },
    /// The file is not valid TOML of the expected shape.
    #[error("servo map {path} is malformed: {message}")]
    Parse {
        /// File.
        path: String,
        /// Parser message.
        message: String,
    },
    /// The content is inconsistent.
    #[error("servo map: {0}")]
    Invalid(String),
}

/// Bus settings.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BusConfig {
    /// Serial device, e.g. `/dev/ttyUSB0` or a `/dev/serial/by-id/...` link.
    pub port: String,
    /// Bit rate: one the servos support (57600 .. 4000000).
    #[serde(default = "default_baud")]
    pub baud: u32,
    /// Return Delay Time to set on every servo, microseconds (even, 0..508).
    #[serde(default)]
    pub return_delay_us: u32,
    /// Use Fast Sync Read for present positions (XL330 firmware 46+); falls back to Sync
    /// Read when the servos do not answer it.
    #[serde(default = "default_true")]
    pub fast_sync_read: bool,
    /// Slack added to every transaction's timeout, milliseconds. The timeout itself is
    /// derived from the bytes on the wire, the baud rate, the Return Delay Time and the USB
    /// latency timer ([`crate::wire::Timing`]); the ROBOTIS SDK adds 2 ms. `timeout_ms`, the
    /// name of the old fixed timeout, is read as this.
    #[serde(default = "default_timeout_slack_ms", alias = "timeout_ms")]
    pub timeout_slack_ms: u64,
}

fn default_baud() -> u32 {
    1_000_000
}
fn default_true() -> bool {
    true
}
fn default_timeout_slack_ms() -> u64 {
    2
}

/// One joint's servo.
#[derive(Debug, Clone, PartialEq)]
pub struct JointServo {
    /// Joint name as in `JointState.name`.
    pub name: String,
    /// Servo id on the bus.
    pub id: u8,
    /// Expected model.
    pub model: Model,
    /// Tick reading at 0 rad.
    pub zero_ticks: i32,
    /// +1 or -1.
    pub direction: i8,
    /// Lower joint limit, rad.
    pub min_rad: f64,
    /// Upper joint limit, rad.
    pub max_rad: f64,
}

impl JointServo {
    /// Radians per encoder pulse of this joint's model.
    fn rad_per_tick(&self) -> f64 {
        TAU / f64::from(self.model.table().ticks_per_rev)
    }
    /// Ticks for an angle (rounded, not clamped).
    pub fn rad_to_ticks(&self, rad: f64) -> i32 {
        let t = f64::from(self.zero_ticks) + f64::from(self.direction) * rad / self.rad_per_tick();
        // Saturating cast: a NaN never gets here (callers clamp first) and maps to 0.
        t.round() as i32
    }
    /// Angle for a tick reading.
    pub fn ticks_to_rad(&self, ticks: i32) -> f64 {
        f64::from(ticks - self.zero_ticks) * self.rad_per_tick() * f64::from(self.direction)
    }
    /// Clamps an angle to the joint limits; NaN becomes `None`.
    pub fn clamp(&self, rad: f64) -> Option<f64> {
        if rad.is_nan() {
            None
        } else {
            Some(rad.clamp(self.min_rad, self.max_rad))
        }
    }
    /// The joint limits in ticks, low first (direction may swap them).
    pub fn tick_limits(&self) -> (i32, i32) {
        let a = self.rad_to_ticks(self.min_rad);
        let b = self.rad_to_ticks(self.max_rad);
        (a.min(b), a.max(b))
    }
}

/// A validated servo map.
#[derive(Debug, Clone, PartialEq)]
pub struct ServoMap {
    /// Bus settings.
    pub bus: BusConfig,
    /// Joints in file order (the order of every sync packet).
    pub joints: Vec<JointServo>,
    /// Where the bridge's registers are: the same in every joint's model (one Sync Read or
    /// Sync Write addresses them all).
    pub registers: BridgeRegisters,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMap {
    bus: BusConfig,
    #[serde(rename = "joint", default)]
    joints: Vec<RawJoint>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawJoint {
    name: String,
    id: i64,
    model: String,
    #[serde(default = "default_zero")]
    zero_ticks: i64,
    #[serde(default = "default_direction")]
    direction: i64,
    min_rad: f64,
    max_rad: f64,
}

fn default_zero() -> i64 {
    2048
}
fn default_direction() -> i64 {
    1
}

impl ServoMap {
    /// Reads and validates a map file.
    pub fn load(path: &Path) -> Result<Self, MapError> {
        let text = std::fs::read_to_string(path).map_err(|source| MapError::Read {
            path: path.display().to_string(),
            source,
        })?;
        Self::parse(&text).map_err(|e| match e {
            MapError::Parse { message, .. } => MapError::Parse {
                path: path.display().to_string(),
                message,
            },
            other => other,
        })
    }

    /// Parses and validates map text.
    pub fn parse(text: &str) -> Result<Self, MapError> {
        let raw: RawMap = toml::from_str(text).map_err(|e| MapError::Parse {
            path: "<text>".into(),
            message: e.to_string(),
        })?;
        let bad = |m: String| Err(MapError::Invalid(m));
        if baud_code(raw.bus.baud).is_none() {
            return bad(format!(
                "bus.baud = {} is not a DYNAMIXEL X baud rate (9600, 57600, 115200, 1000000, 2000000, 3000000, 4000000, 4500000)",
                raw.bus.baud
            ));
        }
        if raw.bus.return_delay_us > 508 || !raw.bus.return_delay_us.is_multiple_of(2) {
            return bad(format!(
                "bus.return_delay_us = {} must be even and at most 508 (unit 2 us)",
                raw.bus.return_delay_us
            ));
        }
        if raw.bus.timeout_slack_ms == 0 || raw.bus.timeout_slack_ms > 100 {
            return bad(format!(
                "bus.timeout_slack_ms = {} must be 1..=100",
                raw.bus.timeout_slack_ms
            ));
        }
        if raw.joints.is_empty() {
            return bad("no [[joint]] entries".into());
        }
        let mut names = HashSet::new();
        let mut ids = HashSet::new();
        let mut joints = Vec::with_capacity(raw.joints.len());
        let mut registers: Option<(&str, BridgeRegisters)> = None;
        for j in raw.joints {
            let n = &j.name;
            if n.is_empty() {
                return bad("a joint has an empty name".into());
            }
            if !names.insert(n.clone()) {
                return bad(format!("joint {n} is listed twice"));
            }
            let id = match u8::try_from(j.id) {
                Ok(id) if id <= MAX_ID => id,
                _ => return bad(format!("joint {n}: id {} is not 0..=252", j.id)),
            };
            if !ids.insert(id) {
                return bad(format!("joint {n}: id {id} is used by another joint"));
            }
            let Some(model) = Model::parse(&j.model) else {
                return bad(format!(
                    "joint {n}: unknown model {:?} (known: {})",
                    j.model,
                    Model::known()
                ));
            };
            if j.baud_unsupported(model, raw.bus.baud) {
                return bad(format!(
                    "joint {n}: {} does not support {} bit/s",
                    model.name(),
                    raw.bus.baud
                ));
            }
            let (min_tick, max_tick) = model.position_range();
            let zero_ticks = match i32::try_from(j.zero_ticks) {
                Ok(z) if (min_tick..=max_tick).contains(&z) => z,
                _ => {
                    return bad(format!(
                        "joint {n}: zero_ticks {} is not {min_tick}..={max_tick}",
                        j.zero_ticks
                    ));
                }
            };
            let direction = match j.direction {
                1 => 1,
                -1 => -1,
                d => return bad(format!("joint {n}: direction {d} must be 1 or -1")),
            };
            if !(j.min_rad.is_finite() && j.max_rad.is_finite() && j.min_rad < j.max_rad) {
                return bad(format!(
                    "joint {n}: need finite min_rad < max_rad, got {} .. {}",
                    j.min_rad, j.max_rad
                ));
            }
            let js = JointServo {
                name: j.name.clone(),
                id,
                model,
                zero_ticks,
                direction,
                min_rad: j.min_rad,
                max_rad: j.max_rad,
            };
            let (lo, hi) = js.tick_limits();
            if lo < min_tick || hi > max_tick {
                return bad(format!(
                    "joint {n}: limits {} .. {} rad are ticks {lo} .. {hi}, outside the {min_tick}..={max_tick} of position mode; move zero_ticks or narrow the limits",
                    j.min_rad, j.max_rad
                ));
            }
            let regs = match BridgeRegisters::of(model.table()) {
                Ok(r) => r,
                Err(r) => {
                    return bad(format!(
                        "joint {n}: the {} table has no {r:?}, which the bridge needs",
                        model.name()
                    ));
                }
            };
            if let Some((first, _)) = registers.as_ref().filter(|(_, r)| *r != regs) {
                return bad(format!(
                    "joint {n}: {} keeps the bridge's registers elsewhere than {first}; one bus needs one layout",
                    model.name()
                ));
            }
            registers.get_or_insert((model.name(), regs));
            joints.push(js);
        }
        let Some((_, registers)) = registers else {
            return bad("no [[joint]] entries".into());
        };
        Ok(Self {
            bus: raw.bus,
            joints,
            registers,
        })
    }

    /// Index of a joint by name.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    /// Servo ids in map order.
    pub fn ids(&self) -> Vec<u8> {
        self.joints.iter().map(|j| j.id).collect()
    }
}

impl RawJoint {
    fn baud_unsupported(&self, model: Model, baud: u32) -> bool {
        baud_code(baud).is_none_or(|c| c > model.max_baud_code())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
[bus]
port = "/dev/ttyUSB0"
baud = 1000000
[[joint]]
name = "lf_hip"
id = 1
model = "xl330-m288"
min_rad = -1.0
max_rad = 1.0
[[joint]]
name = "lf_knee"
id = 2
model = "xl330-m288"
zero_ticks = 1024
direction = -1
min_rad = -0.5
max_rad = 1.5
"#;

    #[test]
    fn parses_and_converts() {
        let m = ServoMap::parse(GOOD).unwrap();
        assert_eq!(m.joints.len(), 2);
        assert_eq!(m.bus.return_delay_us, 0);
        assert!(m.bus.fast_sync_read);
        let hip = &m.joints[0];
        assert_eq!(hip.rad_to_ticks(0.0), 2048);
        assert_eq!(hip.rad_to_ticks(std::f64::consts::FRAC_PI_2), 3072);
        let knee = &m.joints[1];
        assert_eq!(knee.rad_to_ticks(std::f64::consts::FRAC_PI_2), 0);
        assert!((knee.ticks_to_rad(0) - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
        assert_eq!(knee.tick_limits(), (1024 - 978, 1024 + 326));
        assert_eq!(hip.clamp(2.0), Some(1.0));
        assert_eq!(hip.clamp(f64::NAN), None);
        assert_eq!(m.index_of("lf_knee"), Some(1));
        assert_eq!(m.ids(), vec![1, 2]);
    }

    #[test]
    fn ticks_round_trip() {
        let m = ServoMap::parse(GOOD).unwrap();
        for j in &m.joints {
            for t in 0..=4095 {
                assert_eq!(j.rad_to_ticks(j.ticks_to_rad(t)), t);
            }
        }
    }

    fn err(text: &str) -> String {
        ServoMap::parse(text).unwrap_err().to_string()
    }

    #[test]
    fn rejects_bad_maps() {
        assert!(err(&GOOD.replace("id = 2", "id = 1")).contains("lf_knee: id 1 is used"));
        assert!(err(&GOOD.replace("lf_knee", "lf_hip")).contains("lf_hip is listed twice"));
        assert!(err(&GOOD.replace("id = 2", "id = 253")).contains("not 0..=252"));
        assert!(err(&GOOD.replace("direction = -1", "direction = 2")).contains("1 or -1"));
        assert!(err(&GOOD.replace("baud = 1000000", "baud = 250000")).contains("baud"));
        assert!(
            err(&GOOD.replace("model = \"xl330-m288\"\nzero", "model = \"ax12\"\nzero"))
                .contains("unknown model")
        );
        assert!(
            err(&GOOD.replace("max_rad = 1.5", "max_rad = -0.6")).contains("min_rad < max_rad")
        );
        assert!(err(&GOOD.replace("max_rad = 1.5", "max_rad = 4.0")).contains("outside"));
        assert!(
            err(&GOOD.replace("baud = 1000000", "baud = 4500000")).contains("does not support")
        );
        assert!(err(&GOOD.replace("port =", "prot =")).contains("malformed"));
        assert!(err("[bus]\nport = \"x\"\n").contains("no [[joint]]"));
    }
}

#[cfg(test)]
mod shipped_map {
    #[test]
    fn the_shipped_servo_map_is_valid() {
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("config/servo_map.toml");
        let m = super::ServoMap::load(&p).unwrap();
        assert_eq!(m.joints.len(), 9);
        assert_eq!(m.ids(), (1..=9).collect::<Vec<u8>>());
    }
}
