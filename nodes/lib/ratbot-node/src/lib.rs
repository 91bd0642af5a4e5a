//! ratbot node runtime: what every ratbot process shares to be a well-behaved ROS 2 node.
//!
//! - [`bounded`]: size bounds on log lines, statuses and summaries of bad input.
//! - [`context`]: DDS participant with `ROS_DOMAIN_ID` and interface restriction.
//! - [`names`]: node names/namespaces, `--ros-args -r __node:=/__ns:=`, topic -> DDS names.
//! - [`qos`]: presets matching `ros2 topic pub/echo` and sensor data.
//! - [`node`]: [`RatNode`] / [`NodeBuilder`] with parameter services and rosout.
//! - [`params`]: typed parameter declarations, validation, change notifications.
//! - [`pubsub`]: typed publishers, subscriptions that survive undecodable samples.
//! - [`listener`]: a subscription handled on the thread that received it (no hand-off).
//! - [`inline`]: a task polled on the thread that wakes it (an async loop, no hand-off).
//! - [`entry`]: a node's `main`: its future as a task on a current-thread runtime.
//! - [`rosout`]: `tracing` to stderr and `/rosout`.
//! - [`diagnostics`]: `/diagnostics` helper.
//! - [`shutdown`]: SIGINT/SIGTERM token.
//! - [`rate`]: fixed-rate loops on absolute deadlines.
//! - [`device`]: the hardware thread (open with backoff, drive, reopen, close) of the IMU
//!   node and the servo bridge.
//! - [`realtime`]: `SCHED_FIFO` for a node's threads (`--rt-priority`).
//! - [`testing`]: guard for tests that need the private network namespace.

pub mod bounded;
pub mod clock;
pub mod context;
pub mod device;
pub mod diagnostics;
pub mod entry;
pub mod error;
pub mod event_loop;
mod exclusive;
pub mod inline;
pub mod listener;
pub mod malloc;
pub mod names;
pub mod node;
pub mod params;
pub mod pubsub;
pub mod qos;
pub mod rate;
pub mod realtime;
pub mod rosout;
pub mod security;
pub mod shutdown;
pub mod testing;
mod timerfd;

pub use bounded::{Refusals, Throttle};
pub use context::DdsConfig;
pub use device::{Backoff, Device, DeviceLink, DeviceThread};
pub use diagnostics::{Diagnostics, Status};
pub use entry::run;
pub use error::{NodeError, Result};
pub use event_loop::EventLoopPlace;
pub use inline::{InlineError, InlineTask};
pub use listener::Listener;
pub use names::{NodeArgs, parse_cli};
pub use node::{NodeBuilder, RatNode};
pub use params::{ParamChange, ParamDecl, ParamMirror, Params};
pub use pubsub::{AckedPublisher, TypedPublisher, TypedSubscription, coalesce};
pub use rate::{BlockingRate, Every, Rate, Tick, TickLog};
pub use rosout::init_logging;
pub use shutdown::Shutdown;

/// Re-export of the message crate.
pub use ratbot_msgs;
/// Re-export of the ros2-client version this crate is built on.
pub use ros2_client;
/// Re-export of parameter values.
pub use ros2_client::ParameterValue;
