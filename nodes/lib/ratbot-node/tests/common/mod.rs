//! What the DDS test binaries of this crate share: the test message, nodes, and a talker
//! with a listening echo.
#![allow(dead_code)] // each binary uses part of it

use std::{
    sync::{Arc, Mutex},
    time::{Duration, Instant},
};

use ratbot_node::{
    DdsConfig, EventLoopPlace, Listener, NodeBuilder, RatNode, TypedPublisher, TypedSubscription,
    qos, ros2_client::MessageTypeName,
};
use serde::{Deserialize, Serialize};

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Good {
    pub seq: u64,
    pub sent_ns: u64,
    pub text: String,
}

impl Good {
    pub fn new(seq: u64, text: &str) -> Self {
        Self {
            seq,
            sent_ns: 0,
            text: text.into(),
        }
    }
}

pub fn good_type() -> MessageTypeName {
    MessageTypeName::new("ratbot_test", "Good")
}

pub const DISCOVERY_TIMEOUT: Duration = Duration::from_secs(20);

pub fn node(name: &str, domain: u16) -> RatNode {
    NodeBuilder::new(name)
        .dds(DdsConfig::with_domain(domain).expect("domain id"))
        .build()
        .expect("node")
}

/// A node whose DDS event loop stays on rustdds's thread.
pub fn node_on_dds_thread(name: &str, domain: u16) -> RatNode {
    let mut dds = DdsConfig::with_domain(domain).expect("domain id");
    dds.event_loop = EventLoopPlace::Thread;
    NodeBuilder::new(name).dds(dds).build().expect("node")
}

/// Each sample the echo's listener handled: its sequence number and the thread.
pub type Seen = Arc<Mutex<Vec<(u64, String)>>>;

/// `talker` publishes on `/to_<topic>`; `echo`'s listener logs each sample with its
/// thread, runs `check` on it, and publishes it back on `/from_<topic>`, which the talker
/// reads (all `qos::reliable()`).
pub struct ListeningEcho {
    pub to: TypedPublisher<Good>,
    pub echoes: TypedSubscription<Good>,
    pub seen: Seen,
    pub listener: Listener<Good>,
}

impl ListeningEcho {
    pub fn new(
        talker: &mut RatNode,
        echo: &mut RatNode,
        topic: &str,
        check: impl Fn(&Good) + Send + Sync + 'static,
    ) -> Self {
        let (to_topic, from_topic) = (format!("/to_{topic}"), format!("/from_{topic}"));
        let to = talker
            .publisher_typed::<Good>(&to_topic, good_type(), qos::reliable())
            .unwrap();
        let echoes = talker
            .subscription_typed::<Good>(&from_topic, good_type(), qos::reliable())
            .unwrap();
        let back = echo
            .publisher_typed::<Good>(&from_topic, good_type(), qos::reliable())
            .unwrap();
        let seen: Seen = Arc::default();
        let log = Arc::clone(&seen);
        let listener = echo
            .subscription_typed::<Good>(&to_topic, good_type(), qos::reliable())
            .unwrap()
            .listen(move |m: Good, _| {
                let thread = std::thread::current().name().unwrap_or("").to_string();
                log.lock().unwrap().push((m.seq, thread));
                check(&m);
                back.publish(m).expect("publish from the listener");
            });
        Self {
            to,
            echoes,
            seen,
            listener,
        }
    }

    pub fn count(&self) -> usize {
        self.seen.lock().unwrap().len()
    }

    /// Publishes "hello" until the listener has one and its echo is back (discovery),
    /// then forgets what it saw.
    pub async fn connect(&self) {
        let deadline = Instant::now() + DISCOVERY_TIMEOUT;
        let mut i = 0;
        while self.count() == 0 {
            self.to.publish(Good::new(i, "hello")).unwrap();
            i += 1;
            tokio::time::sleep(Duration::from_millis(50)).await;
            assert!(Instant::now() < deadline, "the listener got nothing");
        }
        let first = tokio::time::timeout(DISCOVERY_TIMEOUT, self.echoes.recv())
            .await
            .expect("no echo from the listener");
        assert_eq!(first.0.text, "hello");
        tokio::time::sleep(Duration::from_millis(200)).await;
        while self.echoes.try_recv().is_some() {}
        self.seen.lock().unwrap().clear();
    }
}
