//! The servo bridge: a hardware interface in the ros2_control sense. [`hw`] owns the servos,
//! [`run`] is the control thread; `main.rs` only wires it to ROS topics.

pub mod hw;
pub mod run;
