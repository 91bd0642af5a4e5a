//! The project's own package, `ratbot_msgs` (msgs/ratbot_msgs/msg). Units are in the
//! .msg comments; the doc comments repeat them.

use serde::{Deserialize, Serialize};

use crate::std_msgs::Header;

/// Leg order of every per-leg array in [`GaitState`].
pub const LEG_NAMES: [&str; 4] = ["lf", "rf", "lh", "rh"];

/// What the gait and spine should do (`ratbot_msgs/msg/GaitCommand`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GaitCommand {
    /// Hz; 0 stops the gait (the robot stands).
    pub stride_frequency: f64,
    /// One of [`Self::NON_SPINE`], [`Self::SPINE`], [`Self::BALANCE_SPINE`],
    /// [`Self::ADAPTIVE_BALANCE_SPINE`].
    pub controller: u8,
    /// rad, alpha of the spine controllers.
    pub spine_amplitude: f64,
}
ros_message!(
    GaitCommand,
    "ratbot_msgs",
    RATBOT_MSGS__GAITCOMMAND,
    [
        ("stride_frequency", "float64"),
        ("controller", "uint8"),
        ("spine_amplitude", "float64"),
    ]
);

impl GaitCommand {
    pub const NON_SPINE: u8 = 0;
    pub const SPINE: u8 = 1;
    pub const BALANCE_SPINE: u8 = 2;
    pub const ADAPTIVE_BALANCE_SPINE: u8 = 3;
}

/// State of the gait generator, once per gait step (`ratbot_msgs/msg/GaitState`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GaitState {
    /// stamp = the gait's own time for this step.
    pub header: Header,
    /// Hz, in effect.
    pub stride_frequency: f64,
    /// m.
    pub stride_length: f64,
    /// Stride phase in [0, 1).
    pub phase: f64,
    pub stride_count: u64,
    /// [`Self::DIAGONAL_LF_RH`] or [`Self::DIAGONAL_RF_LH`].
    pub support_diagonal: u8,
    /// Always [`LEG_NAMES`].
    pub leg_names: Vec<String>,
    /// m, per leg, l(t): foot x relative to its hip.
    pub stride_offset: Vec<f64>,
    /// m above ground, per leg.
    pub foot_height: Vec<f64>,
    /// Per leg, true in stance.
    pub stance: Vec<bool>,
    /// m, l_f(t_b) at the next mid-stance.
    pub mid_stance_fore_offset: f64,
    /// m, l_h(t_b) at the next mid-stance.
    pub mid_stance_hind_offset: f64,
}
ros_message!(
    GaitState,
    "ratbot_msgs",
    RATBOT_MSGS__GAITSTATE,
    [
        ("header", "std_msgs/Header"),
        ("stride_frequency", "float64"),
        ("stride_length", "float64"),
        ("phase", "float64"),
        ("stride_count", "uint64"),
        ("support_diagonal", "uint8"),
        ("leg_names", "string[]"),
        ("stride_offset", "float64[]"),
        ("foot_height", "float64[]"),
        ("stance", "bool[]"),
        ("mid_stance_fore_offset", "float64"),
        ("mid_stance_hind_offset", "float64"),
    ]
);

impl GaitState {
    pub const DIAGONAL_LF_RH: u8 = 0;
    pub const DIAGONAL_RF_LH: u8 = 1;

    /// `leg_names` as every GaitState must carry them.
    pub fn leg_names() -> Vec<String> {
        LEG_NAMES.iter().map(|s| (*s).to_owned()).collect()
    }
}

/// State of the spine controller, once per gait step (`ratbot_msgs/msg/SpineState`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct SpineState {
    /// stamp = gait time of the GaitState this answers.
    pub header: Header,
    /// [`GaitCommand`] controller constant in effect.
    pub controller: u8,
    /// rad, R now.
    pub flexion: f64,
    /// rad, R': magnitude the balance solver wants at the current diagonal's mid-stance.
    pub balance_flexion: f64,
    /// rad, signed R(t_b) of the current diagonal.
    pub balance_flexion_target: f64,
    /// rad, alpha in effect.
    pub amplitude: f64,
    /// k now (dimensionless).
    pub time_scale: f64,
    /// rad, f_T, unwrapped.
    pub warped_phase: f64,
    /// m, dis now.
    pub com_distance: f64,
    /// [`Self::DIAGONAL_LF_RH`] or [`Self::DIAGONAL_RF_LH`].
    pub support_diagonal: u8,
    /// A limit was hit this step.
    pub saturated: bool,
    /// Stride phase [0, 1) of the GaitState this answers.
    pub gait_phase: f64,
    pub stride_count: u64,
}
ros_message!(
    SpineState,
    "ratbot_msgs",
    RATBOT_MSGS__SPINESTATE,
    [
        ("header", "std_msgs/Header"),
        ("controller", "uint8"),
        ("flexion", "float64"),
        ("balance_flexion", "float64"),
        ("balance_flexion_target", "float64"),
        ("amplitude", "float64"),
        ("time_scale", "float64"),
        ("warped_phase", "float64"),
        ("com_distance", "float64"),
        ("support_diagonal", "uint8"),
        ("saturated", "bool"),
        ("gait_phase", "float64"),
        ("stride_count", "uint64"),
    ]
);

impl SpineState {
    pub const DIAGONAL_LF_RH: u8 = 0;
    pub const DIAGONAL_RF_LH: u8 = 1;
}
