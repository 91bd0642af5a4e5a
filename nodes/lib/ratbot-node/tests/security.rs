//! DDS Security in one process (feature `security`; inside `launch-scripts/netns-run`):
//! an enclave from `launch-scripts/make-keystore.sh` that may not publish a topic cannot
//! make a writer for it, and a bad enclave file refuses the participant naming the file.
//! Secured participants talking to each other is tested across processes
//! (`tests/tests/two_hosts_secured.rs`): two secured participants of one process do
//! not exchange data with rustdds 0.15.1 (their submessages fail to decode).
#![cfg(feature = "security")]

use std::path::{Path, PathBuf};

use ratbot_node::testing::{domains, require_netns};
use ratbot_node::{DdsConfig, NodeBuilder, RatNode, qos, ros2_client::MessageTypeName};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct Note {
    seq: u64,
    text: String,
}

fn note_type() -> MessageTypeName {
    MessageTypeName::new("ratbot_test", "Note")
}

/// A keystore made by the project's tool, in a directory of this test.
fn keystore(name: &str) -> PathBuf {
    let ks = std::env::temp_dir().join(format!("ratbot-sec-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&ks);
    let script =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../launch-scripts/make-keystore.sh");
    let out = std::process::Command::new(script)
        .args([
            "--enclave",
            "/t/operator:operator",
            "--enclave",
            "/t/controller:controller",
        ])
        .args(["--enclave", "/t/observer:observer"])
        .arg(&ks)
        .output()
        .expect("run make-keystore.sh");
    assert!(
        out.status.success(),
        "make-keystore.sh: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    ks
}

fn node(name: &str, domain: u16, enclave: Option<PathBuf>) -> RatNode {
    let mut dds = DdsConfig::with_domain(domain).expect("domain id");
    dds.enclave = enclave;
    NodeBuilder::new(name).dds(dds).build().expect("node")
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_enclave_without_the_permission_cannot_make_the_writer() {
    require_netns();
    let ks = keystore("deny");
    let d = domains::SECURITY_LOCAL_DENY;
    let mut observer = node("observer", d, Some(ks.join("enclaves/t/observer")));
    for topic in ["/gait/command", "/estop", "/joint_commands"] {
        let r = observer.publisher_typed::<Note>(topic, note_type(), qos::reliable());
        assert!(r.is_err(), "an observer made a writer for {topic}");
    }
    // What it may do still works.
    assert!(
        observer
            .publisher_typed::<Note>("/gait/state", note_type(), qos::reliable())
            .is_ok()
    );
    assert!(
        observer
            .subscription_typed::<Note>("/gait/command", note_type(), qos::reliable())
            .is_ok()
    );
    let _ = std::fs::remove_dir_all(&ks);
}

#[test]
fn a_bad_enclave_file_refuses_the_participant_naming_it() {
    require_netns();
    let ks = keystore("bad");
    let dir = ks.join("enclaves/t/operator");
    std::fs::write(dir.join("cert.pem"), "not a certificate").unwrap();
    let mut dds = DdsConfig::with_domain(domains::SECURITY_LOCAL_DENY).unwrap();
    dds.enclave = Some(dir);
    let err = dds
        .create_context()
        .err()
        .expect("a bad cert.pem must be refused");
    let msg = err.to_string();
    assert!(msg.contains("cert.pem"), "{msg}");
    let _ = std::fs::remove_dir_all(&ks);
}

/// rustdds took the security plugins' lock and then the participant's when it made a
/// reader or a writer, and the participant's and then the plugins' when it made a topic
/// (rustdds patch 15): a secured node whose spinner made its readers while the node made
/// a topic hung for good (seen in a CI run of the test above). Both orders, from two
/// threads of one secured participant, many times; a deadlock shows as a timeout.
#[test]
fn topics_and_readers_made_from_two_threads_do_not_deadlock() {
    use rustdds::{QosPolicyBuilder, TopicKind};
    use std::sync::mpsc;
    use std::time::Duration;

    require_netns();
    const ROUNDS: usize = 300;
    let ks = keystore("race");
    let mut dds = DdsConfig::with_domain(domains::SECURITY_LOCK_ORDER).expect("domain id");
    dds.enclave = Some(ks.join("enclaves/t/observer"));
    let dp = dds
        .create_context()
        .expect("secured context")
        .domain_participant();
    let qos = QosPolicyBuilder::new().build();
    let type_name = "ratbot_test::msg::dds_::Note_";
    let topic = dp
        .create_topic(
            "rt/gait/state".into(),
            type_name.into(),
            &qos,
            TopicKind::NoKey,
        )
        .expect("topic");
    let subscriber = dp.create_subscriber(&qos).expect("subscriber");
    let (done, finished) = mpsc::channel();
    let topics = {
        let (dp, qos, done) = (dp.clone(), qos.clone(), done.clone());
        std::thread::spawn(move || {
            for i in 0..ROUNDS {
                // Refused or not (the observer's permissions), it takes both locks.
                let _ = dp.create_topic(
                    format!("rt/race_{i}"),
                    type_name.into(),
                    &qos,
                    TopicKind::NoKey,
                );
            }
            let _ = done.send("topics");
        })
    };
    let readers = std::thread::spawn(move || {
        for _ in 0..ROUNDS {
            let _ = subscriber.create_datareader_no_key_cdr::<Note>(&topic, None);
        }
        let _ = done.send("readers");
    });
    for _ in 0..2 {
        let which = finished
            .recv_timeout(Duration::from_secs(120))
            .expect("deadlock: making topics and readers from two threads did not finish in 120 s");
        eprintln!("{which}: {ROUNDS} made");
    }
    topics.join().expect("topics thread");
    readers.join().expect("readers thread");
    let _ = std::fs::remove_dir_all(&ks);
}
