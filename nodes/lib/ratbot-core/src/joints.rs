//! The robot's joint names, as on `/joint_commands` and `/joint_states`: the one list
//! that the nodes, the simulators and the servo map all use.

use crate::gait::Leg;

/// `<leg>_hip`, `<leg>_knee` in `Leg::ALL` order.
pub const LEG_JOINTS: [&str; 8] = [
    "lf_hip", "lf_knee", "rf_hip", "rf_knee", "lh_hip", "lh_knee", "rh_hip", "rh_knee",
];

/// The tendon servo that bends the spine; its position is the flexion `R`, rad.
pub const SPINE_JOINT: &str = "spine";

/// Every joint of the robot: the legs' in `Leg::ALL` order, hip then knee, then the spine.
pub const ALL_JOINTS: [&str; 9] = [
    LEG_JOINTS[0],
    LEG_JOINTS[1],
    LEG_JOINTS[2],
    LEG_JOINTS[3],
    LEG_JOINTS[4],
    LEG_JOINTS[5],
    LEG_JOINTS[6],
    LEG_JOINTS[7],
    SPINE_JOINT,
];

pub fn hip(leg: Leg) -> &'static str {
    LEG_JOINTS[leg as usize * 2]
}

pub fn knee(leg: Leg) -> &'static str {
    LEG_JOINTS[leg as usize * 2 + 1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leg_joints_follow_the_leg_names() {
        for leg in Leg::ALL {
            let (h, k) = (hip(leg), knee(leg));
            assert_eq!(h.strip_suffix("_hip"), k.strip_suffix("_knee"));
        }
        assert_eq!(ALL_JOINTS[8], SPINE_JOINT);
    }
}
