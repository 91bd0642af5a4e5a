//! The robot and a laptop as two hosts on a lab link (`launch-scripts/lab-net`, inside
//! the private namespace): gait, spine and the mock on `robot`, `ratbot-ctl` and
//! `ratbot-record` on `laptop`. Domains 210-229. Skipped with a message where the hosts
//! cannot be made (no namespaces, no iproute2, no nftables/iptables).

use std::path::{Path, PathBuf};
use std::time::Duration;

use ratbot_bag::{Bag, BagMessage};
use ratbot_node::ratbot_msgs::diagnostic_msgs::DiagnosticArray;
use ratbot_node::ratbot_msgs::ratbot::{GaitState, SpineState};
use ratbot_node::ratbot_msgs::rcl_interfaces::Log;
use ratbot_system_tests::NodeProcess;
use ratbot_system_tests::lab::Lab;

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
    const DOMAIN: u16 = 210;
    let Some(lab) = Lab::up("basic", false) else {
        return;
    };
    let dir = temp("basic");
    let bag = dir.join("laptop.mcap");
    let mut robot = robot_graph(&lab, DOMAIN, &[]);
    let mut rec = lab.start(
        "laptop",
        "ratbot-record",
        DOMAIN,
        &[
            "--dds-interfaces",
            "lab0",
            "-o",
            bag.to_str().unwrap(),
            "/gait/state",
            "/spine/state",
            "/gait/command",
        ],
    );
    // gait + spine + the recorder.
    ctl_gait(&lab, DOMAIN, 1.3, 3);
    std::thread::sleep(Duration::from_secs(3));
    for n in &mut robot {
        n.assert_running();
    }
    assert_eq!(rec.interrupt(), Some(0), "recorder: {}", rec.log_text());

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
    const DOMAIN: u16 = 211;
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
    let mut rec = lab.start(
        "laptop",
        "ratbot-record",
        DOMAIN,
        &[
            "--dds-interfaces",
            "lab0",
            "-o",
            bag.to_str().unwrap(),
            "/gait/state",
            "/gait/command",
            "/diagnostics",
            "/rosout",
        ],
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
    assert_eq!(rec.interrupt(), Some(0), "recorder: {}", rec.log_text());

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
