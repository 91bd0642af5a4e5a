//! Joint names on `/joint_commands` and `/joint_states` (defined in `ratbot_core::joints`).

pub use ratbot_core::joints::{ALL_JOINTS, LEG_JOINTS, SPINE_JOINT, hip, knee};
