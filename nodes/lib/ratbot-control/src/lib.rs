//! The message-level logic of the gait and spine nodes, without DDS: checking commands,
//! turning gait steps into `GaitState` + leg `JointState`, and `GaitState` into
//! `SpineState` + the spine `JointState`. The nodes are thin shells around this; the bag
//! regression tests replay recorded messages through the same code.

pub mod command;
pub mod feedback;
pub mod gait_shell;
pub mod joints;
pub mod lease;
pub mod sizes;
pub mod spine_shell;
pub mod stamp;

pub use command::{CommandLimits, CommandRefusal, ValidCommand};
pub use gait_shell::GaitShell;
pub use lease::{CommandLease, LeaseEvent};
pub use spine_shell::{GaitStateRefusal, SpineShell};
