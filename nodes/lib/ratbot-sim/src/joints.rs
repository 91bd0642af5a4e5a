//! The simulated joint set: the 8 leg joints (gait order lf, rf, lh, rh; hip then knee)
//! and the spine, with the names used on `/joint_commands` and `/joint_states`.

use ratbot_core::gait::Leg;
use ratbot_core::leg::LegJoints;

pub const JOINT_COUNT: usize = 9;

pub const JOINT_NAMES: [&str; JOINT_COUNT] = ratbot_core::joints::ALL_JOINTS;

/// Index of the spine joint.
pub const SPINE: usize = 8;

/// Index of a joint by name.
pub fn joint_index(name: &str) -> Option<usize> {
    JOINT_NAMES.iter().position(|n| *n == name)
}

/// Indices of a leg's hip and knee.
pub fn leg_joints(leg: Leg) -> (usize, usize) {
    let i = leg as usize;
    (2 * i, 2 * i + 1)
}

/// Joint vector from the gait's leg joints (in `Leg::ALL` order) and the spine flexion.
pub fn joint_vector(legs: &[LegJoints; 4], spine: f64) -> [f64; JOINT_COUNT] {
    let mut q = [0.0; JOINT_COUNT];
    for (i, j) in legs.iter().enumerate() {
        q[2 * i] = j.hip;
        q[2 * i + 1] = j.knee;
    }
    q[SPINE] = spine;
    q
}

/// A leg's joints out of a joint vector.
pub fn leg_of(q: &[f64; JOINT_COUNT], leg: Leg) -> LegJoints {
    let (h, k) = leg_joints(leg);
    LegJoints {
        hip: q[h],
        knee: q[k],
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_follow_the_gait_leg_order() {
        for leg in Leg::ALL {
            let (h, k) = leg_joints(leg);
            assert_eq!(JOINT_NAMES[h], format!("{}_hip", leg.name()));
            assert_eq!(JOINT_NAMES[k], format!("{}_knee", leg.name()));
        }
        assert_eq!(joint_index("spine"), Some(SPINE));
        assert_eq!(joint_index("tail"), None);
    }
}
