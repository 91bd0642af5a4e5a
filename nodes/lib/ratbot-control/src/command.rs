//! Checking a `GaitCommand` before anything acts on it.
//!
//! Both nodes run the same check, so they refuse the same commands and keep the same
//! last valid gait.

use ratbot_core::{ControllerKind, RobotDescription};
use ratbot_msgs::ratbot::GaitCommand;

/// What a command may ask for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandLimits {
    /// Hz; default 5.
    pub max_stride_frequency: f64,
    /// `[min, max]` of `spine_amplitude`, rad.
    pub amplitude_range: [f64; 2],
}

impl CommandLimits {
    pub const DEFAULT_MAX_STRIDE_FREQUENCY: f64 = 5.0;

    /// Amplitudes from 0 up to what the spine's limits allow on both sides.
    pub fn for_robot(robot: &RobotDescription) -> Self {
        let [lo, hi] = robot.spine.limits;
        CommandLimits {
            max_stride_frequency: Self::DEFAULT_MAX_STRIDE_FREQUENCY,
            amplitude_range: [0.0, hi.min(-lo).max(0.0)],
        }
    }
}

/// A command that passed the checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidCommand {
    pub stride_frequency: f64,
    pub controller: ControllerKind,
    pub amplitude: f64,
}

impl ValidCommand {
    pub fn to_msg(self) -> GaitCommand {
        GaitCommand {
            stride_frequency: self.stride_frequency,
            controller: self.controller.code(),
            spine_amplitude: self.amplitude,
        }
    }
}

/// Why a command was refused; the text names the field and the allowed range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CommandRefusal {
    #[error("stride_frequency {0} is not a finite number")]
    FrequencyNotFinite(f64),
    #[error("stride_frequency {got} Hz is outside [0, {max}] Hz")]
    FrequencyOutOfRange { got: f64, max: f64 },
    #[error(
        "controller {0} is unknown (NON_SPINE=0, SPINE=1, BALANCE_SPINE=2, ADAPTIVE_BALANCE_SPINE=3)"
    )]
    UnknownController(u8),
    #[error("spine_amplitude {0} is not a finite number")]
    AmplitudeNotFinite(f64),
    #[error("spine_amplitude {got} rad is outside [{min}, {max}] rad")]
    AmplitudeOutOfRange { got: f64, min: f64, max: f64 },
}

impl CommandRefusal {
    /// The message field the refusal is about.
    pub fn field(&self) -> &'static str {
        match self {
            CommandRefusal::FrequencyNotFinite(_) | CommandRefusal::FrequencyOutOfRange { .. } => {
                "stride_frequency"
            }
            CommandRefusal::UnknownController(_) => "controller",
            CommandRefusal::AmplitudeNotFinite(_) | CommandRefusal::AmplitudeOutOfRange { .. } => {
                "spine_amplitude"
            }
        }
    }
}

/// Checks every field of `cmd`.
pub fn validate(cmd: &GaitCommand, limits: &CommandLimits) -> Result<ValidCommand, CommandRefusal> {
    let f = cmd.stride_frequency;
    if !f.is_finite() {
        return Err(CommandRefusal::FrequencyNotFinite(f));
    }
    if !(0.0..=limits.max_stride_frequency).contains(&f) {
        return Err(CommandRefusal::FrequencyOutOfRange {
            got: f,
            max: limits.max_stride_frequency,
        });
    }
    let controller = ControllerKind::from_code(cmd.controller)
        .ok_or(CommandRefusal::UnknownController(cmd.controller))?;
    let a = cmd.spine_amplitude;
    if !a.is_finite() {
        return Err(CommandRefusal::AmplitudeNotFinite(a));
    }
    let [min, max] = limits.amplitude_range;
    if !(min..=max).contains(&a) {
        return Err(CommandRefusal::AmplitudeOutOfRange { got: a, min, max });
    }
    Ok(ValidCommand {
        stride_frequency: f,
        controller,
        amplitude: a,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> CommandLimits {
        CommandLimits::for_robot(&RobotDescription::rat())
    }

    /// The core's controller codes are the `.msg` constants: one vocabulary on both sides.
    #[test]
    fn controller_codes_are_the_message_constants() {
        use ratbot_core::ControllerKind as K;
        use ratbot_msgs::ratbot::GaitCommand as C;
        let pairs = [
            (K::NonSpine, C::NON_SPINE),
            (K::Spine, C::SPINE),
            (K::BalanceSpine, C::BALANCE_SPINE),
            (K::AdaptiveBalanceSpine, C::ADAPTIVE_BALANCE_SPINE),
        ];
        assert_eq!(pairs.len(), K::ALL.len());
        for (k, c) in pairs {
            assert_eq!(k.code(), c, "{k:?}");
            assert_eq!(K::from_code(c), Some(k));
        }
    }

    fn cmd(f: f64, c: u8, a: f64) -> GaitCommand {
        GaitCommand {
            stride_frequency: f,
            controller: c,
            spine_amplitude: a,
        }
    }

    #[test]
    fn accepts_a_good_command() {
        let v = validate(&cmd(1.3, 2, 0.3), &limits()).unwrap();
        assert_eq!(v.controller, ControllerKind::BalanceSpine);
        assert_eq!(
            validate(&cmd(0.0, 0, 0.0), &limits())
                .unwrap()
                .stride_frequency,
            0.0
        );
    }

    #[test]
    fn refuses_every_kind_of_bad_command() {
        let l = limits();
        let cases = [
            (cmd(f64::NAN, 2, 0.3), "stride_frequency"),
            (cmd(f64::INFINITY, 2, 0.3), "stride_frequency"),
            (cmd(-1.0, 2, 0.3), "stride_frequency"),
            (cmd(5.5, 2, 0.3), "stride_frequency"),
            (cmd(1.0, 4, 0.3), "controller"),
            (cmd(1.0, 2, f64::NAN), "spine_amplitude"),
            (cmd(1.0, 2, -0.1), "spine_amplitude"),
            (cmd(1.0, 2, 0.61), "spine_amplitude"),
        ];
        for (c, field) in cases {
            let e = validate(&c, &l).unwrap_err();
            assert_eq!(e.field(), field, "{c:?}: {e}");
            assert!(e.to_string().contains(field));
        }
    }
}
