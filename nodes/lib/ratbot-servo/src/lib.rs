//! Servo support for the ratbot servo bridge, free of ROS: the servo map file, one declarative
//! control table per DYNAMIXEL model ([`models`]), a bus over the `rustypot` protocol crate, the USB-serial latency
//! timer, wire-time arithmetic, and the pure control logic (merge, clamp, step limit,
//! watchdog, e-stop).

pub mod bus;
pub mod control;
pub mod control_table;
pub mod latency;
pub mod map;
pub mod models;
pub mod wire;

pub use bus::{BusError, DynamixelBus, ServoBus};
pub use control::{ControlConfig, Controller, StepOutput, Watchdog, WatchdogAction};
pub use control_table::HardwareError;
pub use map::{BusConfig, JointServo, MapError, ServoMap};
pub use models::{BridgeRegisters, Model, ModelTable, Reg};
