//! The robot and a laptop as two hosts on a lab link (`launch-scripts/lab-net`, inside
//! the private namespace): gait, spine and the mock on `robot`, `ratbot-ctl` and
//! `ratbot-record` on `laptop`. Skipped with a message where the hosts
//! cannot be made (no namespaces, no iproute2, no nftables/iptables).

use std::path::{Path, PathBuf};
use std::time::Duration;

use ratbot_bag::{Bag, BagMessage};
use ratbot_node::ratbot_msgs::diagnostic_msgs::DiagnosticArray;
use ratbot_node::ratbot_msgs::ratbot::{GaitState, SpineState};
use ratbot_node::ratbot_msgs::rcl_interfaces::Log;
use ratbot_system_tests::lab::Lab;
use ratbot_system_tests::{NodeProcess, domains};

/// SIGINT to the laptop's recorder, and up to 20 s for its clean exit (it writes the
/// file's summary; on a loaded machine that has taken more than the default 5 s).
fn stop_recorder(rec: &mut NodeProcess) -> Option<i32> {
    rec.stop_by(libc::SIGINT, Duration::from_secs(20))
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("ratbot-2h-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("temp dir");
    d
}

/// The robot's graph: gait (standing), spine, mock; every node pinned to the lab link.
fn robot_graph(lab: &Lab, domain: u16, gait_args: &[&str]) -> Vec<NodeProcess> {
    let pin = ["--dds-interfaces", "lab0"];
    let mut gait: Vec<&str> = pin.to_vec();
    gait.extend_from_slice(gait_args);
    vec![
        lab.start("robot", "ratbot-gait", domain, &gait),
        lab.start("robot", "ratbot-spine", domain, &pin),
        lab.start("robot", "ratbot-mock", domain, &pin),
    ]
}

/// `ratbot-ctl gait` from the laptop; panics with its log unless it exits 0.
fn ctl_gait(lab: &Lab, domain: u16, frequency: f64, subscribers: usize) {
    ctl_gait_with(lab, domain, frequency, subscribers, &[]);
}

fn ctl_gait_with(lab: &Lab, domain: u16, frequency: f64, subscribers: usize, extra: &[&str]) {
    let out = lab
        .command("laptop", ratbot_system_tests::bin_dir().join("ratbot-ctl"))
        .args(["--dds-interfaces", "lab0", "gait", "--frequency"])
        .arg(frequency.to_string())
        .args(["--wait", "20", "--subscribers"])
        .arg(subscribers.to_string())
        .args(extra)
        .env("ROS_DOMAIN_ID", domain.to_string())
        .output()
        .expect("run ratbot-ctl");
    assert!(
        out.status.success(),
        "ratbot-ctl gait failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn messages(bag: &Path, topic: &str) -> Vec<BagMessage> {
    let bag = Bag::open(bag).unwrap_or_else(|e| panic!("{}: {e}", bag.display()));
    bag.messages()
        .expect("messages")
        .map(|m| m.expect("message"))
        .filter(|m| m.topic == topic)
        .collect()
}

/// A command from the laptop reaches gait and spine across the link; the laptop's recorder
/// gets the robot's states.
#[test]
fn laptop_commands_the_robot_and_records_it() {
    const DOMAIN: u16 = domains::TWO_HOSTS_LAPTOP_COMMANDS;
    let Some(lab) = Lab::up("basic", false) else {
        return;
    };
    let dir = temp("basic");
    let bag = dir.join("laptop.mcap");
    let mut robot = robot_graph(&lab, DOMAIN, &[]);
    let mut rec = laptop_recorder(
        &lab,
        DOMAIN,
        &bag,
        &["/gait/state", "/spine/state", "/gait/command"],
    );
    // gait + spine + the recorder.
    ctl_gait(&lab, DOMAIN, 1.3, 3);
    std::thread::sleep(Duration::from_secs(3));
    for n in &mut robot {
        n.assert_running();
    }
    assert_eq!(
        stop_recorder(&mut rec),
        Some(0),
        "recorder: {}",
        rec.log_text()
    );

    let states = messages(&bag, "/gait/state");
    let last: GaitState = states
        .last()
        .unwrap_or_else(|| panic!("no /gait/state on the laptop; {}", rec.log_text()))
        .decode(0)
        .expect("decode");
    assert_eq!(
        last.stride_frequency, 1.3,
        "the gait did not take the command"
    );
    let spine: Vec<SpineState> = messages(&bag, "/spine/state")
        .iter()
        .map(|m| m.decode(0).expect("decode"))
        .collect();
    assert!(
        spine
            .iter()
            .any(|s| s.gait_phase > 0.0 && s.flexion.abs() > 0.01),
        "the spine does not move on the laptop's recording ({} states)",
        spine.len()
    );
    assert_eq!(messages(&bag, "/gait/command").len(), 1);
    let _ = std::fs::remove_dir_all(&dir);
}

fn decoded<T: serde::de::DeserializeOwned>(bag: &Path, topic: &str) -> Vec<(u64, T)> {
    messages(bag, topic)
        .iter()
        .map(|m| (m.log_time, m.decode(0).expect("decode")))
        .collect()
}

/// `--command-lease`: `ratbot-ctl gait --repeat 2` keeps the robot trotting across the
/// link; when it stops, the gait slows to a stand with its feet down within the lease +
/// ramp + half a stride at the floor frequency, and says so on /diagnostics and /rosout;
/// one new command resumes.
#[test]
fn command_lease_stands_the_robot_when_the_laptop_goes_quiet() {
    const DOMAIN: u16 = domains::TWO_HOSTS_COMMAND_LEASE;
    const LEASE: f64 = 1.5;
    let Some(lab) = Lab::up("lease", false) else {
        return;
    };
    let dir = temp("lease");
    let bag = dir.join("laptop.mcap");
    let mut robot = robot_graph(
        &lab,
        DOMAIN,
        &["--command-lease", "1.5", "--command-lease-ramp", "1"],
    );
    let mut rec = laptop_recorder(
        &lab,
        DOMAIN,
        &bag,
        &["/gait/state", "/gait/command", "/diagnostics", "/rosout"],
    );
    // 6 s of commands at 2 Hz: 4x the lease.
    ctl_gait_with(&lab, DOMAIN, 1.3, 3, &["--repeat", "2", "--for", "6"]);
    // Lease 1.5 s + ramp 1 s + at most 1 s to a stance switch, and margin.
    std::thread::sleep(Duration::from_secs(6));
    ctl_gait(&lab, DOMAIN, 1.3, 3);
    std::thread::sleep(Duration::from_secs(2));
    for n in &mut robot {
        n.assert_running();
    }
    assert_eq!(
        stop_recorder(&mut rec),
        Some(0),
        "recorder: {}",
        rec.log_text()
    );

    let commands = messages(&bag, "/gait/command");
    assert!(
        commands.len() >= 12,
        "{} commands recorded of 13",
        commands.len()
    );
    let last_repeat = commands[commands.len() - 2].log_time;
    let resume = commands.last().unwrap().log_time;
    let states: Vec<(u64, GaitState)> = decoded(&bag, "/gait/state");
    let first_trot = states
        .iter()
        .position(|(_, s)| s.stride_frequency == 1.3)
        .expect("the robot trots");
    // While the commands came: 1.3 Hz throughout.
    let kept: Vec<&GaitState> = states[first_trot..]
        .iter()
        .filter(|(t, _)| *t < last_repeat)
        .map(|(_, s)| s)
        .collect();
    assert!(kept.len() > 500, "{} states while commanded", kept.len());
    assert!(
        kept.iter().all(|s| s.stride_frequency == 1.3),
        "the gait slowed while the lease was kept"
    );
    // After the laptop went quiet: slows, then stands, feet down, until the new command.
    let quiet: Vec<&(u64, GaitState)> = states
        .iter()
        .filter(|(t, _)| *t > last_repeat && *t < resume)
        .collect();
    let standing: Vec<&&(u64, GaitState)> = quiet
        .iter()
        .filter(|(_, s)| s.stride_frequency == 0.0)
        .collect();
    let stood_at = standing.first().expect("the gait never stood").0;
    let took = (stood_at - last_repeat) as f64 / 1e9;
    assert!(
        took > LEASE - 0.2 && took < LEASE + 1.0 + 1.0 + 0.5,
        "stood {took:.2} s after the last command"
    );
    let s = &standing.last().unwrap().1;
    assert!(
        s.stance.iter().all(|&f| f) && s.foot_height.iter().all(|&h| h == 0.0),
        "feet not down: {s:?}"
    );
    let slowing: Vec<f64> = quiet
        .iter()
        .map(|(_, s)| s.stride_frequency)
        .filter(|&f| f > 0.0 && f < 1.3)
        .collect();
    assert!(!slowing.is_empty(), "no ramp between 1.3 Hz and the stand");
    // Resumed by one command (which leaves 1.5 s before the lease runs out again).
    assert!(
        states
            .iter()
            .any(|(t, s)| *t > resume && s.stride_frequency == 1.3),
        "not resumed"
    );
    // Said on /diagnostics (WARN) and /rosout.
    let diags: Vec<(u64, DiagnosticArray)> = decoded(&bag, "/diagnostics");
    assert!(
        diags.iter().any(|(_, d)| d
            .status
            .iter()
            .any(|s| s.name.ends_with("command_lease") && s.level == 1)),
        "no WARN command_lease status"
    );
    assert!(
        diags.iter().any(
            |(_, d)| d.status.iter().any(|s| s.name.ends_with("command_lease")
                && s.level == 0
                && s.message.contains("renewed"))
        ),
        "no renewed status"
    );
    let logs: Vec<(u64, Log)> = decoded(&bag, "/rosout");
    assert!(
        logs.iter()
            .any(|(_, l)| l.name == "ratbot_gait" && l.msg.contains("command lease expired")),
        "no expiry on /rosout"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

fn now_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .expect("clock after 1970")
        .as_nanos() as u64
}

/// Cuts the lab link for `outage` and restores it, with the robot trotting and the
/// laptop's recorder running throughout; returns how long after the link came back the
/// first `/gait/state` and `/imu/data` reached the recorder's file, and the rates (per
/// second) of both before the cut and 5-10 s after the restore.
fn outage_run(name: &str, domain: u16, outage: Duration) -> OutageResult {
    let lab = Lab::up(name, false)?;
    let dir = temp(name);
    let bag = dir.join("laptop.mcap");
    let mut robot = robot_graph(&lab, domain, &["--stride-frequency", "1.3"]);
    let mut rec = laptop_recorder(&lab, domain, &bag, &["/gait/state", "/imu/data"]);
    std::thread::sleep(Duration::from_secs(8));
    let cut = now_ns();
    lab.link("lab", false);
    std::thread::sleep(outage);
    lab.link("lab", true);
    let restored = now_ns();
    std::thread::sleep(Duration::from_secs(10));
    for n in &mut robot {
        n.assert_running();
    }
    // The same recorder process, the same file, finished cleanly.
    assert_eq!(
        stop_recorder(&mut rec),
        Some(0),
        "recorder: {}",
        rec.log_text()
    );
    let after = |topic: &str| {
        let m = messages(&bag, topic);
        let first = m
            .iter()
            .map(|m| m.log_time)
            .find(|&t| t > restored)
            .map(|t| (t - restored) as f64 / 1e9);
        let rate = |from: u64, to: u64| {
            m.iter()
                .filter(|m| m.log_time >= from && m.log_time < to)
                .count() as f64
                / ((to - from) as f64 / 1e9)
        };
        let before = rate(cut - 3_000_000_000, cut);
        let later = rate(restored + 5_000_000_000, restored + 10_000_000_000);
        (first, before, later)
    };
    let gait = after("/gait/state");
    let imu = after("/imu/data");
    let last: GaitState = messages(&bag, "/gait/state")
        .last()
        .expect("gait states")
        .decode(0)
        .expect("decode");
    eprintln!(
        "outage {:.0} s: first /gait/state {:?} s and /imu/data {:?} s after the restore; \
         rates before/after: /gait/state {:.0}/{:.0} per s, /imu/data {:.0}/{:.0} per s",
        outage.as_secs_f64(),
        gait.0,
        imu.0,
        gait.1,
        gait.2,
        imu.1,
        imu.2
    );
    let _ = std::fs::remove_dir_all(&dir);
    Some((gait, imu, last.stride_frequency))
}

type Arrival = (Option<f64>, f64, f64);
type OutageResult = Option<(Arrival, Arrival, f64)>;

fn check_outage(outage_s: u64, r: OutageResult) {
    let Some((gait, imu, frequency)) = r else {
        return;
    };
    for (topic, (first, before, later)) in [("/gait/state", gait), ("/imu/data", imu)] {
        let first = first.unwrap_or_else(|| panic!("{topic}: nothing after a {outage_s} s outage"));
        assert!(
            first < 5.0,
            "{topic}: first sample {first:.1} s after the link returned ({outage_s} s outage)"
        );
        // The flow is back, not a trickle of repairs: at least a fifth of the rate before.
        // A backlog served by repair gave under a tenth; a flow that is back but on a
        // loaded 2-core machine (load average 5-9, CI dry runs beside other builds) gave
        // 0.29 and 0.31 of the rate before for best-effort /imu/data.
        assert!(
            later > before / 5.0,
            "{topic}: {later:.0}/s 5-10 s after the restore against {before:.0}/s before"
        );
    }
    // The robot kept its last valid gait (no lease in this run).
    assert_eq!(frequency, 1.3);
}

/// A 10 s outage, within the participant lease (15 s): data resumes at once.
#[test]
fn link_down_10_s_and_back() {
    check_outage(
        10,
        outage_run(
            "out10",
            domains::TWO_HOSTS_OUTAGE_10S,
            Duration::from_secs(10),
        ),
    );
}

/// A 20 s outage, past the participant lease: both sides drop each other and rediscover
/// each other when the link returns (rustdds patches 7-9, third_party/PATCHES.md).
#[test]
fn link_down_past_the_lease_and_back() {
    check_outage(
        20,
        outage_run(
            "out20",
            domains::TWO_HOSTS_OUTAGE_PAST_LEASE,
            Duration::from_secs(20),
        ),
    );
}

/// The 60 s outage (slow: 80 s). Run it with
/// `launch-scripts/netns-run cargo test -p ratbot-system-tests --test two_hosts -- --ignored link_down_60_s --nocapture`.
#[test]
#[ignore = "80 s; the default run has the 20 s outage past the lease"]
fn link_down_60_s_and_back() {
    check_outage(
        60,
        outage_run(
            "out60",
            domains::TWO_HOSTS_OUTAGE_60S,
            Duration::from_secs(60),
        ),
    );
}

/// `(messages, dropped, not owed at join)` of `topic` from the recorder's closing summary
/// line (`/imu/data 10503 (20114 dropped)`, `/gait/state 8410 (0 dropped, 3 not owed at
/// join)`; a drop is a gap in a writer's sequence numbers).
fn recorded(log: &str, topic: &str) -> (u64, u64, u64) {
    let line = log
        .lines()
        .rev()
        .find(|l| l.starts_with("ratbot-record:"))
        .unwrap_or_else(|| panic!("no summary line in the recorder's log:\n{log}"));
    let at = line
        .find(&format!("{topic} "))
        .unwrap_or_else(|| panic!("{topic} not in {line}"));
    let mut w = line[at + topic.len()..].split_whitespace();
    let n = w.next().and_then(|v| v.parse().ok()).expect("count");
    let d = w
        .next()
        .and_then(|v| v.trim_start_matches('(').parse().ok())
        .expect("dropped");
    let j = match w.next() {
        Some("dropped,") => w.next().and_then(|v| v.parse().ok()).expect("at join"),
        _ => 0,
    };
    (n, d, j)
}

/// Random loss of `percent` % each way on the link: commands from the laptop still reach
/// the robot, and the laptop's recorder keeps every reliable sample and a measured share
/// of `/imu/data` (best effort).
fn loss_run(name: &str, domain: u16, percent: f64) {
    let Some(lab) = Lab::up(name, false) else {
        return;
    };
    let dir = temp(name);
    let bag = dir.join("laptop.mcap");
    let mut robot = robot_graph(&lab, domain, &["--stride-frequency", "1.3"]);
    lab.loss("lab", percent);
    let mut rec = laptop_recorder(&lab, domain, &bag, &USER_STATES);
    // Commands one after another, each a new ctl process (discovery under loss too).
    let sequence = [1.5, 1.1];
    for &f in &sequence {
        ctl_gait(&lab, domain, f, 3);
        std::thread::sleep(Duration::from_secs(2));
    }
    for n in &mut robot {
        n.assert_running();
    }
    assert_eq!(
        stop_recorder(&mut rec),
        Some(0),
        "recorder: {}",
        rec.log_text()
    );
    let log = rec.log_text();
    let states: Vec<(u64, GaitState)> = decoded(&bag, "/gait/state");
    // Every command took effect, in order.
    let mut followed = Vec::new();
    for (_, s) in &states {
        if followed.last() != Some(&s.stride_frequency) {
            followed.push(s.stride_frequency);
        }
    }
    let taken: Vec<f64> = followed
        .iter()
        .copied()
        .filter(|f| sequence.contains(f))
        .collect();
    assert!(
        taken.ends_with(&sequence),
        "{percent} % loss: the gait followed {followed:?}, commanded {sequence:?}"
    );
    let share = |topic: &str| {
        let (n, d, j) = recorded(&log, topic);
        (n, d, j, n as f64 / (n + d).max(1) as f64)
    };
    let (gn, gd, gj, gs) = share("/gait/state");
    let (sn, sd, sj, ss) = share("/spine/state");
    let (in_, id, _, is) = share("/imu/data");
    eprintln!(
        "{percent} % loss each way: /gait/state {gn} kept, {gd} lost ({:.2} %), {gj} not owed \
         at join; /spine/state {sn} kept, {sd} lost ({:.2} %), {sj} not owed at join; \
         /imu/data {in_} kept, {id} lost ({:.1} % kept)",
        100.0 * (1.0 - gs),
        100.0 * (1.0 - ss),
        100.0 * is
    );
    assert!(
        gn > 1000 && sn > 1000 && in_ > 1000,
        "too little recorded: {log}"
    );
    // Reliable topics: all but a rare sample. A gap is a sample replaced in the writer's
    // KeepLast history before its repair came, which reliable KeepLast allows. Gaps in
    // the first seconds from a writer are samples written before it matched the recorder
    // (not owed to a volatile reader; 2-31 per run at 20 % loss under load, and a CI run
    // failed on 28 of them) and are counted apart. Measured since: 0 lost in 12 runs with
    // six CPU hogs (0-8 not owed at join); the bound is 1 in 1000.
    assert!(
        gd * 1000 <= gn,
        "/gait/state lost {gd} of {} samples under {percent} % loss",
        gn + gd
    );
    assert!(
        sd * 1000 <= sn,
        "/spine/state lost {sd} of {} samples under {percent} % loss",
        sn + sd
    );
    // Best effort: about 1 - loss of the datagrams arrive, fewer when the machine is
    // loaded (the recorder drops what it cannot take in time): a sanity floor, the
    // measured share is printed above.
    let expect = 1.0 - percent / 100.0;
    assert!(
        is > 0.7 * expect,
        "/imu/data kept {:.1} % under {percent} % loss",
        100.0 * is
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn loss_5_percent() {
    loss_run("loss5", domains::TWO_HOSTS_LOSS_5, 5.0);
}

#[test]
fn loss_20_percent() {
    loss_run("loss20", domains::TWO_HOSTS_LOSS_20, 20.0);
}

/// `--dds-interfaces lab0` on the robot with a second ("wifi") interface to a third host
/// running a DDS peer: counts RTPS packets on the robot's `wifi0` both ways. Control first:
/// unpinned, the gait talks to the wifi peer.
#[test]
fn dds_interfaces_keeps_rtps_off_the_other_interface() {
    const DOMAIN: u16 = domains::TWO_HOSTS_DDS_INTERFACES;
    let Some(lab) = Lab::up("pin", true) else {
        return;
    };
    let echo = |lab: &Lab| {
        let mut c = lab.command("wifi", ratbot_system_tests::bin_dir().join("ratbot-ctl"));
        c.args(["echo", "/gait/state", "--count", "1"])
            .env("ROS_DOMAIN_ID", DOMAIN.to_string());
        NodeProcess::spawn("ctl-echo@wifi", DOMAIN, c)
    };
    let got_state = |p: &NodeProcess| p.log_text().contains("\"stride_frequency\"");

    // Control: the gait on all interfaces reaches the wifi peer.
    lab.rtps_count("robot", "wifi0");
    let mut peer = echo(&lab);
    let mut gait = lab.start("robot", "ratbot-gait", DOMAIN, &[]);
    let reached = (0..100).any(|_| {
        std::thread::sleep(Duration::from_millis(100));
        got_state(&peer)
    });
    let (cin, cout) = lab.rtps_read("robot", "wifi0");
    eprintln!("unpinned: robot wifi0 RTPS packets in={cin} out={cout}");
    assert!(
        reached && cout > 0,
        "control: unpinned gait not seen on wifi0"
    );
    gait.interrupt();
    peer.interrupt();

    // Pinned: the whole robot graph on lab0, the laptop recording, the wifi peer listening.
    lab.rtps_count("robot", "wifi0");
    lab.rtps_count("robot", "lab0");
    let mut peer = echo(&lab);
    let mut robot = robot_graph(&lab, DOMAIN, &["--stride-frequency", "1.3"]);
    let dir = temp("pin");
    let bag = dir.join("laptop.mcap");
    let mut rec = laptop_recorder(&lab, DOMAIN, &bag, &["/gait/state"]);
    std::thread::sleep(Duration::from_secs(10));
    for n in &mut robot {
        n.assert_running();
    }
    let (win, wout) = lab.rtps_read("robot", "wifi0");
    let (lin, lout) = lab.rtps_read("robot", "lab0");
    eprintln!(
        "pinned to lab0 for 10 s: robot wifi0 RTPS packets in={win} out={wout}; lab0 in={lin} out={lout}"
    );
    assert_eq!(stop_recorder(&mut rec), Some(0));
    assert!(
        messages(&bag, "/gait/state").len() > 500,
        "the laptop on lab0 does not get the robot"
    );
    assert!(lin > 0 && lout > 1000, "no traffic on lab0?");
    assert_eq!(wout, 0, "the pinned robot sent RTPS out of wifi0");
    assert!(!got_state(&peer), "the wifi peer received /gait/state");
    // What the wifi peer sends (its SPDP multicast) still arrives at wifi0: `in` counts
    // it; the robot neither joins multicast there nor answers.
    peer.interrupt();
    let _ = std::fs::remove_dir_all(&dir);
}

/// `ratbot-record` on the laptop, pinned to its lab0, writing `topics` to `bag`.
fn laptop_recorder(lab: &Lab, domain: u16, bag: &Path, topics: &[&str]) -> NodeProcess {
    let out = bag.to_str().expect("utf-8 path");
    let mut args = vec!["--dds-interfaces", "lab0", "-o", out];
    args.extend_from_slice(topics);
    lab.start("laptop", "ratbot-record", domain, &args)
}

/// What a user watches: the gait's and the spine's states and the IMU.
const USER_STATES: [&str; 3] = ["/gait/state", "/spine/state", "/imu/data"];

/// `/joint_commands` (gait and spine to the mock, 400 samples/s) and `/joint_states` stay
/// on the robot: with the laptop recording what it records in a run, no DATA, HEARTBEAT
/// or GAP of their writers crosses the robot's `lab0` either way, counted per topic from
/// the datagrams (`ratbot-rtps-topics`). Until `--dds-interfaces` kept loopback, both
/// crossed as multicast (7,862 `/joint_commands` DATA in 20 s). Then the control: a laptop
/// that asks for `/joint_commands` gets them across, and the count sees it. (With DDS
/// Security the laptop's enclaves may not ask: `two_hosts_secured.rs`.)
#[test]
fn joint_commands_stay_on_the_robot() {
    const DOMAIN: u16 = domains::TWO_HOSTS_JOINT_COMMANDS;
    let Some(lab) = Lab::up("jc", false) else {
        return;
    };
    let dir = temp("jc");
    let bag = dir.join("laptop.mcap");
    let crossing = lab.topics("robot", "lab0", 15.0);
    let mut robot = robot_graph(&lab, DOMAIN, &["--stride-frequency", "1.3"]);
    let mut rec = laptop_recorder(&lab, DOMAIN, &bag, &USER_STATES);
    let a = crossing.wait();
    for n in &mut robot {
        n.assert_running();
    }
    assert_eq!(stop_recorder(&mut rec), Some(0), "{}", rec.log_text());
    eprintln!("robot lab0, 15 s, laptop recording: {a:?}");
    // The count knew both writers, so their submessages cannot hide under `unknown`.
    assert_eq!(
        a.writers("/joint_commands"),
        2,
        "the gait's and the spine's /joint_commands writers were not announced across: {a:?}"
    );
    assert!(
        a.counts("/gait/state", true).0 > 500,
        "control: the recorded /gait/state did not cross: {a:?}"
    );
    for topic in ["/joint_commands", "/joint_states"] {
        for out in [true, false] {
            assert_eq!(
                a.counts(topic, out),
                (0, 0, 0),
                "{topic} crossed the lab link ({})",
                if out { "out" } else { "in" }
            );
        }
    }

    // The control: a laptop that asks gets them, and the count shows it.
    let crossing = lab.topics("robot", "lab0", 8.0);
    let out = lab
        .command("laptop", ratbot_system_tests::bin_dir().join("ratbot-ctl"))
        .args(["--dds-interfaces", "lab0", "echo", "/joint_commands"])
        .args(["--count", "20"])
        .env("ROS_DOMAIN_ID", DOMAIN.to_string())
        .output()
        .expect("run ratbot-ctl echo");
    let b = crossing.wait();
    eprintln!("robot lab0, 8 s, laptop echoing /joint_commands: {b:?}");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        b.counts("/joint_commands", true).0 >= 20,
        "control: the echoed /joint_commands were not counted: {b:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// p50, p99 and max of `v`, microseconds.
fn percentiles(mut v: Vec<f64>) -> (f64, f64, f64) {
    v.sort_by(f64::total_cmp);
    let at = |q: f64| {
        v.get(((v.len() as f64 - 1.0) * q).round() as usize)
            .copied()
    };
    (
        at(0.5).unwrap_or(f64::NAN),
        at(0.99).unwrap_or(f64::NAN),
        v.last().copied().unwrap_or(f64::NAN),
    )
}

/// The robot's loop timing whatever the link does: the gait's period jitter (its
/// `--timing-log`, 200 Hz) with the laptop recording, through 20 % random loss each way,
/// and with the link down, 15 s each. Timing on this shared machine is a measurement, not
/// a pass or fail, so it is ignored in the default run and prints its numbers (in the
/// README); it checks only that the gait ticked through every phase:
///
///     launch-scripts/netns-run cargo test -p ratbot-system-tests --test two_hosts -- --ignored loop_timing --nocapture
#[test]
#[ignore = "a 60 s measurement: launch-scripts/netns-run cargo test -p ratbot-system-tests --test two_hosts -- --ignored loop_timing --nocapture"]
fn robot_loop_timing_whatever_the_link_does() {
    const DOMAIN: u16 = domains::TWO_HOSTS_LOOP_TIMING;
    const PHASE: Duration = Duration::from_secs(15);
    const PERIOD_S: f64 = 1.0 / 200.0;
    let Some(lab) = Lab::up("timing", false) else {
        return;
    };
    let dir = temp("timing");
    let bag = dir.join("laptop.mcap");
    let ticks = dir.join("gait-ticks.log");
    let ticks_arg = ticks.to_str().expect("utf-8 path").to_string();
    let mut robot = robot_graph(
        &lab,
        DOMAIN,
        &["--stride-frequency", "1.3", "--timing-log", &ticks_arg],
    );
    let mut rec = laptop_recorder(&lab, DOMAIN, &bag, &USER_STATES);
    std::thread::sleep(Duration::from_secs(5));
    let mut phases = Vec::new();
    for name in [
        "link up, laptop recording",
        "20 % random loss each way",
        "link down",
    ] {
        match name {
            "20 % random loss each way" => lab.loss("lab", 20.0),
            "link down" => {
                lab.loss("lab", 0.0);
                lab.link("lab", false);
            }
            _ => {}
        }
        let start = std::time::Instant::now();
        std::thread::sleep(PHASE);
        phases.push((name, start, std::time::Instant::now()));
    }
    lab.link("lab", true);
    for n in &mut robot {
        n.assert_running();
    }
    // The gait flushes its tick log as it stops; its last tick is about now.
    let stopped = std::time::Instant::now();
    assert_eq!(
        robot[0].interrupt(),
        Some(0),
        "gait: {}",
        robot[0].log_text()
    );
    stop_recorder(&mut rec);
    let text = std::fs::read_to_string(&ticks).expect("tick log");
    let last = text
        .lines()
        .filter_map(|l| l.split_whitespace().next()?.parse::<u64>().ok())
        .max()
        .expect("ticks");
    // Tick i woke at about `stopped - (last - i) * period` (Rate's index counts periods).
    let index_at = |t: std::time::Instant| {
        last.saturating_sub((stopped.duration_since(t).as_secs_f64() / PERIOD_S) as u64)
    };
    for (name, start, end) in phases {
        // One second after each change settles; the window ends at the next change.
        let (from, to) = (index_at(start + Duration::from_secs(1)), index_at(end));
        let window: String = text
            .lines()
            .filter(|l| {
                l.split_whitespace()
                    .next()
                    .and_then(|i| i.parse::<u64>().ok())
                    .is_some_and(|i| i > from && i <= to)
            })
            .map(|l| format!("{l}\n"))
            .collect();
        let (jitter, late) = ratbot_node::rate::tick_log_timing(&window, 0);
        let n = jitter.len();
        let (j50, j99, jmax) = percentiles(jitter);
        let (_, l99, _) = percentiles(late);
        eprintln!(
            "gait on robot, {name}: {n} periods, jitter p50 {j50:.0} us p99 {j99:.0} us max {jmax:.0} us, late p99 {l99:.0} us"
        );
        assert!(
            n > 2000,
            "{name}: the gait ticked {n} times in 14 s, not about 2800"
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
