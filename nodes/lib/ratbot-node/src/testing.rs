//! Helpers for tests that open DDS participants, and the test kit every crate's
//! multi-process tests share: [`NodeProcess`] (a node binary started in a test's own DDS
//! domain, its output in a log file, stopped when dropped) and [`bin_dir`].

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

/// Environment marker set by `launch-scripts/netns-run` inside its private network namespace.
pub const NETNS_MARKER: &str = "NETNS_RUN_INSIDE";

/// Panics with instructions unless running inside `launch-scripts/netns-run`.
///
/// DDS discovery multicasts; outside the private namespace it would reach the host network.
pub fn require_netns() {
    if std::env::var(NETNS_MARKER).as_deref() != Ok("1") {
        panic!(
            "this test opens DDS participants and must run inside the private loopback-only \
             network namespace: run `launch-scripts/netns-run cargo test -p ratbot-node` \
             (from the workspace root)"
        );
    }
}

/// Where cargo put the workspace's binaries for this profile.
pub fn bin_dir() -> PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    // target/<profile>/deps/<test> -> target/<profile>
    exe.parent()
        .and_then(|deps| deps.parent())
        .expect("target/<profile> above the test executable")
        .to_path_buf()
}

/// A child process that is stopped (SIGINT, then SIGKILL) when dropped.
pub struct NodeProcess {
    pub name: String,
    child: Child,
    pub log: PathBuf,
}

impl NodeProcess {
    /// Starts `target/<profile>/<bin> args...` with `ROS_DOMAIN_ID=domain`.
    pub fn start(bin: &str, domain: u16, args: &[&str]) -> Self {
        require_netns();
        let path = bin_dir().join(bin);
        assert!(
            path.exists(),
            "{} is not built: run the tests with launch-scripts/test.sh (it builds every binary first)",
            path.display()
        );
        let mut cmd = Command::new(&path);
        cmd.args(args).env("ROS_DOMAIN_ID", domain.to_string());
        Self::spawn(bin, domain, cmd)
    }

    /// Starts `cmd` with its output in a log file named after `name` and `domain`.
    pub fn spawn(name: &str, domain: u16, mut cmd: Command) -> Self {
        require_netns();
        let log = std::env::temp_dir().join(format!(
            "ratbot-test-{}-{domain}-{}.log",
            name.replace('/', "_"),
            std::process::id()
        ));
        let file = std::fs::File::create(&log).expect("log file");
        let child = cmd
            .stdin(Stdio::null())
            .stdout(file.try_clone().expect("log file"))
            .stderr(file)
            .spawn()
            .unwrap_or_else(|e| panic!("start {name}: {e}"));
        NodeProcess {
            name: name.to_string(),
            child,
            log,
        }
    }

    /// Panics (with the node's log) if the process has exited.
    pub fn assert_running(&mut self) {
        if let Ok(Some(status)) = self.child.try_wait() {
            let log = std::fs::read_to_string(&self.log).unwrap_or_default();
            panic!("{} exited with {status}; log:\n{log}", self.name);
        }
    }

    /// The exit status, if the process has exited.
    pub fn try_wait(&mut self) -> std::io::Result<Option<std::process::ExitStatus>> {
        self.child.try_wait()
    }

    /// Whether the process is still running.
    pub fn running(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(None))
    }

    /// SIGKILL, for tests that need no clean exit.
    pub fn kill(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }

    /// Sends SIGINT and waits up to 5 s for a clean exit; returns the exit code.
    pub fn interrupt(&mut self) -> Option<i32> {
        let pid = self.child.id() as i32;
        // SAFETY: plain kill(2) on our own child's pid.
        unsafe { libc::kill(pid, libc::SIGINT) };
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if let Ok(Some(status)) = self.child.try_wait() {
                return status.code();
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
        None
    }

    /// The process id.
    pub fn pid(&self) -> u32 {
        self.child.id()
    }

    /// Resident set size now, bytes (`VmRSS` in `/proc/<pid>/status`); 0 if unreadable.
    pub fn rss_bytes(&self) -> u64 {
        std::fs::read_to_string(format!("/proc/{}/status", self.child.id()))
            .ok()
            .and_then(|s| {
                s.lines()
                    .find_map(|l| l.strip_prefix("VmRSS:"))
                    .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
            })
            .map(|kb| kb * 1024)
            .unwrap_or(0)
    }

    pub fn log_text(&self) -> String {
        std::fs::read_to_string(&self.log).unwrap_or_default()
    }
}

impl Drop for NodeProcess {
    fn drop(&mut self) {
        if let Ok(None) = self.child.try_wait() {
            self.interrupt();
        }
    }
}
