//! Shared pieces of the multi-process tests: starting the project's binaries in a DDS
//! domain of the test's own, and a client node on the same domain.
//!
//! The binaries are the workspace's own build output next to the test executable
//! (`target/<profile>/`); `launch-scripts/test.sh` builds them before running tests.

use std::time::Duration;

/// The node processes of a test (in `ratbot_node::testing`, shared with every crate's tests).
pub use ratbot_node::testing::{NodeProcess, bin_dir};
use ratbot_node::{DdsConfig, NodeBuilder, RatNode, TypedSubscription, testing::require_netns};

pub mod lab;

/// A test's own node on `domain`.
pub fn client(name: &str, domain: u16) -> RatNode {
    require_netns();
    NodeBuilder::new(name)
        .dds(DdsConfig::with_domain(domain).expect("domain id"))
        .rosout(false)
        .build()
        .expect("client node")
}

/// Receives until `pred` holds or `timeout` passes; returns the matching message.
pub async fn recv_until<M: serde::de::DeserializeOwned + 'static>(
    sub: &TypedSubscription<M>,
    timeout: Duration,
    mut pred: impl FnMut(&M) -> bool,
) -> Option<M> {
    let deadline = tokio::time::Instant::now() + timeout;
    loop {
        match tokio::time::timeout_at(deadline, sub.recv()).await {
            Ok((m, _)) if pred(&m) => return Some(m),
            Ok(_) => {}
            Err(_) => return None,
        }
    }
}
