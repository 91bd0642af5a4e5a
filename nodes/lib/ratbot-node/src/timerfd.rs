//! A Linux `timerfd` registered with the tokio reactor: a sleep with the kernel's hrtimer
//! precision (tens of microseconds) instead of the tokio timer's 1 ms wheel.
//!
//! Why: tokio rounds every `sleep` deadline up to its next 1 ms wheel slot and parks in
//! `epoll_wait` with a millisecond timeout, so a 200 Hz loop on `tokio::time` wakes 0-1 ms
//! late with a near-uniform spread (measured p99 lateness ~1 ms; see
//! `nodes/ratbot-bench/README.md`). A timerfd is just another readable fd for the same
//! `epoll_wait`, so the wake-up costs no extra thread and no hand-off.

use std::io;
use std::os::fd::{AsFd, AsRawFd, RawFd};
use std::time::{Duration, Instant};

use nix::errno::Errno;
use nix::sys::time::TimeSpec;
use nix::sys::timerfd::{self, ClockId, Expiration, TimerFlags, TimerSetTimeFlags};
use tokio::io::{Interest, unix::AsyncFd};

/// nix's timerfd, as the raw fd tokio's reactor registers.
#[derive(Debug)]
struct Fd(timerfd::TimerFd);

impl AsRawFd for Fd {
    fn as_raw_fd(&self) -> RawFd {
        self.0.as_fd().as_raw_fd()
    }
}

/// One-shot relative timerfd on `CLOCK_MONOTONIC` (the clock behind `Instant` on Linux).
#[derive(Debug)]
pub(crate) struct TimerFd {
    fd: AsyncFd<Fd>,
}

impl TimerFd {
    /// Needs a tokio runtime with IO enabled (`enable_all`/`enable_io`; every ratbot node has it).
    pub(crate) fn new() -> io::Result<Self> {
        let timer = timerfd::TimerFd::new(
            ClockId::CLOCK_MONOTONIC,
            TimerFlags::TFD_NONBLOCK | TimerFlags::TFD_CLOEXEC,
        )?;
        // SAFETY: the timerfd's raw fd stays open and unchanged until the AsyncFd drops it.
        let fd = unsafe { AsyncFd::register_with_interest(Fd(timer), Interest::READABLE) }?;
        Ok(Self { fd })
    }

    /// Sleeps until `deadline` (returns at once if it has passed). Cancel-safe: re-arming
    /// resets the expiration count, and a stale readiness is cleared on `EAGAIN`.
    pub(crate) async fn sleep_until(&self, deadline: Instant) -> io::Result<()> {
        loop {
            let now = Instant::now();
            if deadline <= now {
                return Ok(());
            }
            self.arm(deadline - now)?;
            let mut guard = self.fd.readable().await?;
            match self.fd.get_ref().0.wait() {
                Err(Errno::EAGAIN) => {
                    guard.clear_ready();
                    continue;
                }
                Err(e) => return Err(e.into()),
                // Expired; loop once more in case a stale expiration woke us early.
                Ok(()) => {}
            }
        }
    }

    fn arm(&self, after: Duration) -> io::Result<()> {
        // A zero it_value would disarm the timer instead of firing it.
        let after = after.max(Duration::from_nanos(1));
        self.fd.get_ref().0.set(
            Expiration::OneShot(TimeSpec::from_duration(after)),
            TimerSetTimeFlags::empty(),
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test(flavor = "current_thread")]
    async fn sleeps_until_deadline_not_before() {
        let t = TimerFd::new().expect("timerfd");
        for us in [200u64, 1_500, 3_000] {
            let deadline = Instant::now() + Duration::from_micros(us);
            t.sleep_until(deadline).await.expect("sleep");
            assert!(Instant::now() >= deadline);
        }
        // A past deadline returns at once.
        t.sleep_until(Instant::now()).await.expect("past deadline");
    }

    #[tokio::test(flavor = "current_thread")]
    async fn cancelled_sleep_does_not_end_the_next_early() {
        let t = TimerFd::new().expect("timerfd");
        // Arm for 1 ms, cancel after 0.1 ms, let the stale expiration happen.
        let _ = tokio::time::timeout(
            Duration::from_micros(100),
            t.sleep_until(Instant::now() + Duration::from_millis(1)),
        )
        .await;
        std::thread::sleep(Duration::from_millis(2));
        let deadline = Instant::now() + Duration::from_millis(3);
        t.sleep_until(deadline).await.expect("sleep");
        assert!(Instant::now() >= deadline);
    }
}
