//! Two test hosts, `robot` and `laptop` (and a `wifi` peer), made by
//! `launch-scripts/lab-net` inside the private namespace of `launch-scripts/netns-run`.
//!
//! Addresses (RFC 2544, 198.18.0.0/15): robot `lab0` 198.18.0.1, laptop `lab0` 198.18.0.2;
//! with the wifi link, robot `wifi0` 198.19.0.1 and the `wifi` host 198.19.0.2.
//! [`Lab::up`] returns `None` (after printing why) where the hosts cannot be made: no
//! namespaces, no iproute2, no nftables/iptables. Dropping the [`Lab`] stops every
//! process left on its hosts.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::Duration;

use crate::{NodeProcess, bin_dir};

/// Exit status of `lab-net` when the hosts cannot be made here.
pub const SKIP_STATUS: i32 = 77;

pub const ROBOT_LAB_ADDR: &str = "198.18.0.1";
pub const LAPTOP_LAB_ADDR: &str = "198.18.0.2";
pub const ROBOT_WIFI_ADDR: &str = "198.19.0.1";
pub const WIFI_PEER_ADDR: &str = "198.19.0.2";

/// The running hosts; `lab-net down` on drop.
pub struct Lab {
    dir: PathBuf,
}

/// `launch-scripts/lab-net` of this checkout.
pub fn script() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("workspace root")
        .join("launch-scripts/lab-net")
}

impl Lab {
    /// Makes the hosts (with the `wifi` link when `wifi`); `None` with a printed reason
    /// where this machine cannot. `name` keeps concurrent tests apart.
    pub fn up(name: &str, wifi: bool) -> Option<Lab> {
        ratbot_node::testing::require_netns();
        let dir = std::env::temp_dir().join(format!("ratbot-lab-{name}-{}", std::process::id()));
        // A leftover of an earlier run with this pid: its hosts are gone with that run.
        let _ = std::fs::remove_dir_all(&dir);
        let mut cmd = Command::new(script());
        cmd.arg("--dir").arg(&dir).arg("up");
        if wifi {
            cmd.arg("--wifi");
        }
        let out = cmd.output().expect("run launch-scripts/lab-net");
        match out.status.code() {
            Some(0) => Some(Lab { dir }),
            Some(SKIP_STATUS) => {
                eprintln!(
                    "SKIPPED: two-host test: {}",
                    String::from_utf8_lossy(&out.stderr).trim()
                );
                None
            }
            _ => panic!(
                "lab-net up failed ({}): {}",
                out.status,
                String::from_utf8_lossy(&out.stderr)
            ),
        }
    }

    pub fn dir(&self) -> &Path {
        &self.dir
    }

    fn run(&self, args: &[&str]) -> String {
        let out = Command::new(script())
            .arg("--dir")
            .arg(&self.dir)
            .args(args)
            .output()
            .expect("run launch-scripts/lab-net");
        assert!(
            out.status.success(),
            "lab-net {args:?} failed ({}): {}",
            out.status,
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8_lossy(&out.stdout).into_owned()
    }

    /// A command that runs `program` on `host` (the process keeps the pid: nsenter execs).
    pub fn command(&self, host: &str, program: impl AsRef<std::ffi::OsStr>) -> Command {
        let mut c = Command::new(script());
        c.arg("--dir")
            .arg(&self.dir)
            .arg("exec")
            .arg(host)
            .arg(program);
        c
    }

    /// Starts the workspace binary `bin` on `host` in DDS domain `domain`.
    pub fn start(&self, host: &str, bin: &str, domain: u16, args: &[&str]) -> NodeProcess {
        let path = bin_dir().join(bin);
        assert!(
            path.exists(),
            "{} is not built: run the tests with launch-scripts/test.sh (it builds every binary first)",
            path.display()
        );
        let mut cmd = self.command(host, &path);
        cmd.args(args).env("ROS_DOMAIN_ID", domain.to_string());
        NodeProcess::spawn(&format!("{bin}@{host}"), domain, cmd)
    }

    /// Cuts (`up == false`) or restores a link: `"lab"` or `"wifi"`.
    pub fn link(&self, link: &str, up: bool) {
        self.run(&["link", link, if up { "up" } else { "down" }]);
    }

    /// Random loss of `percent` % each way on a link (0 removes it).
    pub fn loss(&self, link: &str, percent: f64) {
        self.run(&["loss", link, &format!("{percent}")]);
    }

    /// Starts `ratbot-rtps-topics` on `host`'s `iface` for `seconds`: which topics cross
    /// it. Start it before the peers on the other side (it learns topics from their
    /// discovery); [`TopicsCrossing::wait`] for the counts.
    pub fn topics(&self, host: &str, iface: &str, seconds: f64) -> TopicsCrossing {
        let mut cmd = self.command(host, bin_dir().join("ratbot-rtps-topics"));
        cmd.args(["--iface", iface, "--seconds", &seconds.to_string()]);
        let p = NodeProcess::spawn(&format!("rtps-topics@{host}"), 0, cmd);
        // The raw socket must be open before what it should see starts.
        std::thread::sleep(Duration::from_millis(300));
        TopicsCrossing {
            p,
            seconds,
            host: host.to_string(),
        }
    }

    /// Starts counting RTPS packets in and out of `iface` on `host`.
    pub fn rtps_count(&self, host: &str, iface: &str) {
        self.run(&["rtps-count", host, iface]);
    }

    /// RTPS packets `(in, out)` of `iface` on `host` since [`Lab::rtps_count`].
    pub fn rtps_read(&self, host: &str, iface: &str) -> (u64, u64) {
        let s = self.run(&["rtps-read", host, iface]);
        let field = |k: &str| {
            s.split_whitespace()
                .find_map(|w| w.strip_prefix(k))
                .and_then(|v| v.parse().ok())
                .unwrap_or_else(|| panic!("lab-net rtps-read said {s:?}"))
        };
        (field("in="), field("out="))
    }
}

impl Drop for Lab {
    fn drop(&mut self) {
        let _ = Command::new(script())
            .arg("--dir")
            .arg(&self.dir)
            .arg("down")
            .stdin(Stdio::null())
            .status();
    }
}

/// A running `ratbot-rtps-topics` ([`Lab::topics`]).
pub struct TopicsCrossing {
    p: NodeProcess,
    seconds: f64,
    host: String,
}

/// What crossed an interface: per topic and direction (`out`), the DATA/DATA_FRAG,
/// HEARTBEAT and GAP submessages of its writers, and the writers announced per topic.
#[derive(Debug, Default)]
pub struct Crossed {
    pub rows: Vec<(String, bool, u64, u64, u64)>,
    pub announced: Vec<(String, usize)>,
}

impl Crossed {
    /// (data, heartbeat, gap) of `topic` in one direction.
    pub fn counts(&self, topic: &str, out: bool) -> (u64, u64, u64) {
        self.rows
            .iter()
            .find(|r| r.0 == topic && r.1 == out)
            .map(|r| (r.2, r.3, r.4))
            .unwrap_or_default()
    }

    /// How many writers of `topic` announced themselves across the interface.
    pub fn writers(&self, topic: &str) -> usize {
        self.announced
            .iter()
            .find(|a| a.0 == topic)
            .map_or(0, |a| a.1)
    }
}

impl TopicsCrossing {
    /// Waits for the count to end; panics with the log if it failed.
    pub fn wait(mut self) -> Crossed {
        let status = self
            .p
            .wait_exit(Duration::from_secs_f64(self.seconds + 30.0))
            .unwrap_or_else(|| panic!("ratbot-rtps-topics@{} did not end", self.host));
        let out = self.p.stdout_text();
        assert!(
            status.success(),
            "ratbot-rtps-topics@{}: {}",
            self.host,
            self.p.log_text()
        );
        let mut c = Crossed::default();
        for line in out.lines() {
            if let Some(rest) = line.strip_prefix("announced:") {
                for w in rest.split_whitespace() {
                    let (t, n) = w.rsplit_once('*').unwrap_or((w, "1"));
                    c.announced.push((t.to_string(), n.parse().unwrap_or(1)));
                }
                continue;
            }
            let f: Vec<&str> = line.split_whitespace().collect();
            let num = |k: &str| {
                f.iter()
                    .find_map(|w| w.strip_prefix(k))
                    .and_then(|v| v.parse().ok())
                    .unwrap_or(0)
            };
            if f.len() == 5 {
                c.rows.push((
                    f[0].to_string(),
                    f[1] == "out",
                    num("data="),
                    num("heartbeat="),
                    num("gap="),
                ));
            }
        }
        c
    }
}
