//! Fixed-rate loops on absolute deadlines (no drift) with overrun reporting.
//!
//! Deadlines are `start + n * period`. A tick that is late by a whole period or more is an
//! overrun: the missed ticks are skipped (not burst back-to-back, which would run stale
//! control cycles at full speed) and the schedule stays on the original grid (unlike
//! `MissedTickBehavior::Delay`, which re-bases on the late tick and drifts). This is
//! tokio's `MissedTickBehavior::Skip` semantics, done by hand so the loop learns how many
//! ticks it missed and how late it woke.
//!
//! [`Rate`] sleeps on a Linux `timerfd` in the tokio reactor (tens of microseconds late),
//! falling back to the tokio timer if one cannot be made. The tokio timer's resolution is
//! 1 ms: its wake-ups land on the next millisecond tick, so a loop on it is up to ~1 ms
//! late with a near-uniform spread ([`Rate::tokio_timer`] keeps that behaviour for
//! comparison). [`BlockingRate`] sleeps the OS thread (`clock_nanosleep`, tens of
//! microseconds) and suits a dedicated control thread.

use std::time::{Duration, Instant};

use crate::timerfd::TimerFd;

/// What one tick of a rate loop reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Tick {
    /// Index of this tick on the grid (gaps mean skipped ticks).
    pub index: u64,
    /// The deadline this tick was scheduled for.
    pub deadline: Instant,
    /// How long after the deadline the loop woke.
    pub late: Duration,
    /// Ticks skipped just before this one because the previous cycle overran.
    pub missed: u64,
}

/// Running totals of a rate loop.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct RateStats {
    /// Ticks delivered.
    pub ticks: u64,
    /// Ticks skipped because a cycle overran.
    pub missed: u64,
    /// Worst wake-up lateness seen.
    pub max_late: Duration,
}

#[derive(Debug)]
struct Schedule {
    start: Instant,
    period: Duration,
    next: u64,
    stats: RateStats,
    /// When the last overrun warning was logged, and `stats.missed` then.
    last_warn: Option<(Instant, u64)>,
}

/// A loaded machine overruns often; one warning per interval, with the count, is enough.
const OVERRUN_WARN_INTERVAL: Duration = Duration::from_secs(1);

impl Schedule {
    fn new(period: Duration) -> Self {
        Self {
            start: Instant::now(),
            period,
            next: 1,
            stats: RateStats::default(),
            last_warn: None,
        }
    }
    fn deadline(&self, n: u64) -> Instant {
        // u32 covers 2^32 ticks: 248 days at 200 Hz; saturate beyond that.
        let n32 = u32::try_from(n).unwrap_or(u32::MAX);
        self.start + self.period * n32
    }
    fn next_deadline(&self) -> Instant {
        self.deadline(self.next)
    }
    fn woke(&mut self, now: Instant) -> Tick {
        let index = self.next;
        let deadline = self.deadline(index);
        let late = now.saturating_duration_since(deadline);
        // Whole periods of lateness are skipped ticks; stay on the grid.
        let missed = (late.as_nanos() / self.period.as_nanos().max(1)) as u64;
        let index = index + missed;
        let deadline = self.deadline(index);
        let late = now.saturating_duration_since(deadline);
        self.next = index + 1;
        self.stats.ticks += 1;
        self.stats.missed += missed;
        self.stats.max_late = self.stats.max_late.max(late);
        let due = self
            .last_warn
            .is_none_or(|(t, _)| now.duration_since(t) >= OVERRUN_WARN_INTERVAL);
        if missed > 0 && due {
            let since = self.stats.missed - self.last_warn.map_or(0, |(_, m)| m);
            tracing::warn!(
                target: "ratbot_node::rate",
                "rate loop overran: skipped {since} tick(s) of {:?} since the last warning",
                self.period
            );
            self.last_warn = Some((now, self.stats.missed));
        }
        Tick {
            index,
            deadline,
            late,
            missed,
        }
    }
}

fn period_of(hz: f64) -> Duration {
    let hz = if hz.is_finite() && hz > 0.0 { hz } else { 1.0 };
    Duration::from_secs_f64(1.0 / hz)
}

/// What an async [`Rate`] sleeps on.
#[derive(Debug)]
enum Sleeper {
    TimerFd(TimerFd),
    Tokio,
}

/// Async fixed-rate loop (timerfd, else the tokio timer). Needs a tokio runtime with IO
/// and time enabled, as `#[tokio::main]` and `#[tokio::test]` give.
#[derive(Debug)]
pub struct Rate {
    s: Schedule,
    sleeper: Sleeper,
}

impl Rate {
    /// A loop at `hz` ticks per second (non-positive or non-finite means 1 Hz); first tick one period from now.
    pub fn new(hz: f64) -> Self {
        Self::with_period(period_of(hz))
    }
    /// A loop with the given period.
    pub fn with_period(period: Duration) -> Self {
        let sleeper = match TimerFd::new() {
            Ok(t) => Sleeper::TimerFd(t),
            Err(e) => {
                tracing::warn!(
                    target: "ratbot_node::rate",
                    "no timerfd ({e}); rate loop falls back to the 1 ms tokio timer"
                );
                Sleeper::Tokio
            }
        };
        Self {
            s: Schedule::new(period.max(Duration::from_micros(1))),
            sleeper,
        }
    }
    /// A loop on the tokio timer (1 ms resolution), as before timerfd; for comparisons.
    pub fn tokio_timer(hz: f64) -> Self {
        Self {
            s: Schedule::new(period_of(hz)),
            sleeper: Sleeper::Tokio,
        }
    }
    /// Whether this loop sleeps on a timerfd (false: the tokio timer).
    pub fn is_precise(&self) -> bool {
        matches!(self.sleeper, Sleeper::TimerFd(_))
    }
    /// Waits for the next deadline. Cancel-safe (a cancelled tick is simply waited again).
    pub async fn tick(&mut self) -> Tick {
        let deadline = self.s.next_deadline();
        let (first, period) = (self.s.deadline(1), self.s.period);
        let failed = match &mut self.sleeper {
            Sleeper::TimerFd(t) => t.sleep_on_grid(deadline, first, period).await.err(),
            Sleeper::Tokio => {
                tokio::time::sleep_until(deadline.into()).await;
                None
            }
        };
        if let Some(e) = failed {
            tracing::warn!(target: "ratbot_node::rate", "timerfd failed ({e}); using the tokio timer");
            self.sleeper = Sleeper::Tokio;
            tokio::time::sleep_until(deadline.into()).await;
        }
        self.s.woke(Instant::now())
    }
    /// When the schedule started (tick `n` is due at `start + n * period`).
    pub fn start(&self) -> Instant {
        self.s.start
    }
    /// The period.
    pub fn period(&self) -> Duration {
        self.s.period
    }
    /// Totals so far.
    pub fn stats(&self) -> RateStats {
        self.s.stats
    }
}

/// Blocking fixed-rate loop for a dedicated OS thread.
#[derive(Debug)]
pub struct BlockingRate {
    s: Schedule,
}

impl BlockingRate {
    /// A loop at `hz` ticks per second; first tick one period from now.
    pub fn new(hz: f64) -> Self {
        Self {
            s: Schedule::new(period_of(hz)),
        }
    }
    /// Sleeps the thread until the next deadline.
    pub fn tick(&mut self) -> Tick {
        let d = self.s.next_deadline();
        let now = Instant::now();
        if d > now {
            std::thread::sleep(d - now);
        }
        self.s.woke(Instant::now())
    }
    /// Totals so far.
    pub fn stats(&self) -> RateStats {
        self.s.stats
    }
}

/// Per-tick timing written to a file (`<index> <late_ns>` per line), for benchmarks that
/// want every period rather than the running maximum in [`RateStats`]. Buffered, so a tick
/// costs a formatted append and an occasional write of a few kB.
#[derive(Debug)]
pub struct TickLog {
    out: std::io::BufWriter<std::fs::File>,
}

impl TickLog {
    /// Creates (truncates) `path`.
    pub fn create(path: &std::path::Path) -> std::io::Result<Self> {
        Ok(Self {
            out: std::io::BufWriter::with_capacity(64 * 1024, std::fs::File::create(path)?),
        })
    }
    /// Appends one tick; a write error is logged once per call site and otherwise ignored
    /// (timing is best effort, the loop must go on).
    pub fn record(&mut self, t: &Tick) {
        use std::io::Write;
        if let Err(e) = writeln!(self.out, "{} {}", t.index, t.late.as_nanos()) {
            tracing::warn!(target: "ratbot_node::rate", "tick log: {e}");
        }
    }
    /// Flushes the buffer.
    pub fn finish(mut self) -> std::io::Result<()> {
        use std::io::Write;
        self.out.flush()
    }
}

/// A [`TickLog`]'s text read back, ignoring ticks with index <= `skip`: the period errors
/// `|t_i - t_{i-1} - period|` of consecutive ticks and each tick's wake-up lateness, both
/// in microseconds. Tick i wakes at `start + i * period + late_i`, so the period error is
/// `late_i - late_{i-1}`. Lines that do not parse are skipped.
pub fn tick_log_timing(text: &str, skip: u64) -> (Vec<f64>, Vec<f64>) {
    let mut prev: Option<(u64, f64)> = None;
    let (mut jitter, mut late) = (Vec::new(), Vec::new());
    for line in text.lines() {
        let mut it = line.split_whitespace();
        let (Some(Ok(i)), Some(Ok(l))) = (
            it.next().map(str::parse::<u64>),
            it.next().map(str::parse::<f64>),
        ) else {
            continue;
        };
        if i > skip {
            late.push(l / 1e3);
            if let Some((pi, pl)) = prev
                && i == pi + 1
            {
                jitter.push((l - pl).abs() / 1e3);
            }
        }
        prev = Some((i, l));
    }
    (jitter, late)
}

/// A period checked from inside another loop (a control tick, a `select!`): due once per
/// period, for the 1 s statuses of a node. Costs a clock read per check and no wakeup.
#[derive(Debug, Clone)]
pub struct Every {
    period: Duration,
    last: Instant,
}

impl Every {
    /// Due first one `period` from now.
    pub fn new(period: Duration) -> Self {
        Self {
            period,
            last: Instant::now(),
        }
    }
    /// Once a second.
    pub fn second() -> Self {
        Self::new(Duration::from_secs(1))
    }
    /// True, and the next period starts, once `period` has passed since the last time.
    pub fn due(&mut self) -> bool {
        if self.last.elapsed() >= self.period {
            self.last = Instant::now();
            true
        } else {
            false
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_is_due_once_per_period() {
        let mut never = Every::new(Duration::from_secs(3600));
        assert!(!never.due());
        let mut always = Every::new(Duration::ZERO);
        assert!(always.due());
        assert!(always.due());
        // A period that has passed (set back by hand: no sleeping, no timing to race).
        let hour = Duration::from_secs(3600);
        let mut e = Every::new(hour);
        e.last -= hour + Duration::from_secs(1);
        assert!(e.due());
        assert!(!e.due(), "the next period started");
    }

    #[test]
    fn skip_keeps_grid() {
        let mut s = Schedule::new(Duration::from_millis(5));
        let t0 = s.start;
        let t = s.woke(t0 + Duration::from_millis(5) + Duration::from_micros(100));
        assert_eq!((t.index, t.missed), (1, 0));
        // Overrun: wake 12.3 ms after tick 2's deadline (10 ms) -> ticks 2,3 skipped, this is tick 4.
        let t = s.woke(t0 + Duration::from_micros(22_300));
        assert_eq!((t.index, t.missed), (4, 2));
        assert_eq!(t.late, Duration::from_micros(2_300));
        assert_eq!(s.next_deadline(), t0 + Duration::from_millis(25));
        assert_eq!(s.stats.missed, 2);
    }

    #[tokio::test(flavor = "current_thread")]
    async fn async_rate_no_drift() {
        let mut r = Rate::new(200.0);
        let start = Instant::now();
        for _ in 0..40 {
            r.tick().await;
        }
        let el = start.elapsed();
        // 40 ticks at 5 ms = 200 ms; absolute deadlines mean no accumulated drift.
        assert!(el >= Duration::from_millis(195), "{el:?}");
        assert!(el < Duration::from_millis(260), "{el:?}");
        eprintln!("tokio Rate 200 Hz: {:?}", r.stats());
    }

    #[tokio::test(flavor = "current_thread")]
    async fn timerfd_rate_is_precise() {
        let mut r = Rate::new(500.0);
        assert!(r.is_precise(), "timerfd available on Linux");
        let mut t = Rate::tokio_timer(500.0);
        assert!(!t.is_precise());
        for _ in 0..50 {
            r.tick().await;
        }
        for _ in 0..50 {
            t.tick().await;
        }
        // No timing thresholds (the machine is shared); the numbers are for the log.
        eprintln!("timerfd Rate 500 Hz: {:?}", r.stats());
        eprintln!("tokio-timer Rate 500 Hz: {:?}", t.stats());
        assert_eq!(r.stats().ticks, 50);
    }

    #[test]
    fn tick_log_lines() {
        let path = std::env::temp_dir().join(format!("ratbot-ticklog-{}.txt", std::process::id()));
        let mut log = TickLog::create(&path).expect("create");
        let t0 = Instant::now();
        log.record(&Tick {
            index: 1,
            deadline: t0,
            late: Duration::from_micros(12),
            missed: 0,
        });
        log.record(&Tick {
            index: 3,
            deadline: t0,
            late: Duration::from_nanos(5),
            missed: 1,
        });
        log.finish().expect("flush");
        let text = std::fs::read_to_string(&path).expect("read");
        assert_eq!(text, "1 12000\n3 5\n");
        let _ = std::fs::remove_file(&path);
    }

    #[test]
    fn blocking_rate_no_drift() {
        let mut r = BlockingRate::new(200.0);
        let start = Instant::now();
        for _ in 0..40 {
            r.tick();
        }
        let el = start.elapsed();
        assert!(el >= Duration::from_millis(195), "{el:?}");
        assert!(el < Duration::from_millis(260), "{el:?}");
        eprintln!("BlockingRate 200 Hz: {:?}", r.stats());
    }
}
