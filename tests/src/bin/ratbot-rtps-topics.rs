//! ratbot-rtps-topics: which DDS topics cross a network interface, counted from the RTPS
//! datagrams on it (a raw packet socket, both directions) for a while. The topic of each
//! writer comes from its SEDP announcement crossing the same interface, so start it
//! before the peers on the other side. Needs CAP_NET_RAW (inside `lab-net` hosts it has
//! it). Prints `announced: TOPIC*WRITERS ...`, then one line per topic and direction:
//! `TOPIC out|in data=N heartbeat=N gap=N` (`unknown`: a writer whose announcement did not
//! cross; `protected`: DDS Security submessages, unreadable).

use std::collections::HashMap;
use std::ffi::CString;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::Parser;
use ratbot_system_tests::rtps_topics::TopicCounter;

#[derive(Parser)]
#[command(about = "Counts the RTPS traffic of each DDS topic crossing one network interface")]
struct Cli {
    /// The interface (e.g. lab0).
    #[arg(long)]
    iface: String,
    /// How long to count.
    #[arg(long, default_value_t = 10.0)]
    seconds: f64,
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match count(&cli) {
        Ok(c) => {
            let announced: Vec<String> = c
                .announced()
                .into_iter()
                .map(|(t, n)| format!("{t}*{n}"))
                .collect();
            println!("announced: {}", announced.join(" "));
            for (topic, out, n) in c.report() {
                let dir = if out { "out" } else { "in" };
                println!(
                    "{topic} {dir} data={} heartbeat={} gap={}",
                    n.data, n.heartbeat, n.gap
                );
            }
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("ratbot-rtps-topics: {e}");
            ExitCode::FAILURE
        }
    }
}

fn count(cli: &Cli) -> Result<TopicCounter, String> {
    let name = CString::new(cli.iface.as_str()).map_err(|_| "bad interface name".to_string())?;
    // SAFETY: a NUL-terminated name.
    let index = unsafe { libc::if_nametoindex(name.as_ptr()) };
    if index == 0 {
        return Err(format!("no interface {}", cli.iface));
    }
    let sock = PacketSocket::open(index as i32).map_err(|e| {
        format!(
            "raw packet socket on {}: {e} (needs CAP_NET_RAW)",
            cli.iface
        )
    })?;
    let mut counter = TopicCounter::default();
    let mut frags = Fragments::default();
    let mut buf = vec![0u8; 65536];
    let end = Instant::now() + Duration::from_secs_f64(cli.seconds);
    while Instant::now() < end {
        let Some((n, outgoing)) = sock.recv(&mut buf) else {
            continue;
        };
        if let Some(udp) = frags.udp_payload(&buf[..n]) {
            counter.datagram(&udp, outgoing);
        }
    }
    Ok(counter)
}

/// An AF_PACKET datagram socket (packets without the link header) bound to one
/// interface, with a 100 ms receive timeout. ETH_P_ALL: the kernel hands outgoing packets
/// only to sockets of every protocol.
struct PacketSocket(libc::c_int);

impl PacketSocket {
    fn open(ifindex: i32) -> std::io::Result<Self> {
        let proto = (libc::ETH_P_ALL as u16).to_be();
        // SAFETY: plain socket calls on a descriptor we own; the structs are initialised.
        unsafe {
            let fd = libc::socket(libc::AF_PACKET, libc::SOCK_DGRAM, proto as i32);
            if fd < 0 {
                return Err(std::io::Error::last_os_error());
            }
            let s = PacketSocket(fd);
            let mut addr: libc::sockaddr_ll = std::mem::zeroed();
            addr.sll_family = libc::AF_PACKET as u16;
            addr.sll_protocol = proto;
            addr.sll_ifindex = ifindex;
            if libc::bind(
                fd,
                &addr as *const _ as *const libc::sockaddr,
                std::mem::size_of::<libc::sockaddr_ll>() as u32,
            ) < 0
            {
                return Err(std::io::Error::last_os_error());
            }
            let tv = libc::timeval {
                tv_sec: 0,
                tv_usec: 100_000,
            };
            let rcvbuf: libc::c_int = 16 << 20;
            for (opt, ptr, len) in [
                (
                    libc::SO_RCVTIMEO,
                    &tv as *const _ as *const libc::c_void,
                    std::mem::size_of::<libc::timeval>(),
                ),
                (
                    libc::SO_RCVBUF,
                    &rcvbuf as *const _ as *const libc::c_void,
                    std::mem::size_of::<libc::c_int>(),
                ),
            ] {
                if libc::setsockopt(fd, libc::SOL_SOCKET, opt, ptr, len as u32) < 0 {
                    return Err(std::io::Error::last_os_error());
                }
            }
            Ok(s)
        }
    }

    /// One IPv4 packet: its length and whether it was outgoing; `None` on the timeout or
    /// another protocol.
    fn recv(&self, buf: &mut [u8]) -> Option<(usize, bool)> {
        // SAFETY: buf and addr outlive the call; lengths are theirs.
        unsafe {
            let mut addr: libc::sockaddr_ll = std::mem::zeroed();
            let mut len = std::mem::size_of::<libc::sockaddr_ll>() as u32;
            let n = libc::recvfrom(
                self.0,
                buf.as_mut_ptr() as *mut libc::c_void,
                buf.len(),
                0,
                &mut addr as *mut _ as *mut libc::sockaddr,
                &mut len,
            );
            if n <= 0 || addr.sll_protocol != (libc::ETH_P_IP as u16).to_be() {
                return None;
            }
            Some((n as usize, addr.sll_pkttype == libc::PACKET_OUTGOING))
        }
    }
}

impl Drop for PacketSocket {
    fn drop(&mut self) {
        // SAFETY: our descriptor, closed once.
        unsafe { libc::close(self.0) };
    }
}

/// An IPv4 datagram: source, destination, identification.
type DatagramKey = ([u8; 4], [u8; 4], u16);
/// A fragment: offset, bytes, more fragments follow.
type Piece = (usize, Vec<u8>, bool);

/// IPv4 reassembly of fragmented UDP datagrams (RTPS datagrams above the link's MTU).
#[derive(Default)]
struct Fragments {
    pending: HashMap<DatagramKey, Vec<Piece>>,
}

impl Fragments {
    /// The UDP payload of an IPv4 packet, once every fragment of it arrived.
    fn udp_payload(&mut self, ip: &[u8]) -> Option<Vec<u8>> {
        if ip.len() < 20 || ip[0] >> 4 != 4 || ip[9] != libc::IPPROTO_UDP as u8 {
            return None;
        }
        let ihl = (ip[0] & 0x0f) as usize * 4;
        let total = (u16::from_be_bytes([ip[2], ip[3]]) as usize).min(ip.len());
        let body = ip.get(ihl..total)?;
        let flags_off = u16::from_be_bytes([ip[6], ip[7]]);
        let more = flags_off & 0x2000 != 0;
        let offset = (flags_off & 0x1fff) as usize * 8;
        let datagram = if !more && offset == 0 {
            body.to_vec()
        } else {
            let key = (
                ip[12..16].try_into().ok()?,
                ip[16..20].try_into().ok()?,
                u16::from_be_bytes([ip[4], ip[5]]),
            );
            if self.pending.len() > 1024 {
                self.pending.clear(); // lost fragments must not grow this for ever
            }
            let pieces = self.pending.entry(key).or_default();
            pieces.push((offset, body.to_vec(), more));
            pieces.sort_by_key(|p| p.0);
            let complete = pieces.last().is_some_and(|p| !p.2)
                && pieces
                    .iter()
                    .try_fold(0usize, |next, p| (p.0 == next).then_some(next + p.1.len()))
                    .is_some();
            if !complete {
                return None;
            }
            let pieces = self.pending.remove(&key)?;
            pieces.into_iter().flat_map(|p| p.1).collect()
        };
        // The UDP header, then the payload.
        datagram.get(8..).map(<[u8]>::to_vec)
    }
}
