//! The robot and a laptop as two hosts on a lab link (`launch-scripts/lab-net`, inside
//! the private namespace): gait, spine and the mock on `robot`, `ratbot-ctl` and
//! `ratbot-record` on `laptop`. Domains 210-229. Skipped with a message where the hosts
//! cannot be made (no namespaces, no iproute2, no nftables/iptables).

use std::path::{Path, PathBuf};
use std::time::Duration;

use ratbot_bag::{Bag, BagMessage};
use ratbot_node::ratbot_msgs::ratbot::{GaitState, SpineState};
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
    let out = lab
        .command("laptop", ratbot_system_tests::bin_dir().join("ratbot-ctl"))
        .args(["--dds-interfaces", "lab0", "gait", "--frequency"])
        .arg(frequency.to_string())
        .args(["--wait", "20", "--subscribers"])
        .arg(subscribers.to_string())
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
