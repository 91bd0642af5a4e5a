//! Where a participant's DDS event loop runs: as a task on the node's runtime (the
//! default), or on rustdds's own thread.
//!
//! On its own thread, the loop hands every received sample to the runtime's thread: a
//! futex or eventfd wake-up and a context switch per sample, which made a DDS hop through
//! a task cost 1.4-1.6x ddsperf's CPU and round trip (issue 15). As a task (rustdds patch
//! 19, `EventLoopDriver`), the loop receives on the runtime's thread, and the sample wakes
//! its reader's task on that same thread. The receive sockets are polled by the runtime's
//! reactor itself, so a datagram costs one wake-up of it, one `recvmmsg`, and no second
//! poll of rustdds's own epoll instance.
//!
//! What that asks of a node: nothing may block its runtime's thread for long, since
//! heartbeats, repairs and acknowledgements wait for it too. Under the crate's QoS
//! presets `publish` never waits for acknowledgements; [`crate::qos::reliable_blocking`]
//! can only time out.

use std::{
    future::Future,
    os::unix::io::{AsRawFd, RawFd},
    task::Poll,
    time::Duration,
};

use rustdds::{DomainParticipant, EventLoopDriver, EventLoopStep, ReceiveSocket};
use tokio::io::{Interest, unix::AsyncFd};

use crate::error::{NodeError, Result};

/// Environment variable choosing where the DDS event loop runs: `runtime` (default) or
/// `thread`.
pub const ENV_DDS_EVENT_LOOP: &str = "RATBOT_DDS_EVENT_LOOP";

/// How long to wait for rustdds's thread to hand its loop over.
const HAND_OVER_TIMEOUT: Duration = Duration::from_secs(2);

/// The loop's load is its share of wall time in windows this long.
const LOAD_WINDOW: Duration = Duration::from_millis(100);
/// A loop busier than this on the runtime's thread moves to a thread of its own: under a
/// flood (`tests/tests/hostile.rs`), receiving would otherwise starve the node's own loop
/// on the one thread, and the gait ticked 17 times a second instead of 200.
const MOVE_OUT_SHARE: f64 = 0.25;
/// A loop on its own thread comes back after this many windows in a row below
/// [`MOVE_BACK_SHARE`].
const QUIET_WINDOWS: u32 = 20;
const MOVE_BACK_SHARE: f64 = 0.05;
/// Name of that thread.
pub const FLOOD_THREAD_NAME: &str = "dds event loop";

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
    if let Err(refused) = spawn_on(&runtime, driver) {
        let (driver, e) = *refused;
        tracing::warn!("DDS event loop on a thread again: cannot poll its descriptors: {e}");
        on_a_thread(driver);
    }
}

/// A loop the reactor would not take, and why (boxed: the loop is large).
type Refused = Box<(EventLoopDriver, std::io::Error)>;

/// Runs the loop as a task on `runtime`, or gives it back.
fn spawn_on(runtime: &tokio::runtime::Handle, driver: EventLoopDriver) -> Result<(), Refused> {
    let _context = runtime.enter();
    let driven = Driven::register(driver)?;
    runtime.spawn(driven.run(runtime.clone()));
    Ok(())
}

/// For good: rustdds's own blocking loop.
fn on_a_thread(driver: EventLoopDriver) {
    if let Err(e) = std::thread::Builder::new()
        .name(FLOOD_THREAD_NAME.into())
        .spawn(move || driver.run())
    {
        // The driver went with the failed spawn: the participant is deaf from here on.
        tracing::error!("cannot start a thread for the DDS event loop: {e}");
    }
}

/// Until it is quiet again: a thread of its own, then back to `runtime`.
fn off_the_runtime(driver: EventLoopDriver, runtime: tokio::runtime::Handle) {
    let spawned = std::thread::Builder::new()
        .name(FLOOD_THREAD_NAME.into())
        .spawn(move || {
            if let Some(driver) = run_until_quiet(driver)
                && let Err(refused) = spawn_on(&runtime, driver)
            {
                let (driver, e) = *refused;
                tracing::debug!("DDS event loop stays on its thread: {e}");
                driver.run();
            }
        });
    if let Err(e) = spawned {
        tracing::error!("cannot start a thread for the DDS event loop: {e}");
    }
}

/// Steps the loop on this thread, waiting in `poll(2)` on its descriptor; the driver back
/// once the loop has been quiet for [`QUIET_WINDOWS`], `None` once the participant is gone.
fn run_until_quiet(mut driver: EventLoopDriver) -> Option<EventLoopDriver> {
    tracing::info!("DDS event loop busy: it moves to a thread of its own");
    let mut load = Load::new();
    let mut quiet = 0;
    loop {
        let started = std::time::Instant::now();
        let step = driver.step();
        load.add_since(started);
        match step {
            EventLoopStep::Stopped => return None,
            EventLoopStep::MoreReady => continue,
            EventLoopStep::Idle => {}
        }
        if let Some(share) = load.window_share() {
            quiet = if share < MOVE_BACK_SHARE {
                quiet + 1
            } else {
                0
            };
            if quiet >= QUIET_WINDOWS {
                tracing::info!("DDS event loop quiet again: back on the node's runtime");
                return Some(driver);
            }
        }
        let mut ready = libc::pollfd {
            fd: driver.as_raw_fd(),
            events: libc::POLLIN,
            revents: 0,
        };
        // At least once a window, to see the quiet.
        let wait = driver.timeout().min(LOAD_WINDOW).as_millis() as libc::c_int;
        // SAFETY: one valid pollfd for the length of the call. An error (EINTR) just
        // steps again.
        unsafe { libc::poll(&mut ready, 1, wait) };
    }
}

/// The loop's busy share of wall time, window by window.
struct Load {
    window_start: std::time::Instant,
    busy: Duration,
    // When the last busy stretch ended: a window ends there, with no clock read of its
    // own (this runs once per datagram).
    last_end: std::time::Instant,
}

impl Load {
    fn new() -> Self {
        let now = std::time::Instant::now();
        Self {
            window_start: now,
            busy: Duration::ZERO,
            last_end: now,
        }
    }

    /// A busy stretch from `started` until now.
    fn add_since(&mut self, started: std::time::Instant) {
        self.last_end = std::time::Instant::now();
        self.busy += self.last_end.duration_since(started);
    }

    /// Once a window has passed (by the end of the last busy stretch): its busy share,
    /// and a new window begins.
    fn window_share(&mut self) -> Option<f64> {
        let now = self.last_end;
        let length = now.duration_since(self.window_start);
        if length < LOAD_WINDOW {
            return None;
        }
        let share = self.busy.as_secs_f64() / length.as_secs_f64();
        self.window_start = now;
        self.busy = Duration::ZERO;
        Some(share)
    }
}

/// A descriptor the driver owns, registered with the runtime's reactor.
struct Fd(RawFd);

impl AsRawFd for Fd {
    fn as_raw_fd(&self) -> RawFd {
        self.0
    }
}

/// The loop and its descriptors in the runtime's reactor: the receive sockets, polled
/// directly so that a datagram wakes the runtime once, and the loop's own epoll instance
/// for the rest (its waker, sockets it waits to write to).
struct Driven {
    // Declared before the driver: they leave the reactor before it closes them.
    sockets: Vec<AsyncFd<ReceiveSocket>>,
    poll: AsyncFd<Fd>,
    driver: EventLoopDriver,
}

impl Driven {
    fn register(mut driver: EventLoopDriver) -> std::result::Result<Self, Refused> {
        // SAFETY (all three registrations): the descriptors belong to the driver (its
        // epoll instance, its sockets), which keeps them open and unchanged for as long
        // as it lives, and `Driven` drops every registration before the driver.
        let poll = match unsafe {
            AsyncFd::register_with_interest(Fd(driver.as_raw_fd()), Interest::READABLE)
        } {
            Ok(poll) => poll,
            Err(e) => return Err(Box::new((driver, e.into_parts().1))),
        };
        let taken = match driver.take_receive_sockets() {
            Ok(taken) => taken,
            Err(e) => return Err(Box::new((driver, e))),
        };
        let mut sockets = Vec::with_capacity(taken.len());
        let mut rest = taken.into_iter();
        while let Some(socket) = rest.next() {
            match unsafe { AsyncFd::register_with_interest(socket, Interest::READABLE) } {
                Ok(fd) => sockets.push(fd),
                Err(e) => {
                    let (socket, e) = e.into_parts();
                    drop(poll);
                    let mut back: Vec<ReceiveSocket> =
                        sockets.into_iter().map(AsyncFd::into_inner).collect();
                    back.push(socket);
                    back.extend(rest);
                    driver.return_receive_sockets(back);
                    return Err(Box::new((driver, e)));
                }
            }
        }
        Ok(Self {
            sockets,
            poll,
            driver,
        })
    }

    /// Steps the loop whenever a socket or the loop's descriptor is readable or its next
    /// timer is due, until the participant is dropped, or the loop gets too busy for the
    /// runtime's thread.
    async fn run(mut self, runtime: tokio::runtime::Handle) {
        let timer = tokio::time::sleep(Duration::ZERO);
        tokio::pin!(timer);
        let mut load = Load::new();
        loop {
            // A timer that fires early costs one step; re-arming it each time costs a
            // timer-wheel entry per sample.
            let due = tokio::time::Instant::now() + self.driver.timeout();
            if due < timer.deadline() || timer.is_elapsed() {
                timer.as_mut().reset(due);
            }
            let Self {
                sockets,
                poll,
                driver,
            } = &mut self;
            let woke = std::future::poll_fn(|cx| {
                let started = std::time::Instant::now();
                let woke = Self::poll_once(sockets, poll, driver, timer.as_mut(), cx);
                if woke.is_ready() {
                    load.add_since(started);
                }
                woke
            })
            .await;
            match woke {
                Ok(EventLoopStep::Stopped) => return,
                // Events that did not fit one poll.
                Ok(EventLoopStep::MoreReady) => tokio::task::yield_now().await,
                Ok(EventLoopStep::Idle) => {}
                Err(e) => {
                    tracing::error!("DDS event loop: reactor failed, moving it to a thread: {e}");
                    return on_a_thread(self.into_driver());
                }
            }
            if load
                .window_share()
                .is_some_and(|share| share > MOVE_OUT_SHARE)
            {
                return off_the_runtime(self.into_driver(), runtime);
            }
        }
    }

    /// Handles one readable socket, the loop's descriptor, or its timer, whichever is
    /// ready first.
    fn poll_once(
        sockets: &[AsyncFd<ReceiveSocket>],
        poll: &AsyncFd<Fd>,
        driver: &mut EventLoopDriver,
        timer: std::pin::Pin<&mut tokio::time::Sleep>,
        cx: &mut std::task::Context<'_>,
    ) -> Poll<std::io::Result<EventLoopStep>> {
        for socket in sockets.iter() {
            match socket.poll_read_ready(cx) {
                Poll::Ready(Ok(mut ready)) => {
                    let step = driver.receive(ready.get_inner());
                    // It read until the socket was empty: epoll raises a new
                    // edge for whatever arrives after.
                    ready.clear_ready();
                    return Poll::Ready(Ok(step));
                }
                Poll::Ready(Err(e)) => return Poll::Ready(Err(e)),
                Poll::Pending => {}
            }
        }
        match poll.poll_read_ready(cx) {
            Poll::Ready(Ok(mut ready)) => {
                let step = driver.step();
                // Only once the loop has seen everything.
                if step == EventLoopStep::Idle {
                    ready.clear_ready();
                }
                return Poll::Ready(Ok(step));
            }
            Poll::Ready(Err(e)) => return Poll::Ready(Err(e)),
            Poll::Pending => {}
        }
        match timer.poll(cx) {
            Poll::Ready(()) => Poll::Ready(Ok(driver.step())),
            Poll::Pending => Poll::Pending,
        }
    }

    fn into_driver(self) -> EventLoopDriver {
        let Self {
            sockets,
            poll,
            mut driver,
        } = self;
        drop(poll);
        driver.return_receive_sockets(sockets.into_iter().map(AsyncFd::into_inner).collect());
        driver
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
