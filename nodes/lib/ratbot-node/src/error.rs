//! Error type of the node runtime.

use std::net::IpAddr;

/// Everything that can go wrong while setting up or running a node.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    /// `ROS_DOMAIN_ID` (or an explicit domain id) is not a number in 0..=232.
    #[error("invalid ROS domain id {value:?}: must be an integer in 0..=232")]
    BadDomainId {
        /// The offending text.
        value: String,
    },
    /// `RATBOT_DDS_EVENT_LOOP` names no place the DDS event loop can run.
    #[error("invalid RATBOT_DDS_EVENT_LOOP {value:?}: must be runtime or thread")]
    BadEventLoopPlace {
        /// The offending text.
        value: String,
    },
    /// An entry of the DDS interface list names no local interface and is no IP address.
    #[error(
        "DDS interface {name:?} is neither a local network interface name nor an IP address (known interfaces: {known})"
    )]
    UnknownInterface {
        /// The offending entry.
        name: String,
        /// Comma-separated interface names found on this machine.
        known: String,
    },
    /// A listed interface exists but has no IPv4 address that DDS could use.
    #[error("DDS interface {name:?} has no IPv4 address")]
    InterfaceWithoutAddress {
        /// The interface name.
        name: String,
    },
    /// An IP address in the interface list is not configured on this machine.
    #[error("DDS address {addr} is not configured on any local interface")]
    AddressNotLocal {
        /// The address.
        addr: IpAddr,
    },
    /// A real-time priority is not 0 (off) or 1..=98.
    #[error("invalid real-time priority {value:?}: expected 0 (off) or 1..=98")]
    BadRtPriority {
        /// The offending text.
        value: String,
    },
    /// A node name, namespace or topic name breaks the ROS 2 naming rules.
    #[error("invalid ROS name {name:?}: {reason}")]
    BadName {
        /// The offending name.
        name: String,
        /// Why it was rejected.
        reason: String,
    },
    /// A `--ros-args` argument could not be understood.
    #[error("invalid --ros-args argument {arg:?}: {reason}")]
    BadRosArg {
        /// The offending argument.
        arg: String,
        /// Why it was rejected.
        reason: String,
    },
    /// A parameter declaration is inconsistent (duplicate name, default out of range, ...).
    #[error("bad parameter declaration {name:?}: {reason}")]
    BadParameter {
        /// Parameter name.
        name: String,
        /// Why it was rejected.
        reason: String,
    },
    /// The DDS layer failed to create an entity.
    #[error("DDS entity creation failed: {0}")]
    Dds(#[from] ros2_client::CreateError),
    /// ros2-client refused to create the node.
    #[error("node creation failed: {0}")]
    NodeCreate(String),
    /// Publishing failed.
    #[error("publish on {topic} failed: {reason}")]
    Publish {
        /// ROS topic name.
        topic: String,
        /// Error text from the DDS layer.
        reason: String,
    },
    /// DDS Security was asked for and cannot be had (see `security.rs`).
    #[error("{0}")]
    Security(String),
    /// The secured participant could not be opened (a file of the enclave is bad).
    #[error("DDS Security enclave {enclave}: {reason}")]
    SecureParticipant {
        /// The enclave directory.
        enclave: String,
        /// rustdds's reason.
        reason: String,
    },
    /// Installing a signal handler or a tracing subscriber failed.
    #[error("runtime setup failed: {0}")]
    Setup(String),
}

/// Result alias for this crate.
pub type Result<T, E = NodeError> = std::result::Result<T, E>;
