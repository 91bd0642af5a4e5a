//! `tracing` -> stderr + `/rosout`: a [`tracing_subscriber::Layer`] that mirrors events to the node's rosout writer.
//!
//! Events from `rustdds`/`ros2_client` targets are printed but never forwarded (they are
//! noisy, and publishing from inside the DDS stack could recurse). A thread-local guard
//! drops any event raised while a rosout message is being published.

use std::{
    cell::Cell,
    fmt::Write as _,
    sync::{Arc, RwLock},
};

use ros2_client::{Log, Publisher, builtin_interfaces::Time};
use tracing::{Event, Level, Subscriber, field::Field};
use tracing_subscriber::{EnvFilter, Layer, layer::Context, prelude::*};

use crate::error::{NodeError, Result};

/// Filter used for stderr and rosout when `RUST_LOG` is unset.
// udp_sender warns about every large discovery datagram and distributions about an
// unset ROS_DISTRO (irrelevant without a ROS install): both are noise for users.
pub const DEFAULT_FILTER: &str = "info,rustdds=warn,ros2_client=warn,rustdds::network::udp_sender=error,ros2_client::distributions=error";

struct Sink {
    writer: Arc<Option<Publisher<Log>>>,
    logger_name: String,
}

static SINK: RwLock<Option<Sink>> = RwLock::new(None);

thread_local! {
    static PUBLISHING: Cell<bool> = const { Cell::new(false) };
}

/// Layer forwarding `tracing` events to the attached node's `/rosout` writer.
#[derive(Debug, Default, Clone, Copy)]
pub struct RosoutLayer;

/// The ROS logger name for a node: `/ratbot/gait` -> `ratbot.gait`.
pub fn logger_name(fully_qualified_node_name: &str) -> String {
    fully_qualified_node_name
        .trim_start_matches('/')
        .replace('/', ".")
}

/// Maps a tracing level to the `rcl_interfaces/Log` level byte.
pub fn ros_level(level: &Level) -> u8 {
    match *level {
        Level::ERROR => Log::ERROR,
        Level::WARN => Log::WARN,
        Level::INFO => Log::INFO,
        _ => Log::DEBUG,
    }
}

/// Starts forwarding to this writer (replacing any previous one).
pub(crate) fn attach(writer: Arc<Option<Publisher<Log>>>, fully_qualified_node_name: &str) {
    if let Ok(mut s) = SINK.write() {
        *s = Some(Sink {
            writer,
            logger_name: logger_name(fully_qualified_node_name),
        });
    }
}

/// Stops forwarding if the attached sink belongs to this node.
pub(crate) fn detach(fully_qualified_node_name: &str) {
    if let Ok(mut s) = SINK.write()
        && s.as_ref()
            .is_some_and(|k| k.logger_name == logger_name(fully_qualified_node_name))
    {
        *s = None;
    }
}

/// Whether a node's rosout writer is attached.
pub fn is_attached() -> bool {
    SINK.read().map(|s| s.is_some()).unwrap_or(false)
}

fn forwarded_target(target: &str) -> bool {
    !(target.starts_with("rustdds")
        || target.starts_with("ros2_client")
        || target.starts_with("mio")
        || target.starts_with("log"))
}

#[derive(Default)]
struct Visitor {
    message: String,
    fields: String,
}

impl tracing::field::Visit for Visitor {
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.message.push_str(value);
        } else {
            let _ = write!(self.fields, " {}={}", field.name(), value);
        }
    }
    fn record_debug(&mut self, field: &Field, value: &dyn std::fmt::Debug) {
        if field.name() == "message" {
            let _ = write!(self.message, "{value:?}");
        } else if !field.name().starts_with("log.") {
            let _ = write!(self.fields, " {}={:?}", field.name(), value);
        }
    }
}

impl<S: Subscriber> Layer<S> for RosoutLayer {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let meta = event.metadata();
        if !forwarded_target(meta.target()) || PUBLISHING.with(Cell::get) {
            return;
        }
        let Ok(guard) = SINK.read() else { return };
        let Some(sink) = guard.as_ref() else { return };
        let Some(writer) = sink.writer.as_ref() else {
            return;
        };
        let mut v = Visitor::default();
        event.record(&mut v);
        let log = Log {
            stamp: Time::now(),
            level: ros_level(meta.level()),
            name: sink.logger_name.clone(),
            msg: crate::bounded::truncate(
                &format!("{}{}", v.message, v.fields),
                crate::bounded::MAX_LOG_BYTES,
            ),
            file: meta.file().unwrap_or("").to_string(),
            function: meta.module_path().unwrap_or(meta.target()).to_string(),
            line: meta.line().unwrap_or(0),
        };
        PUBLISHING.with(|p| p.set(true));
        // A failed rosout write cannot be logged without recursing; stderr already has the event.
        let _ = writer.publish(log);
        PUBLISHING.with(|p| p.set(false));
    }
}

/// Installs the global subscriber: `RUST_LOG` (else [`DEFAULT_FILTER`]) -> stderr and `/rosout`.
///
/// Call once at the top of `main`; `log` records (rustdds) are bridged too. A second call is a no-op.
/// Every line, on stderr and on `/rosout`, is cut to [`crate::bounded::MAX_LOG_BYTES`].
pub fn init_logging() -> Result<()> {
    let filter =
        EnvFilter::try_from_default_env().unwrap_or_else(|_| EnvFilter::new(DEFAULT_FILTER));
    let res = tracing_subscriber::registry()
        .with(filter)
        .with(tracing_subscriber::fmt::layer().with_writer(|| crate::bounded::BoundedStderr))
        .with(RosoutLayer)
        .try_init();
    match res {
        Ok(()) => Ok(()),
        Err(e) if tracing::dispatcher::has_been_set() => {
            tracing::debug!("logging already initialised: {e}");
            Ok(())
        }
        Err(e) => Err(NodeError::Setup(format!("tracing subscriber: {e}"))),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_and_levels() {
        assert_eq!(logger_name("/ratbot/gait"), "ratbot.gait");
        assert_eq!(logger_name("/imu"), "imu");
        assert_eq!(ros_level(&Level::WARN), 30);
        assert_eq!(ros_level(&Level::TRACE), 10);
        assert!(!forwarded_target("rustdds::dds"));
        assert!(forwarded_target("ratbot_gait"));
    }
}
