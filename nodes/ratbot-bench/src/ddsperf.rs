//! Cyclone DDS's `ddsperf` ping/pong as the reference, parsed from its per-second lines:
//! `[pid] T  peer size S mean Xus min Xus 50% Xus 90% Xus 99% Xus max Xus cnt N`.
//!
//! ddsperf prints HALF the round trip (`process_pong` records `(tnow - tsent) / 2`), so
//! every value is doubled here to compare with our round trips. It keeps no raw samples
//! across seconds, so the run's p50/p90/p99 are the medians of the per-second values and
//! max is the largest per-second max.

use std::process::{Command, Stdio};
use std::time::Duration;

use anyhow::{Context, Result};

use crate::cpu;
use crate::stats::{Summary, median};

/// Runs `ddsperf pong` and `ddsperf ping RATE size SIZE` for `duration` on `domain`,
/// both under `chrt -f PRIO` when `rt` is given: the round trips, and the pong's CPU per
/// echoed message. `Ok(None)` if ddsperf is not installed.
pub fn run(
    domain: u16,
    hz: f64,
    size: usize,
    duration: Duration,
    rt: Option<u8>,
) -> Result<Option<(Summary, cpu::Window)>> {
    if Command::new("ddsperf")
        .arg("help")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_err()
    {
        return Ok(None);
    }
    let secs = duration.as_secs().max(2) + 1;
    let dom = domain.to_string();
    let mut pong = ddsperf(rt)
        .args(["-i", &dom, "-D", &(secs + 2).to_string(), "pong"])
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .context("start ddsperf pong")?;
    let ping = ddsperf(rt)
        .args([
            "-i",
            &dom,
            "-D",
            &secs.to_string(),
            "ping",
            &format!("{}Hz", hz.round()),
            "size",
            &size.to_string(),
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .context("start ddsperf ping")
        .and_then(|ping| cpu::follow_ddsperf(ping, pong.id(), size));
    let _ = pong.kill();
    let _ = pong.wait();
    let (out, window) = ping?;
    let text = String::from_utf8_lossy(&out.stdout).into_owned();
    let rtt = parse(&text, size)
        .with_context(|| format!("no latency lines in ddsperf output:\n{text}"))?;
    Ok(Some((rtt, window)))
}

/// ddsperf's figures from the runs that bracket ours, one before our passes and one after:
/// the mean of each (of the maxima, the larger), so that the machine's drift over our runs (its speed changes within
/// minutes on a shared VM) falls on both sides of every ratio.
#[derive(Debug, Clone, PartialEq)]
pub struct Baseline {
    pub rtt: Summary,
    pub cpu_us_per_msg: Option<f64>,
    /// The last run's CPU per message over the first's: how far the machine moved.
    pub cpu_drift: Option<f64>,
}

impl Baseline {
    /// `None` without a run (ddsperf not installed).
    pub fn of(runs: &[(Summary, cpu::Window)]) -> Option<Self> {
        let n = runs.len() as f64;
        if runs.is_empty() {
            return None;
        }
        let mean = |f: fn(&Summary) -> f64| runs.iter().map(|(s, _)| f(s)).sum::<f64>() / n;
        let cpus: Vec<f64> = runs.iter().filter_map(|(_, w)| w.us_per_msg()).collect();
        let cpu_drift = match cpus.as_slice() {
            [first, .., last] if *first > 0.0 => Some(last / first),
            _ => None,
        };
        Some(Self {
            rtt: Summary {
                count: runs.iter().map(|(s, _)| s.count).sum(),
                p50_us: mean(|s| s.p50_us),
                p90_us: mean(|s| s.p90_us),
                p99_us: mean(|s| s.p99_us),
                max_us: runs.iter().map(|(s, _)| s.max_us).fold(0.0, f64::max),
            },
            cpu_us_per_msg: (!cpus.is_empty())
                .then(|| cpus.iter().sum::<f64>() / cpus.len() as f64),
            cpu_drift,
        })
    }
}

/// The pong count of a per-second latency line for `size`-byte samples (`... cnt N`).
pub fn line_count(line: &str, size: usize) -> Option<usize> {
    if !line.contains(&format!(" size {size} mean ")) {
        return None;
    }
    line.rsplit("cnt ").next()?.trim().parse().ok()
}

/// `ddsperf`, or `chrt -f PRIO ddsperf` (util-linux) for a real-time run.
fn ddsperf(rt: Option<u8>) -> Command {
    match rt {
        None => Command::new("ddsperf"),
        Some(p) => {
            let mut c = Command::new("chrt");
            c.args(["-f", &p.to_string(), "ddsperf"]);
            c
        }
    }
}

/// Round-trip summary from ddsperf's output (values doubled, see the module doc).
pub fn parse(text: &str, size: usize) -> Option<Summary> {
    let (mut p50, mut p90, mut p99, mut max, mut n) = (vec![], vec![], vec![], 0.0f64, 0usize);
    let size_tag = format!(" size {size} mean ");
    // The first second includes discovery and matching; skip it when there are more.
    let lines: Vec<&str> = text.lines().filter(|l| l.contains(&size_tag)).collect();
    let skip = usize::from(lines.len() > 2);
    for line in &lines[skip..] {
        let val = |key: &str| -> Option<f64> {
            let rest = &line[line.find(key)? + key.len()..];
            rest.split_whitespace()
                .next()?
                .trim_end_matches("us")
                .parse()
                .ok()
        };
        let cnt = line_count(line, size);
        if let (Some(a), Some(b), Some(c), Some(m), Some(k)) =
            (val(" 50% "), val(" 90% "), val(" 99% "), val(" max "), cnt)
        {
            p50.push(2.0 * a);
            p90.push(2.0 * b);
            p99.push(2.0 * c);
            max = max.max(2.0 * m);
            n += k;
        }
    }
    if p50.is_empty() {
        return None;
    }
    Some(Summary {
        count: n,
        p50_us: median(&p50),
        p90_us: median(&p90),
        p99_us: median(&p99),
        max_us: max,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(p50: f64, p99: f64, max: f64, cpu_us: Option<f64>) -> (Summary, cpu::Window) {
        let s = Summary {
            count: 1000,
            p50_us: p50,
            p90_us: p50,
            p99_us: p99,
            max_us: max,
        };
        (s, cpu::Window::with_us_per_msg(cpu_us))
    }

    #[test]
    fn the_baseline_is_the_mean_of_the_bracketing_runs() {
        let b = Baseline::of(&[
            run(100.0, 300.0, 900.0, Some(40.0)),
            run(120.0, 500.0, 700.0, Some(60.0)),
        ])
        .expect("two runs");
        assert_eq!(b.rtt.p50_us, 110.0);
        assert_eq!(b.rtt.p99_us, 400.0);
        assert_eq!(b.rtt.max_us, 900.0);
        assert_eq!(b.rtt.count, 2000);
        assert!((b.cpu_us_per_msg.expect("cpu") - 50.0).abs() < 1e-9);
        assert!((b.cpu_drift.expect("drift") - 1.5).abs() < 1e-9);

        let one = Baseline::of(&[run(100.0, 300.0, 900.0, Some(40.0))]).expect("one run");
        assert_eq!(one.rtt.p50_us, 100.0);
        assert!((one.cpu_us_per_msg.expect("cpu") - 40.0).abs() < 1e-9);
        assert_eq!(one.cpu_drift, None);

        // A run whose CPU window never closed counts for the round trip only.
        let half = Baseline::of(&[
            run(100.0, 300.0, 900.0, None),
            run(120.0, 500.0, 700.0, Some(60.0)),
        ])
        .expect("two runs");
        assert!((half.cpu_us_per_msg.expect("cpu") - 60.0).abs() < 1e-9);
        assert_eq!(half.cpu_drift, None);
        assert!(Baseline::of(&[]).is_none());
    }

    #[test]
    fn parses_and_doubles() {
        let text = "\
[1] participant vm:2: new
[1] 1.000  vm:2 size 320 mean 60.6us min 23.3us 50% 51.0us 90% 58.0us 99% 156.0us max 1774.0us cnt 483
[1] 1.000  rss:7.4MB vcsw:1023 ivcsw:109 ddsperf:2%+2%
[1] 2.000  vm:2 size 320 mean 87.2us min 31.1us 50% 56.0us 90% 71.0us 99% 1129.0us max 2472.0us cnt 486
[1] 3.000  vm:2 size 320 mean 81.6us min 29.9us 50% 52.0us 90% 62.0us 99% 1040.0us max 3726.0us cnt 445
";
        let s = parse(text, 320).expect("parsed");
        // First second skipped; medians of (56, 52) and so on, doubled.
        assert_eq!(s.p50_us, 108.0);
        assert_eq!(s.p90_us, 133.0);
        assert_eq!(s.p99_us, 2169.0);
        assert_eq!(s.max_us, 7452.0);
        assert_eq!(s.count, 931);
        assert!(parse("nothing", 320).is_none());
        assert!(parse(text, 64).is_none());
    }
}
