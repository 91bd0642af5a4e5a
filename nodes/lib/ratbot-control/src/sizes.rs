//! The largest sample (serialized CDR, without the 4-byte encapsulation header) each of
//! our subscriptions takes. Anything larger is refused before it is decoded. Each limit
//! is a few times what a well-formed message of the topic can need, so a legitimate
//! sender never meets it.

/// `/gait/command` (`ratbot_msgs/GaitCommand`: two doubles and a byte, 24 bytes).
pub const MAX_COMMAND_BYTES: usize = 256;
/// `/gait/state` (`ratbot_msgs/GaitState`: 4 legs, about 300 bytes).
pub const MAX_GAIT_STATE_BYTES: usize = 4096;
/// `/joint_commands` (`sensor_msgs/JointState` for the robot's 9 joints, about 400 bytes;
/// room for long frame ids and velocity/effort arrays).
pub const MAX_JOINT_COMMAND_BYTES: usize = 8192;
/// `/joint_states`, read by the spine for its lag estimate: the same shape.
pub const MAX_JOINT_STATE_BYTES: usize = 8192;
/// `/imu/data` (`sensor_msgs/Imu`: 320 bytes with a short frame id).
pub const MAX_IMU_BYTES: usize = 2048;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{GaitShell, SpineShell};
    use ratbot_core::{ControllerKind, RobotDescription};
    use ratbot_msgs::cdr::to_cdr;
    use ratbot_msgs::ratbot::GaitCommand;

    fn payload<T: serde::Serialize>(m: &T) -> usize {
        to_cdr(m).expect("serializes").len() - 4
    }

    #[test]
    fn real_messages_are_well_under_the_limits() {
        let cmd = payload(&GaitCommand {
            stride_frequency: 1.3,
            controller: 2,
            spine_amplitude: 0.3,
        });
        assert!(cmd * 4 <= MAX_COMMAND_BYTES, "GaitCommand {cmd} bytes");
        let robot = RobotDescription::rat();
        let mut g = GaitShell::new(robot.clone(), 0);
        g.set_stride_frequency(2.0);
        let steps = g.tick(0.3);
        let state = &steps[0].state;
        let n = payload(state);
        assert!(n * 4 <= MAX_GAIT_STATE_BYTES, "GaitState {n} bytes");
        let legs = payload(steps[0].joints.as_ref().expect("leg targets"));
        let mut spine = SpineShell::new(robot, ControllerKind::BalanceSpine, 0.3);
        let step = spine.on_gait_state(state).expect("spine step");
        let spine_joint = payload(&step.joint);
        let all = legs + spine_joint;
        assert!(all * 4 <= MAX_JOINT_COMMAND_BYTES, "JointState {all} bytes");
    }
}
