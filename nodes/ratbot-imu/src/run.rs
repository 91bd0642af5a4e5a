//! The acquisition thread: open the sensor (retrying with backoff while it is missing), read
//! it at the configured rate, turn good reads into messages and count the bad ones. It talks
//! to the ROS side only through `send`, so tests drive it with mocked sensors and no DDS.
//!
//! A blocking thread, not a tokio task: I2C transfers are blocking syscalls, and bring-up
//! sleeps (650 ms for the BNO055's reset).

use std::{
    sync::{
        Arc,
        atomic::{AtomicBool, Ordering},
    },
    time::{Duration, Instant},
};

use ratbot_node::{
    BlockingRate, Status, Throttle,
    ratbot_msgs::{builtin_interfaces::Time, sensor_msgs::Imu},
};

use crate::{
    error::ImuError,
    fusion::Fusion,
    health::{Health, Target},
    mounting::Mounting,
    msg::{Covariances, to_imu},
    sensor::ImuSensor,
};

/// Out of the thread.
#[derive(Debug, Clone, PartialEq)]
pub enum Output {
    /// One good reading.
    Imu(Box<Imu>),
    /// Statuses for `/diagnostics`.
    Diagnostics(Vec<Status>),
}

/// Loop settings.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Read rate, Hz.
    pub rate_hz: f64,
    /// Status rate, Hz (a level change is sent at once as well).
    pub diagnostics_hz: f64,
    /// Immediate retries of a failed read within one tick.
    pub retries: u32,
    /// Consecutive failed ticks before the status turns ERROR.
    pub error_after: u32,
    /// Consecutive failed ticks before the device is closed and opened again (a chip that
    /// browned out comes back in its reset state and must be set up again).
    pub reopen_after: u32,
    /// First and longest wait between opening attempts.
    pub backoff: (Duration, Duration),
}

impl Default for RunConfig {
    fn default() -> Self {
        Self {
            rate_hz: 100.0,
            diagnostics_hz: 1.0,
            retries: 1,
            error_after: 5,
            reopen_after: 50,
            backoff: (Duration::from_millis(250), Duration::from_secs(5)),
        }
    }
}

/// From sensor samples to messages: mounting, fusion, message fields.
pub struct Pipeline {
    /// Sensor in body frame.
    pub mounting: Mounting,
    /// Fusion for chips without their own (None: pass the chip's orientation or none).
    pub fusion: Option<Fusion>,
    /// `header.frame_id`.
    pub frame_id: String,
    /// Covariances.
    pub covariance: Covariances,
}

impl Pipeline {
    /// One message from a sample read at `stamp`, `dt` seconds after the previous good one.
    pub fn process(&mut self, s: &crate::Sample, stamp: Time, dt: f64) -> Imu {
        let mut body = self.mounting.apply(s);
        if body.orientation.is_none()
            && let Some(f) = &mut self.fusion
        {
            body.orientation =
                Some(f.update(&body.angular_velocity, &body.linear_acceleration, dt));
        }
        to_imu(&body, stamp, &self.frame_id, &self.covariance)
    }
    fn reset(&mut self) {
        if let Some(f) = &mut self.fusion {
            f.reset();
        }
    }
}

pub use ratbot_node::clock::stamp_now;

/// Sleeps up to `d`, waking early when `stop` is set.
fn sleep_unless_stopped(d: Duration, stop: &AtomicBool) {
    let end = Instant::now() + d;
    while !stop.load(Ordering::Relaxed) {
        let now = Instant::now();
        if now >= end {
            break;
        }
        std::thread::sleep((end - now).min(Duration::from_millis(20)));
    }
}

struct Reporter<'a, F: Fn(Output)> {
    send: &'a F,
    period: Duration,
    last: Instant,
    last_level: Option<ratbot_node::diagnostics::Level>,
}

impl<F: Fn(Output)> Reporter<'_, F> {
    /// Sends a status when one is due or the level changed.
    fn maybe(&mut self, h: &mut Health, force: bool) {
        let now = Instant::now();
        let level = h.level();
        if force || self.last_level != Some(level) || now.duration_since(self.last) >= self.period {
            let window = now.duration_since(self.last);
            (self.send)(Output::Diagnostics(vec![h.status(window)]));
            self.last = now;
            self.last_level = Some(level);
        }
    }
}

/// Runs until `stop` is set. `open` opens and sets up the sensor (each call a fresh try).
pub fn run<S, O, F>(
    target: Target,
    mut open: O,
    mut pipeline: Pipeline,
    cfg: RunConfig,
    send: F,
    stop: Arc<AtomicBool>,
) where
    S: ImuSensor,
    O: FnMut() -> Result<S, ImuError>,
    F: Fn(Output),
{
    let mut health = Health::new(target.clone(), cfg.error_after);
    let mut rep = Reporter {
        send: &send,
        period: Duration::from_secs_f64(1.0 / cfg.diagnostics_hz.clamp(0.01, 100.0)),
        last: Instant::now(),
        last_level: None,
    };
    let mut backoff = cfg.backoff.0;
    let mut logged_error: Option<String> = None;
    while !stop.load(Ordering::Relaxed) {
        match open() {
            Err(e) => {
                health.open_failed(&e, backoff);
                // Log each new reason once; the status repeats it every period anyway.
                let text = e.to_string();
                if logged_error.as_deref() != Some(text.as_str()) {
                    tracing::error!(
                        "{} not available: {text}; retrying with backoff up to {:?}",
                        target.describe(),
                        cfg.backoff.1
                    );
                    logged_error = Some(text);
                }
                rep.maybe(&mut health, true);
                sleep_unless_stopped(backoff, &stop);
                backoff = (backoff * 2).min(cfg.backoff.1);
            }
            Ok(mut sensor) => {
                tracing::info!("{} up", target.describe());
                logged_error = None;
                backoff = cfg.backoff.0;
                health.opened();
                pipeline.reset();
                rep.maybe(&mut health, true);
                read_loop(
                    &mut sensor,
                    &mut pipeline,
                    &cfg,
                    &mut health,
                    &mut rep,
                    &stop,
                );
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                tracing::error!(
                    "{}: {} consecutive failed reads; closing and opening it again",
                    target.describe(),
                    health.consecutive_failures()
                );
                health.lost();
            }
        }
    }
}

fn read_loop<S: ImuSensor, F: Fn(Output)>(
    sensor: &mut S,
    pipeline: &mut Pipeline,
    cfg: &RunConfig,
    health: &mut Health,
    rep: &mut Reporter<'_, F>,
    stop: &AtomicBool,
) {
    let mut rate = BlockingRate::new(cfg.rate_hz);
    let nominal_dt = 1.0 / cfg.rate_hz;
    let mut last_ok: Option<Instant> = None;
    // At most one line a second: a flaky bus fails at the read rate.
    let mut read_failed = Throttle::per_second();
    while !stop.load(Ordering::Relaxed) {
        rate.tick();
        let mut ok = false;
        for _ in 0..=cfg.retries {
            // Stamped before the transfer starts: the chip latched the data at or before
            // this instant, the transfer itself takes ~0.5 ms.
            let stamp = stamp_now();
            let t = Instant::now();
            match sensor.read() {
                Ok(s) => {
                    let dt = last_ok.map_or(nominal_dt, |p| t.duration_since(p).as_secs_f64());
                    last_ok = Some(t);
                    (rep.send)(Output::Imu(Box::new(pipeline.process(&s, stamp, dt))));
                    health.read_ok();
                    ok = true;
                    break;
                }
                Err(e) => {
                    if let Some(held) = read_failed.ready() {
                        tracing::warn!(held_back = held, "IMU read failed: {e}");
                    }
                    health.attempt_failed(&e);
                }
            }
        }
        if !ok {
            health.tick_failed();
            if health.consecutive_failures() >= cfg.reopen_after {
                rep.maybe(health, true);
                return;
            }
        }
        rep.maybe(health, false);
    }
}
