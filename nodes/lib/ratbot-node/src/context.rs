//! DDS participant / ROS 2 context creation: domain id and network interface selection.

use std::net::IpAddr;
use std::path::PathBuf;

use ros2_client::Context;
use rustdds::DomainParticipantBuilder;

use crate::error::{NodeError, Result};
use crate::event_loop::EventLoopPlace;

/// Environment variable holding the ROS 2 domain id (0..=232), as in stock ROS 2.
pub const ENV_DOMAIN_ID: &str = "ROS_DOMAIN_ID";
/// Environment variable restricting DDS to interfaces/addresses, e.g. `eth0,wlan0` or `192.168.1.5`.
pub const ENV_DDS_INTERFACES: &str = "RATBOT_DDS_INTERFACES";
/// Largest domain id ROS 2 accepts (port arithmetic overflows above it).
pub const MAX_DOMAIN_ID: u16 = 232;

/// Default largest sample any reader of a node reassembles from fragments, bytes. A
/// larger one is dropped on its first fragment without allocating (patched rustdds, see
/// `third_party/PATCHES.md`), and a reliable channel moves on past it.
pub const DEFAULT_MAX_FRAGMENTED_SAMPLE_BYTES: usize = 1 << 20;

static MAX_FRAGMENTED_SAMPLE_BYTES: std::sync::atomic::AtomicUsize =
    std::sync::atomic::AtomicUsize::new(DEFAULT_MAX_FRAGMENTED_SAMPLE_BYTES);

/// Sets the largest sample this process's readers reassemble (before the next
/// participant is opened; the recorder raises it).
pub fn set_max_fragmented_sample_bytes(bytes: usize) {
    MAX_FRAGMENTED_SAMPLE_BYTES.store(bytes, std::sync::atomic::Ordering::Relaxed);
}

/// The limit [`DdsConfig::create_context`] applies.
pub fn max_fragmented_sample_bytes() -> usize {
    MAX_FRAGMENTED_SAMPLE_BYTES.load(std::sync::atomic::Ordering::Relaxed)
}

/// How to open the DDS participant that backs a node.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct DdsConfig {
    /// DDS domain id (0..=232).
    pub domain_id: u16,
    /// If set, only these local IPv4 addresses are used for multicast and advertised in discovery.
    pub only_addresses: Option<Vec<IpAddr>>,
    /// If set, the participant is secured with this SROS2 enclave directory's files
    /// (`security.rs`).
    pub enclave: Option<PathBuf>,
    /// Where the participant's event loop runs (`event_loop.rs`).
    pub event_loop: EventLoopPlace,
}

impl DdsConfig {
    /// Config for an explicit domain id and all interfaces (what tests use); the event
    /// loop's place from `RATBOT_DDS_EVENT_LOOP`, as for a node.
    pub fn with_domain(domain_id: u16) -> Result<Self> {
        Ok(Self {
            domain_id: check_domain_id(domain_id)?,
            only_addresses: None,
            enclave: None,
            event_loop: EventLoopPlace::from_env()?,
        })
    }

    /// Config from `ROS_DOMAIN_ID` (default 0), `RATBOT_DDS_INTERFACES` (default all) and
    /// `RATBOT_DDS_EVENT_LOOP` (default `runtime`).
    pub fn from_env() -> Result<Self> {
        let domain_id = match std::env::var(ENV_DOMAIN_ID) {
            Ok(s) if !s.trim().is_empty() => parse_domain_id(&s)?,
            _ => 0,
        };
        let only_addresses = match std::env::var(ENV_DDS_INTERFACES) {
            Ok(s) if !s.trim().is_empty() => Some(resolve_interfaces(&s)?),
            _ => None,
        };
        Ok(Self {
            domain_id,
            only_addresses,
            enclave: None,
            event_loop: EventLoopPlace::from_env()?,
        })
    }

    /// Opens the DDS participant and wraps it in a ros2-client [`Context`].
    pub fn create_context(&self) -> Result<Context> {
        rustdds::set_max_fragmented_sample_size(max_fragmented_sample_bytes());
        let mut builder = DomainParticipantBuilder::new(check_domain_id(self.domain_id)?);
        if let Some(addrs) = &self.only_addresses {
            builder = builder.with_only_networks(with_loopback(addrs));
        }
        let participant = match &self.enclave {
            None => builder.build().map_err(ros2_client::CreateError::from)?,
            Some(dir) => crate::security::secure(builder, dir)?
                .build()
                .map_err(|e| NodeError::SecureParticipant {
                    enclave: dir.display().to_string(),
                    reason: e.to_string(),
                })?,
        };
        if self.event_loop == EventLoopPlace::Runtime {
            crate::event_loop::move_to_runtime(&participant);
        }
        Ok(Context::from_domain_participant(participant)?)
    }
}

/// The pinned addresses plus 127.0.0.1. Without loopback, readers on this host advertise
/// only the pinned interface, so a writer reaches them by multicast out of it: every
/// robot-internal sample (`/joint_commands` at 400/s) crossed the lab link with
/// `--dds-interfaces lab0`. With it, rustdds reaches a same-host reader over loopback;
/// loopback never leaves the host, and peers elsewhere never use its locator.
fn with_loopback(addrs: &[IpAddr]) -> Vec<IpAddr> {
    let lo = IpAddr::V4(std::net::Ipv4Addr::LOCALHOST);
    let mut all = addrs.to_vec();
    if !all.contains(&lo) {
        all.push(lo);
    }
    all
}

fn check_domain_id(id: u16) -> Result<u16> {
    if id > MAX_DOMAIN_ID {
        return Err(NodeError::BadDomainId {
            value: id.to_string(),
        });
    }
    Ok(id)
}

/// Parses a domain id as `ROS_DOMAIN_ID` holds it; rejects anything outside 0..=232.
pub fn parse_domain_id(s: &str) -> Result<u16> {
    let bad = || NodeError::BadDomainId {
        value: s.to_string(),
    };
    let id: u16 = s.trim().parse().map_err(|_| bad())?;
    if id > MAX_DOMAIN_ID {
        return Err(bad());
    }
    Ok(id)
}

/// Resolves a comma-separated list of interface names and/or IP addresses to local IPv4 addresses.
///
/// Interface names map to all their IPv4 addresses; literal addresses must be configured locally.
pub fn resolve_interfaces(list: &str) -> Result<Vec<IpAddr>> {
    let ifaces = netdev::get_interfaces();
    let local: Vec<IpAddr> = ifaces
        .iter()
        .flat_map(|i| {
            i.ipv4
                .iter()
                .map(|n| IpAddr::V4(n.addr()))
                .chain(i.ipv6.iter().map(|n| IpAddr::V6(n.addr())))
        })
        .collect();
    let mut out = Vec::new();
    for entry in list.split(',').map(str::trim).filter(|e| !e.is_empty()) {
        if let Ok(addr) = entry.parse::<IpAddr>() {
            if !local.contains(&addr) {
                return Err(NodeError::AddressNotLocal { addr });
            }
            out.push(addr);
        } else if let Some(iface) = ifaces.iter().find(|i| i.name == entry) {
            let v4: Vec<IpAddr> = iface.ipv4.iter().map(|n| IpAddr::V4(n.addr())).collect();
            if v4.is_empty() {
                return Err(NodeError::InterfaceWithoutAddress {
                    name: entry.to_string(),
                });
            }
            out.extend(v4);
        } else {
            return Err(NodeError::UnknownInterface {
                name: entry.to_string(),
                known: ifaces
                    .iter()
                    .map(|i| i.name.as_str())
                    .collect::<Vec<_>>()
                    .join(","),
            });
        }
    }
    out.dedup();
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pinned_interfaces_keep_loopback() {
        let lab: IpAddr = "198.18.0.1".parse().expect("address");
        let lo = IpAddr::V4(std::net::Ipv4Addr::LOCALHOST);
        assert_eq!(with_loopback(&[lab]), [lab, lo]);
        assert_eq!(with_loopback(&[lo, lab]), [lo, lab]);
    }

    #[test]
    fn domain_ids() {
        assert_eq!(parse_domain_id("0").ok(), Some(0));
        assert_eq!(parse_domain_id(" 232 ").ok(), Some(232));
        assert!(parse_domain_id("233").is_err());
        assert!(parse_domain_id("-1").is_err());
        assert!(parse_domain_id("abc").is_err());
        let msg = parse_domain_id("999").unwrap_err().to_string();
        assert!(msg.contains("0..=232"), "{msg}");
        assert!(DdsConfig::with_domain(300).is_err());
    }

    #[test]
    fn interfaces() {
        let lo = resolve_interfaces("lo").expect("lo exists");
        assert!(lo.contains(&"127.0.0.1".parse::<IpAddr>().unwrap()));
        assert_eq!(
            resolve_interfaces("127.0.0.1").ok(),
            Some(vec!["127.0.0.1".parse().unwrap()])
        );
        assert!(matches!(
            resolve_interfaces("no_such_if0"),
            Err(NodeError::UnknownInterface { .. })
        ));
        assert!(matches!(
            resolve_interfaces("203.0.113.77"),
            Err(NodeError::AddressNotLocal { .. })
        ));
    }
}
