//! CPU per echoed message of a pong process (ours or ddsperf's): its CPU time
//! ([`procstat::cpu`]) over the window its peer measures, divided by the messages echoed in
//! that window. The window's ends are lines the peer prints, read as they come:
//! `ratbot-bench ping` prints [`WINDOW_START`] and [`WINDOW_END`]; ddsperf's ping prints a
//! latency line with a count every second (the first, which holds discovery, is the start).

use std::io::{BufRead, BufReader, Read};
use std::process::{Child, Output};

use anyhow::{Context, Result};

use crate::procstat::{self, CpuSample};
use crate::suite::Metrics;
use ratbot_node::testing::NodeProcess;

/// What `ping` prints when it starts counting round trips.
pub const WINDOW_START: &str = "window_start";
/// What `ping` prints when it stops counting (before closing its node).
pub const WINDOW_END: &str = "window_end";

/// The pong's CPU time between the window's ends and the messages echoed in between.
#[derive(Debug, Clone, Copy, Default)]
pub struct Window {
    first: Option<CpuSample>,
    last: Option<CpuSample>,
    messages: f64,
}

impl Window {
    fn open(&mut self, pid: u32) {
        self.first = procstat::cpu(pid).ok();
        self.last = None;
        self.messages = 0.0;
    }

    /// Moves the window's end to now, adding the messages echoed since the last mark.
    fn mark(&mut self, pid: u32, messages: f64) {
        if self.first.is_some() {
            self.last = procstat::cpu(pid).ok().or(self.last);
            self.messages += messages;
        }
    }

    /// A closed window of `us` microseconds per message (`None`: one that never closed).
    #[cfg(test)]
    pub fn with_us_per_msg(us: Option<f64>) -> Self {
        let at = std::time::Instant::now();
        match us {
            Some(us) => Window {
                first: Some(CpuSample { at, cpu_s: 0.0 }),
                last: Some(CpuSample {
                    at,
                    cpu_s: us * 1e-6 * 1000.0,
                }),
                messages: 1000.0,
            },
            None => Window::default(),
        }
    }

    /// Microseconds of CPU per echoed message; `None` without a closed, non-empty window.
    pub fn us_per_msg(&self) -> Option<f64> {
        let (a, b) = (self.first?, self.last?);
        (self.messages > 0.0).then(|| (b.cpu_s - a.cpu_s) * 1e6 / self.messages)
    }
}

/// Waits for `ping` (a `ratbot-bench ping` with piped stdout and stderr) to end, sampling
/// `pong_pid`'s CPU at its window marks; the messages are the round trips it counted
/// (`rtt_n`). Returns what ping printed, as `wait_with_output` would.
pub fn follow_ping(ping: &mut NodeProcess, pong_pid: u32) -> Result<(Output, Window)> {
    let mut w = Window::default();
    let out = ping
        .wait_output_following(|line| {
            if line == WINDOW_START {
                w.open(pong_pid);
            } else if line == WINDOW_END {
                w.mark(pong_pid, 0.0);
            } else if let Some(n) = crate::suite::parse_kv(line).get("rtt_n") {
                w.messages = *n;
            }
        })
        .context("wait for ping")?;
    Ok((out, w))
}

/// Waits for a `ddsperf ping` (piped stdout) to end, sampling `pong_pid`'s CPU at each
/// latency line for `size`-byte samples; the first such line opens the window.
pub fn follow_ddsperf(ping: Child, pong_pid: u32, size: usize) -> Result<(Output, Window)> {
    let mut w = Window::default();
    let mut opened = false;
    let out = follow(ping, |line| {
        let Some(n) = crate::ddsperf::line_count(line, size) else {
            return;
        };
        if opened {
            w.mark(pong_pid, n as f64);
        } else {
            w.open(pong_pid);
            opened = true;
        }
    })?;
    Ok((out, w))
}

/// Calls `on_line` with each stdout line of `child` as it is printed; stderr (if piped) is
/// collected on a thread so a chatty child cannot block on a full pipe.
fn follow(mut child: Child, mut on_line: impl FnMut(&str)) -> Result<Output> {
    let stderr = child.stderr.take().map(|mut e| {
        std::thread::spawn(move || {
            let mut v = Vec::new();
            let _ = e.read_to_end(&mut v);
            v
        })
    });
    let mut stdout = Vec::new();
    if let Some(o) = child.stdout.take() {
        let mut r = BufReader::new(o);
        let mut line = String::new();
        while r.read_line(&mut line).context("read child output")? > 0 {
            on_line(line.trim_end());
            stdout.extend_from_slice(line.as_bytes());
            line.clear();
        }
    }
    let status = child.wait().context("wait for child")?;
    let stderr = stderr.and_then(|h| h.join().ok()).unwrap_or_default();
    Ok(Output {
        status,
        stdout,
        stderr,
    })
}

/// `{prefix}cpu_us_per_msg`, `ddsperf_cpu_us_per_msg` and `{prefix}cpu_ratio`, those
/// that were measured (`theirs`: ddsperf's CPU per message, see `ddsperf::Baseline`).
pub fn insert(m: &mut Metrics, prefix: &str, ours: &Window, theirs: Option<f64>) {
    let ours = ours.us_per_msg();
    if let Some(v) = ours {
        m.insert(format!("{prefix}cpu_us_per_msg"), v);
    }
    if let Some(v) = theirs {
        m.insert("ddsperf_cpu_us_per_msg".into(), v);
    }
    if let (Some(a), Some(b)) = (ours, theirs)
        && b > 0.0
    {
        m.insert(format!("{prefix}cpu_ratio"), a / b);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::process::{Command, Stdio};

    fn sh(script: &str) -> Child {
        Command::new("sh")
            .args(["-c", script])
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("sh")
    }

    fn sh_node(script: &str) -> NodeProcess {
        ratbot_node::testing::NodeCommand::new("sh", 0, "sh")
            .args(["-c", script])
            .stdout(ratbot_node::testing::Sink::Piped)
            .stderr(ratbot_node::testing::Sink::Piped)
            .try_spawn()
            .expect("sh")
    }

    #[test]
    fn ping_window_counts_cpu_between_marks() {
        // The "ping" burns CPU between its marks and is its own "pong", so the window holds
        // that CPU time whatever the scheduler does (about 0.3 s here; 50 ms is the floor).
        let mut ping = sh_node(&format!(
            "echo {WINDOW_START}; i=0; while [ $i -lt 200000 ]; do i=$((i+1)); done; \
             echo {WINDOW_END}; echo oops >&2; echo 'rtt_p50_us=100 rtt_n=50 lost=0'"
        ));
        let pid = ping.pid();
        let (out, w) = follow_ping(&mut ping, pid).expect("follow");
        assert!(out.status.success());
        assert!(String::from_utf8_lossy(&out.stdout).contains("rtt_n=50"));
        assert_eq!(String::from_utf8_lossy(&out.stderr).trim(), "oops");
        assert_eq!(w.messages, 50.0);
        let us = w.us_per_msg().expect("window");
        assert!(us >= 50_000.0 / 50.0, "{us} us/msg");
        let mut m = Metrics::new();
        insert(&mut m, "", &w, None);
        assert_eq!(m.get("cpu_us_per_msg"), Some(&us));
        assert!(!m.contains_key("cpu_ratio"));
        // Without marks there is no window.
        let (_, w) = follow_ping(&mut sh_node("echo rtt_n=50"), pid).expect("follow");
        assert!(w.us_per_msg().is_none());
    }

    #[test]
    fn ddsperf_window_sums_counts_after_the_first_line() {
        let line = |t: u32, cnt: u32| {
            format!(
                "[1] {t}.000  vm:2 size 320 mean 60.6us min 23.3us 50% 51.0us 90% 58.0us \
                 99% 156.0us max 1774.0us cnt {cnt}"
            )
        };
        let script = format!(
            "echo '{}'; echo '[1] 1.000  rss:7.4MB vcsw:1023'; echo '{}'; echo '{}'",
            line(1, 400),
            line(2, 480),
            line(3, 520)
        );
        let (_, w) = follow_ddsperf(sh(&script), std::process::id(), 320).expect("follow");
        assert_eq!(w.messages, 1000.0);
        assert!(w.us_per_msg().is_some());
        // No latency line for that size: no window.
        let (_, w) = follow_ddsperf(sh(&script), std::process::id(), 64).expect("follow");
        assert!(w.us_per_msg().is_none());
    }

    #[test]
    fn ratio_of_both() {
        let s = |cpu_s| CpuSample {
            at: std::time::Instant::now(),
            cpu_s,
        };
        let ours = Window {
            first: Some(s(1.0)),
            last: Some(s(1.2)),
            messages: 1000.0,
        };
        let theirs = Window {
            first: Some(s(0.0)),
            last: Some(s(0.1)),
            messages: 1000.0,
        };
        let mut m = Metrics::new();
        insert(&mut m, "", &ours, theirs.us_per_msg());
        assert!((m["cpu_us_per_msg"] - 200.0).abs() < 1e-6);
        assert!((m["ddsperf_cpu_us_per_msg"] - 100.0).abs() < 1e-6);
        assert!((m["cpu_ratio"] - 2.0).abs() < 1e-9);
        insert(&mut m, "listener_", &theirs, theirs.us_per_msg());
        assert!((m["listener_cpu_us_per_msg"] - 100.0).abs() < 1e-6);
        assert!((m["listener_cpu_ratio"] - 1.0).abs() < 1e-9);
        assert!(
            (m["cpu_ratio"] - 2.0).abs() < 1e-9,
            "the unprefixed keys stay"
        );
    }
}
