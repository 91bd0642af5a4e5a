//! DDS Security across the lab link (`launch-scripts/lab-net`): a keystore from
//! `launch-scripts/make-keystore.sh`, the robot's gait, spine and mock each with its own
//! enclave on `robot`, `ratbot-ctl` and `ratbot-record` with the laptop's on `laptop`.
//!
//! Part of the default test command; alone (after `launch-scripts/build.sh --debug`):
//!
//!     launch-scripts/netns-run cargo test -p ratbot-system-tests --test two_hosts_secured

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

use ratbot_bag::Bag;
use ratbot_node::ratbot_msgs::ratbot::GaitState;
use ratbot_system_tests::lab::Lab;
use ratbot_system_tests::{NodeProcess, bin_dir, domains};

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ratbot-2hs-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The default keystore plus `extra` enclaves (`PATH:ROLE`), in `dir/keystore`.
fn keystore(dir: &Path, extra: &[&str]) -> PathBuf {
    let ks = dir.join("keystore");
    let script = Path::new(env!("CARGO_MANIFEST_DIR")).join("../launch-scripts/make-keystore.sh");
    for args in std::iter::once(Vec::new()).chain(extra.iter().map(|e| vec!["--enclave", e])) {
        let out = Command::new(&script)
            .args(&args)
            .arg(&ks)
            .output()
            .expect("run make-keystore.sh");
        assert!(
            out.status.success(),
            "make-keystore.sh {args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    ks
}

/// Which credentials a node starts with.
#[derive(Clone, Copy)]
enum Creds<'a> {
    /// No security at all.
    Open,
    /// The SROS2 environment and the node's default enclave (its fully qualified name).
    Own,
    /// The SROS2 environment and `--enclave`.
    Enclave(&'a str),
}

/// The SROS2 environment of a node with `creds` of `ks`.
fn secure(cmd: &mut Command, ks: &Path, creds: Creds) {
    if let Creds::Open = creds {
        cmd.env_remove("ROS_SECURITY_ENABLE");
        return;
    }
    cmd.env("ROS_SECURITY_ENABLE", "true")
        .env("ROS_SECURITY_STRATEGY", "Enforce")
        .env("ROS_SECURITY_KEYSTORE", ks)
        .env_remove("ROS_SECURITY_ENCLAVE_OVERRIDE");
    if let Creds::Enclave(e) = creds {
        cmd.arg("--enclave").arg(e);
    }
}

impl Creds<'_> {
    fn label(&self) -> &str {
        match self {
            Creds::Open => "open",
            Creds::Own => "own",
            Creds::Enclave(e) => e,
        }
    }
}

fn start(
    lab: &Lab,
    host: &str,
    bin: &str,
    domain: u16,
    ks: &Path,
    creds: Creds,
    args: &[&str],
) -> NodeProcess {
    let mut cmd = lab.command(host, bin_dir().join(bin));
    cmd.env("ROS_DOMAIN_ID", domain.to_string())
        .args(["--dds-interfaces", "lab0"]);
    secure(&mut cmd, ks, creds);
    cmd.args(args);
    NodeProcess::spawn(&format!("{bin}@{host}"), domain, cmd)
}

/// Robot nodes on `robot`, each with its default enclave (`/ratbot_gait`, ...): `"gait"`
/// (standing), `"spine"`, `"mock"`.
fn secured_robot(lab: &Lab, domain: u16, ks: &Path, nodes: &[&str]) -> Vec<NodeProcess> {
    nodes
        .iter()
        .map(|n| {
            let bin = format!("ratbot-{n}");
            start(lab, "robot", &bin, domain, ks, Creds::Own, &[])
        })
        .collect()
}

/// The laptop's secured recorder of /gait/state and /gait/command into `bag`.
fn recorder(lab: &Lab, domain: u16, ks: &Path, bag: &Path) -> NodeProcess {
    let out = bag.to_str().expect("utf-8 path");
    let args = ["-o", out, "/gait/state", "/gait/command"];
    start(
        lab,
        "laptop",
        "ratbot-record",
        domain,
        ks,
        Creds::Own,
        &args,
    )
}

/// `ratbot-ctl gait --frequency 1.3` on the laptop with `creds`: (success, stderr).
fn ctl_gait(lab: &Lab, domain: u16, ks: &Path, creds: Creds, extra: &[&str]) -> (bool, String) {
    let mut cmd = lab.command("laptop", bin_dir().join("ratbot-ctl"));
    cmd.env("ROS_DOMAIN_ID", domain.to_string())
        .args(["--dds-interfaces", "lab0"]);
    secure(&mut cmd, ks, creds);
    cmd.args(["gait", "--frequency", "1.3"]).args(extra);
    let out = cmd.output().expect("run ratbot-ctl");
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// `ratbot-ctl gait --frequency 1.3 --repeat 5` (enclave /ratbot_ctl) on the laptop, as
/// a user drives: repeated, since a reader's keys can arrive after it matched and a
/// sample written before is lost (see the README). Until `watch` shows the gait at
/// 1.3 Hz or `timeout`; whether it did.
fn drive_until_trot(
    lab: &Lab,
    domain: u16,
    ks: &Path,
    watch: &mut NodeProcess,
    timeout: Duration,
) -> bool {
    let mut cmd = lab.command("laptop", bin_dir().join("ratbot-ctl"));
    cmd.env("ROS_DOMAIN_ID", domain.to_string())
        .args(["--dds-interfaces", "lab0"]);
    secure(&mut cmd, ks, Creds::Own);
    cmd.args([
        "gait",
        "--frequency",
        "1.3",
        "--wait",
        "60",
        "--subscribers",
        "1",
    ])
    .args(["--repeat", "5"]);
    let mut ctl = NodeProcess::spawn("ctl-drive", domain, cmd);
    let took = watch
        .wait_for_line(timeout, |l| echoed_frequency(l) == Some(1.3))
        .is_some();
    ctl.interrupt();
    took
}

fn stride_frequencies(bag: &Path) -> Vec<f64> {
    let bag = Bag::open(bag).unwrap_or_else(|e| panic!("{}: {e}", bag.display()));
    bag.messages()
        .expect("messages")
        .map(|m| m.expect("message"))
        .filter(|m| m.topic == "/gait/state")
        .map(|m| m.decode::<GaitState>(0).expect("decode").stride_frequency)
        .collect()
}

/// `ratbot-ctl echo /gait/state` on the laptop with `creds`: one JSON line per state on
/// its stdout.
fn watcher(lab: &Lab, domain: u16, ks: &Path, creds: Creds) -> NodeProcess {
    let mut cmd = lab.command("laptop", bin_dir().join("ratbot-ctl"));
    cmd.env("ROS_DOMAIN_ID", domain.to_string())
        .args(["--dds-interfaces", "lab0"]);
    secure(&mut cmd, ks, creds);
    cmd.args(["echo", "/gait/state"]);
    NodeProcess::spawn(&format!("watcher-{}", creds.label()), domain, cmd)
}

/// The stride frequency of an echoed /gait/state line.
fn echoed_frequency(line: &str) -> Option<f64> {
    let rest = line.split("\"stride_frequency\":").nth(1)?;
    rest.split([',', '}']).next()?.trim().parse().ok()
}

/// One secured graph at a time: each pair of secured participants runs a handshake and a
/// key exchange, and two graphs at once on a loaded 2-core machine took minutes to match.
static ONE_GRAPH: std::sync::Mutex<()> = std::sync::Mutex::new(());

/// Secured matching takes seconds per pair on a loaded machine: the laptop must hear
/// the robot before it commands.
const SECURED_MATCH: Duration = Duration::from_secs(90);

/// The secured laptop commands the secured gait and spine with one command (no
/// `--repeat`); its recording decodes as before. A
/// single command used to be lost: ratbot-ctl exited 0.5 s after the write, before the
/// repair of a sample written ahead of the readers' keys; it now waits for the
/// acknowledgements. (Laptop and robot start together; for the mock too and a late
/// laptop, see the next test.)
#[test]
fn secured_laptop_commands_the_secured_robot() {
    let _one = ONE_GRAPH.lock().unwrap_or_else(|e| e.into_inner());
    const DOMAIN: u16 = domains::TWO_HOSTS_SECURED_COMMAND;
    let Some(lab) = Lab::up("sec-cmd", false) else {
        return;
    };
    let dir = temp("cmd");
    let ks = keystore(&dir, &[]);
    let bag = dir.join("laptop.mcap");
    let mut robot = secured_robot(&lab, DOMAIN, &ks, &["gait", "spine"]);
    let mut rec = recorder(&lab, DOMAIN, &ks, &bag);
    // Gait, spine and the recorder matched, then one command (no third laptop
    // participant to watch: each one more makes the secured matching slower, see the
    // README).
    let (ok, err) = ctl_gait(
        &lab,
        DOMAIN,
        &ks,
        Creds::Own,
        &["--wait", "90", "--subscribers", "3"],
    );
    assert!(ok, "ratbot-ctl: {err}");
    assert!(
        !err.contains("acknowledged"),
        "the single command was not acknowledged: {err}"
    );
    std::thread::sleep(Duration::from_secs(5));
    for n in &mut robot {
        n.assert_running();
    }
    assert_eq!(
        rec.stop_by(libc::SIGINT, Duration::from_secs(20)),
        Some(0),
        "recorder: {}",
        rec.log_text()
    );
    let f = stride_frequencies(&bag);
    assert!(
        !f.is_empty(),
        "no /gait/state in the laptop's recording: {}",
        rec.log_text()
    );
    assert_eq!(
        f.last().copied(),
        Some(1.3),
        "the recording ends before the command took"
    );
    let commands = Bag::open(&bag)
        .expect("bag")
        .messages()
        .expect("messages")
        .filter(|m| m.as_ref().is_ok_and(|m| m.topic == "/gait/command"))
        .count();
    assert_eq!(commands, 1, "the one command, recorded once");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The whole robot graph (gait, spine, mock) secured, and the laptop joining once it
/// runs (failed before third_party/PATCHES.md patch 12: a late final handshake message
/// was ignored, so the gait never finished authenticating the laptop).
#[test]
fn laptop_joining_the_running_secured_graph_commands_it() {
    let _one = ONE_GRAPH.lock().unwrap_or_else(|e| e.into_inner());
    const DOMAIN: u16 = domains::TWO_HOSTS_SECURED_COMMAND;
    let Some(lab) = Lab::up("sec-full", false) else {
        return;
    };
    let dir = temp("full");
    let ks = keystore(&dir, &[]);
    let mut robot = secured_robot(&lab, DOMAIN, &ks, &["gait", "spine", "mock"]);
    let mut watch = watcher(&lab, DOMAIN, &ks, Creds::Own);
    assert!(
        watch
            .wait_for_line(SECURED_MATCH, |l| echoed_frequency(l).is_some())
            .is_some(),
        "the secured laptop heard no /gait/state"
    );
    std::thread::sleep(Duration::from_secs(15));
    assert!(
        drive_until_trot(&lab, DOMAIN, &ks, &mut watch, SECURED_MATCH),
        "the gait did not take the laptop's command"
    );
    for n in &mut robot {
        n.assert_running();
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// Neither a node without credentials nor a laptop enclave without the permission moves
/// the secured robot, and the unsecured one hears nothing; then the laptop's own enclave
/// does (so the robot was listening all along).
#[test]
fn an_unsecured_node_and_a_viewer_enclave_cannot_command() {
    let _one = ONE_GRAPH.lock().unwrap_or_else(|e| e.into_inner());
    const DOMAIN: u16 = domains::TWO_HOSTS_SECURED_INTRUDER;
    let Some(lab) = Lab::up("sec-intruder", false) else {
        return;
    };
    let dir = temp("intruder");
    let ks = keystore(&dir, &["/ratbot/viewer:viewer"]);
    let mut robot = secured_robot(&lab, DOMAIN, &ks, &["gait"]);
    let mut watch = watcher(&lab, DOMAIN, &ks, Creds::Own);
    let mut eavesdropper = watcher(&lab, DOMAIN, &ks, Creds::Open);
    assert!(
        watch
            .wait_for_line(SECURED_MATCH, |l| echoed_frequency(l).is_some())
            .is_some(),
        "the secured laptop heard no /gait/state: {}",
        watch.log_text()
    );

    // No credentials: it never matches the robot's readers; its commands go nowhere.
    let (ok, err) = ctl_gait(
        &lab,
        DOMAIN,
        &ks,
        Creds::Open,
        &[
            "--wait",
            "10",
            "--subscribers",
            "1",
            "--repeat",
            "5",
            "--for",
            "5",
        ],
    );
    assert!(ok, "unsecured ratbot-ctl: {err}");
    assert!(
        err.contains("0 of 1 subscribers"),
        "the unsecured ctl matched a reader: {err}"
    );
    // The viewer's permissions lack rt/gait/command: its writer is refused.
    let (ok, err) = ctl_gait(
        &lab,
        DOMAIN,
        &ks,
        Creds::Enclave("/ratbot/viewer"),
        &["--wait", "10"],
    );
    assert!(!ok, "the viewer enclave could publish /gait/command: {err}");
    for n in &mut robot {
        n.assert_running();
    }

    // The positive control: the laptop's own enclave commands.
    assert!(
        drive_until_trot(&lab, DOMAIN, &ks, &mut watch, Duration::from_secs(90)),
        "the laptop's own command did not take"
    );
    watch.interrupt();
    let states: Vec<f64> = watch
        .stdout_text()
        .lines()
        .filter_map(echoed_frequency)
        .collect();
    let first_trot = states
        .iter()
        .position(|&f| f == 1.3)
        .unwrap_or(states.len());
    // 15 s of intruders at 200 states/s.
    assert!(
        first_trot > 1000,
        "only {first_trot} states before the laptop's command"
    );
    assert!(
        states[..first_trot].iter().all(|&f| f == 0.0),
        "the robot moved before the laptop's command"
    );
    eavesdropper.assert_running();
    eavesdropper.interrupt();
    let heard: Vec<String> = eavesdropper
        .stdout_text()
        .lines()
        .filter(|l| echoed_frequency(l).is_some())
        .map(str::to_string)
        .collect();
    assert!(
        heard.is_empty(),
        "an unsecured node received /gait/state: {heard:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// With `Enforce`, a node whose enclave is missing or lacks a file refuses to start,
/// naming what is missing (before it opens any participant).
#[test]
fn a_node_without_its_enclave_files_refuses_to_start() {
    let dir = temp("refuse");
    let ks = keystore(&dir, &[]);
    std::fs::remove_file(ks.join("enclaves/ratbot_spine/permissions.p7s")).expect("rm");
    for (enclave, want) in [
        ("/ratbot/nobody", "enclaves/ratbot/nobody"),
        ("/ratbot_spine", "permissions.p7s"),
    ] {
        let mut cmd = Command::new(bin_dir().join("ratbot-gait"));
        cmd.env("ROS_DOMAIN_ID", domains::SECURITY_REFUSAL.to_string());
        secure(&mut cmd, &ks, Creds::Enclave(enclave));
        let mut p = NodeProcess::spawn("gait-refused", domains::SECURITY_REFUSAL, cmd);
        let status = p.wait_exit(Duration::from_secs(20)).expect("it must exit");
        assert!(!status.success());
        let log = p.log_text();
        assert!(
            log.contains(want),
            "{enclave}: the refusal does not name {want}: {log}"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// The laptop records everything (`ratbot-record --all`) from the secured robot: its
/// enclave (`operator`) may not subscribe to `/joint_commands`, so that one topic is
/// refused by its own access control and named in the log, while the gait's state and
/// the robot-internal `/joint_states` are recorded. `ratbot-ctl echo
/// /joint_commands` with the laptop's enclave fails the same way. (A peer that skipped its
/// own check would meet the robot's: rustdds checks a remote reader's permissions,
/// `check_remote_datareader`. Unsecured, the servo commands cross only when a laptop asks:
/// `two_hosts.rs` `joint_commands_stay_on_the_robot`.)
#[test]
fn the_laptop_recording_everything_gets_no_joint_commands() {
    let _one = ONE_GRAPH.lock().unwrap_or_else(|e| e.into_inner());
    const DOMAIN: u16 = domains::TWO_HOSTS_SECURED_RECORD_ALL;
    let Some(lab) = Lab::up("sec-all", false) else {
        return;
    };
    let dir = temp("all");
    let ks = keystore(&dir, &[]);
    let bag = dir.join("laptop.mcap");
    let mut robot = secured_robot(&lab, DOMAIN, &ks, &["gait", "spine", "mock"]);
    let out = bag.to_str().expect("utf-8 path");
    let mut rec = start(
        &lab,
        "laptop",
        "ratbot-record",
        DOMAIN,
        &ks,
        Creds::Own,
        &["--all", "-o", out],
    );
    let refused = rec
        .wait_for_line(SECURED_MATCH, |l| {
            l.contains("not recorded") && l.contains("/joint_commands")
        })
        .unwrap_or_else(|| {
            panic!(
                "the recorder did not refuse /joint_commands: {}",
                rec.log_text()
            )
        });
    eprintln!("recorder: {refused}");
    let recording = |rec: &NodeProcess, topic: &str| {
        rec.log_text()
            .lines()
            .any(|l| l.contains("recording topic") && l.contains(&format!("{topic} ")))
    };
    for _ in 0..60 {
        if recording(&rec, "/joint_states") && recording(&rec, "/gait/state") {
            break;
        }
        std::thread::sleep(Duration::from_secs(1));
    }
    std::thread::sleep(Duration::from_secs(20));
    let mut echo = lab.command("laptop", bin_dir().join("ratbot-ctl"));
    echo.env("ROS_DOMAIN_ID", DOMAIN.to_string())
        .args(["--dds-interfaces", "lab0"]);
    secure(&mut echo, &ks, Creds::Own);
    echo.args(["echo", "/joint_commands", "--count", "1"]);
    let mut echo = NodeProcess::spawn("ctl-echo-jc", DOMAIN, echo);
    let status = echo
        .wait_exit(Duration::from_secs(30))
        .expect("ratbot-ctl echo /joint_commands must exit");
    assert!(
        !status.success(),
        "the laptop's enclave echoed /joint_commands: {}",
        echo.log_text()
    );
    for n in &mut robot {
        n.assert_running();
    }
    // Up to 20 s for the clean exit: eleven secured readers take long to close here.
    assert_eq!(
        rec.stop_by(libc::SIGINT, Duration::from_secs(20)),
        Some(0),
        "recorder: {}",
        rec.log_text()
    );
    eprintln!("{}", rec.log_text().lines().last().unwrap_or(""));
    let b = Bag::open(&bag).unwrap_or_else(|e| panic!("{}: {e}", bag.display()));
    let mut per_topic = std::collections::BTreeMap::<String, usize>::new();
    for m in b.messages().expect("messages") {
        *per_topic.entry(m.expect("message").topic).or_default() += 1;
    }
    eprintln!("laptop recording, --all: {per_topic:?}");
    assert!(!per_topic.contains_key("/joint_commands"), "{per_topic:?}");
    // Presence only, of the mock's (robot-internal) joint states and of the gait's or the
    // spine's state: eleven secured readers of debug builds on 2 cores get a
    // load-dependent share (/imu/data 22-64 of about 12,000 samples in 25 s), and a
    // reliable secured stream can stall at its first samples for good, as /diagnostics
    // always does (README, DDS Security, "What does not work"): /spine/state was missing
    // from 1 of 6 runs, and /gait/state from 1 full-suite CI run of 2026-12-24 (it passed
    // alone 3 of 3 times right after).
    assert!(
        per_topic.contains_key("/joint_states"),
        "/joint_states missing from the laptop's --all recording: {per_topic:?}"
    );
    assert!(
        ["/gait/state", "/spine/state"]
            .iter()
            .any(|topic| per_topic.contains_key(*topic)),
        "neither /gait/state nor /spine/state in the laptop's --all recording: {per_topic:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
