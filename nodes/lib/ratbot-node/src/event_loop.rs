//! Where a participant's DDS event loop runs: as a task on the node's runtime (the
//! default), or on rustdds's own thread.
//!
//! On its own thread, the loop hands every received sample to the runtime's thread: a
//! futex or eventfd wake-up and a context switch per sample, which made a DDS hop through
//! a task cost 1.4-1.6x ddsperf's CPU and round trip (issue 15). As a task (rustdds patch
//! 19, `EventLoopDriver`), the loop receives on the runtime's thread, and the sample wakes
//! its reader's task on that same thread.
//!
//! What that asks of a node: nothing may block its runtime's thread for long, since
//! heartbeats, repairs and acknowledgements wait for it too. Under the crate's QoS
//! presets `publish` never waits for acknowledgements; [`crate::qos::reliable_blocking`]
//! can only time out.

use std::time::Duration;

use rustdds::{DomainParticipant, EventLoopDriver, EventLoopStep};
use tokio::io::{Interest, unix::AsyncFd};

use crate::error::{NodeError, Result};

/// Environment variable choosing where the DDS event loop runs: `runtime` (default) or
/// `thread`.
pub const ENV_DDS_EVENT_LOOP: &str = "RATBOT_DDS_EVENT_LOOP";

/// How long to wait for rustdds's thread to hand its loop over.
const HAND_OVER_TIMEOUT: Duration = Duration::from_secs(2);

/// Where a participant's event loop runs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum EventLoopPlace {
    /// A task on the tokio runtime that opens the participant (outside a runtime, the
    /// thread).
    #[default]
    Runtime,
    /// rustdds's own thread.
    Thread,
}

impl EventLoopPlace {
    /// From [`ENV_DDS_EVENT_LOOP`]; unset or empty is the default.
    pub fn from_env() -> Result<Self> {
        match std::env::var(ENV_DDS_EVENT_LOOP) {
            Ok(s) => Self::parse(&s),
            Err(_) => Ok(Self::default()),
        }
    }

    /// `runtime`, `thread`, or empty (the default).
    pub fn parse(s: &str) -> Result<Self> {
        match s.trim() {
            "" | "runtime" => Ok(Self::Runtime),
            "thread" => Ok(Self::Thread),
            other => Err(NodeError::BadEventLoopPlace {
                value: other.to_string(),
            }),
        }
    }
}

/// Moves `participant`'s event loop onto the current tokio runtime as a task. Outside a
/// runtime, or if the loop does not come over, it stays on its thread (logged).
pub(crate) fn move_to_runtime(participant: &DomainParticipant) {
    let Ok(runtime) = tokio::runtime::Handle::try_current() else {
        tracing::debug!("no tokio runtime: the DDS event loop stays on its thread");
        return;
    };
    let Some(driver) = participant.take_event_loop(HAND_OVER_TIMEOUT) else {
        tracing::warn!("the DDS event loop did not hand over: it stays on its thread");
        return;
    };
    // SAFETY: the descriptor is the epoll instance of the driver's `Poll`, which the
    // driver owns and never replaces; the `AsyncFd` owns the driver, so the descriptor
    // stays open and the same for as long as it is registered.
    match unsafe { AsyncFd::register_with_interest(driver, Interest::READABLE) } {
        Ok(fd) => {
            runtime.spawn(drive(fd));
        }
        Err(e) => {
            let (driver, e) = e.into_parts();
            tracing::warn!("DDS event loop on a thread again: cannot poll its descriptor: {e}");
            on_a_thread(driver);
        }
    }
}

fn on_a_thread(driver: EventLoopDriver) {
    if let Err(e) = std::thread::Builder::new()
        .name("dds event loop".into())
        .spawn(move || driver.run())
    {
        // The driver went with the failed spawn: the participant is deaf from here on.
        tracing::error!("cannot start a thread for the DDS event loop: {e}");
    }
}

/// Steps the loop whenever its epoll descriptor is readable or its next timer is due,
/// until the participant is dropped.
async fn drive(mut fd: AsyncFd<EventLoopDriver>) {
    let timer = tokio::time::sleep(Duration::ZERO);
    tokio::pin!(timer);
    loop {
        // A timer that fires early costs one step; re-arming it each time costs a
        // timer-wheel entry per sample.
        let due = tokio::time::Instant::now() + fd.get_ref().timeout();
        if due < timer.deadline() || timer.is_elapsed() {
            timer.as_mut().reset(due);
        }
        let stepped = tokio::select! {
            biased;
            ready = fd.readable_mut() => match ready {
                Ok(mut guard) => {
                    let step = guard.get_inner_mut().step();
                    // Only once the loop has seen everything: epoll raises a new edge
                    // for whatever arrives after.
                    if step == EventLoopStep::Idle {
                        guard.clear_ready();
                    }
                    Some(step)
                }
                Err(e) => {
                    tracing::error!("DDS event loop descriptor failed, moving it to a thread: {e}");
                    None
                }
            },
            () = &mut timer => Some(EventLoopStep::MoreReady),
        };
        match stepped {
            None => return on_a_thread(fd.into_inner()),
            // Timers, or events that did not fit one poll.
            Some(EventLoopStep::MoreReady) => {
                if fd.get_mut().step() == EventLoopStep::Stopped {
                    return;
                }
                tokio::task::yield_now().await;
            }
            Some(EventLoopStep::Idle) => {}
            Some(EventLoopStep::Stopped) => return,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn places_parse() {
        assert_eq!(
            EventLoopPlace::parse("").ok(),
            Some(EventLoopPlace::Runtime)
        );
        assert_eq!(
            EventLoopPlace::parse(" runtime ").ok(),
            Some(EventLoopPlace::Runtime)
        );
        assert_eq!(
            EventLoopPlace::parse("thread").ok(),
            Some(EventLoopPlace::Thread)
        );
        let msg = EventLoopPlace::parse("threads").unwrap_err().to_string();
        assert!(msg.contains("runtime") && msg.contains("thread"), "{msg}");
    }
}
