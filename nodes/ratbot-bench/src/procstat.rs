//! Peak RSS (`/proc/<pid>/status`) and CPU time (the process CPU-time clock, or
//! `/proc/<pid>/stat`) of a process.

use std::time::Instant;

use anyhow::{Context, Result};

/// Linux reports utime/stime in USER_HZ ticks, which is 100 on every Linux ABI.
const USER_HZ: f64 = 100.0;

/// One reading of a process's CPU time.
#[derive(Debug, Clone, Copy)]
pub struct CpuSample {
    pub at: Instant,
    pub cpu_s: f64,
}

/// CPU time of `pid` (every thread, those that ended included), seconds: its CPU-time
/// clock in nanoseconds where the kernel gives it, else utime + stime. Those count in
/// 10 ms ticks, and a 5 s run of a node at 2 % is 10 of them: one tick is 10 %.
pub fn cpu(pid: u32) -> Result<CpuSample> {
    if let Some(cpu_s) = process_clock_s(pid) {
        return Ok(CpuSample {
            at: Instant::now(),
            cpu_s,
        });
    }
    stat_cpu(pid)
}

/// utime + stime of `pid` from `/proc/<pid>/stat`, seconds.
fn stat_cpu(pid: u32) -> Result<CpuSample> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/stat"))
        .with_context(|| format!("read /proc/{pid}/stat"))?;
    Ok(CpuSample {
        at: Instant::now(),
        cpu_s: parse_stat_cpu(&text).with_context(|| format!("parse /proc/{pid}/stat"))?,
    })
}

/// The process CPU-time clock of `pid` (`clock_getcpuclockid(3)`), seconds.
fn process_clock_s(pid: u32) -> Option<f64> {
    let pid = libc::pid_t::try_from(pid).ok()?;
    let mut clock: libc::clockid_t = 0;
    // SAFETY: both are plain out-parameters on our stack.
    if unsafe { libc::clock_getcpuclockid(pid, &mut clock) } != 0 {
        return None;
    }
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: as above.
    if unsafe { libc::clock_gettime(clock, &mut ts) } != 0 {
        return None;
    }
    Some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

/// The process's share of one core between two samples, percent.
pub fn share_pct(a: CpuSample, b: CpuSample) -> f64 {
    let wall = b.at.duration_since(a.at).as_secs_f64();
    if wall <= 0.0 {
        return f64::NAN;
    }
    100.0 * (b.cpu_s - a.cpu_s) / wall
}

/// Peak resident set (VmHWM) of `pid`, MB (10^6 bytes).
pub fn peak_rss_mb(pid: u32) -> Result<f64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status"))
        .with_context(|| format!("read /proc/{pid}/status"))?;
    parse_vmhwm_kb(&text)
        .map(|kb| kb * 1024.0 / 1e6)
        .with_context(|| format!("no VmHWM in /proc/{pid}/status"))
}

fn parse_stat_cpu(stat: &str) -> Option<f64> {
    // The command name (field 2) is in parentheses and may hold spaces: split after it.
    let rest = &stat[stat.rfind(')')? + 1..];
    let fields: Vec<&str> = rest.split_whitespace().collect();
    // After the name: state is field 3, so utime (14) and stime (15) are at 11 and 12.
    let utime: f64 = fields.get(11)?.parse().ok()?;
    let stime: f64 = fields.get(12)?.parse().ok()?;
    Some((utime + stime) / USER_HZ)
}

fn parse_vmhwm_kb(status: &str) -> Option<f64> {
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_proc_text() {
        let stat = "1234 (ratbot gait) S 1 2 3 4 5 6 7 8 9 10 250 50 0 0 20 0 5 0 100 0 0";
        assert_eq!(parse_stat_cpu(stat), Some(3.0));
        assert_eq!(parse_stat_cpu("garbage"), None);
        let status = "Name:\tx\nVmPeak:\t  100 kB\nVmHWM:\t    9876 kB\nVmRSS:\t 9000 kB\n";
        assert_eq!(parse_vmhwm_kb(status), Some(9876.0));
        assert_eq!(parse_vmhwm_kb("Name: x\n"), None);
    }

    #[test]
    fn reads_own_process() {
        let me = std::process::id();
        assert!(peak_rss_mb(me).expect("rss") > 0.0);
        let a = cpu(me).expect("cpu");
        let mut x = 0u64;
        for i in 0..2_000_000u64 {
            x = x.wrapping_add(i * i);
        }
        std::hint::black_box(x);
        let b = cpu(me).expect("cpu");
        assert!(share_pct(a, b) >= 0.0);
    }

    #[test]
    fn the_process_clock_of_a_child_agrees_with_its_ticks() {
        let mut child = std::process::Command::new("sh")
            .args(["-c", "while :; do :; done"])
            .spawn()
            .expect("spawn a busy shell");
        let pid = child.id();
        let clock_a = process_clock_s(pid).expect("the process clock of a child");
        let ticks_a = stat_cpu(pid).expect("stat").cpu_s;
        std::thread::sleep(std::time::Duration::from_millis(400));
        let clock_b = process_clock_s(pid).expect("the process clock of a child");
        let ticks_b = stat_cpu(pid).expect("stat").cpu_s;
        let _ = child.kill();
        let _ = child.wait();
        let (by_clock, by_ticks) = (clock_b - clock_a, ticks_b - ticks_a);
        // A busy child on a shared machine gets some of the 400 ms, never more.
        assert!(
            by_clock > 0.05 && by_clock < 0.45,
            "{by_clock} s by the clock"
        );
        assert!(
            (by_clock - by_ticks).abs() < 0.03,
            "{by_clock} s by the clock, {by_ticks} s by ticks"
        );
    }
}
