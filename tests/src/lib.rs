//! Shared pieces of the multi-process tests: starting the project's binaries in a DDS
//! domain of the test's own, and a client node on the same domain.
//!
//! The binaries are the workspace's own build output next to the test executable
//! (`target/<profile>/`); `launch-scripts/test.sh` builds them before running tests.

/// The test kit (in `ratbot_node::testing`, shared with every crate's tests): node
/// processes, the domain table, the waits on the graph.
pub use ratbot_node::testing::{
    NodeCommand, NodeProcess, Sink, bin_dir, domains, publish_until, publish_until_settled,
    recv_until,
};
use ratbot_node::{DdsConfig, NodeBuilder, RatNode, testing::require_netns};

pub mod lab;
pub mod rtps_topics;

/// A test's own node on `domain`.
pub fn client(name: &str, domain: u16) -> RatNode {
    require_netns();
    NodeBuilder::new(name)
        .dds(DdsConfig::with_domain(domain).expect("domain id"))
        .rosout(false)
        .build()
        .expect("client node")
}
