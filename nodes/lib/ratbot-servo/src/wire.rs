//! Bytes and time on the wire for one control cycle: one Sync Write of goal positions and
//! one (Fast) Sync Read of present positions, per DYNAMIXEL Protocol 2.0 packet layouts.
//!
//! Instruction packet: `FF FF FD 00 | ID | LEN_L LEN_H | INST | params | CRC_L CRC_H`,
//! 10 bytes around the parameters. Status packet: the same plus one ERR byte (11).
//! Byte stuffing (an extra 0xFD after FF FF FD in the body) adds bytes only for unlucky data.

use std::time::Duration;

/// Bytes of an instruction packet around its parameters.
pub const INSTRUCTION_OVERHEAD: usize = 10;
/// Bytes of a status packet around its data.
pub const STATUS_OVERHEAD: usize = 11;

/// Sync Write of `len` bytes to each of `n` servos.
pub fn sync_write_bytes(n: usize, len: usize) -> usize {
    INSTRUCTION_OVERHEAD + 4 + n * (1 + len)
}
/// Sync Read / Fast Sync Read instruction for `n` servos.
pub fn sync_read_request_bytes(n: usize) -> usize {
    INSTRUCTION_OVERHEAD + 4 + n
}
/// Sync Read answers: one status packet per servo.
pub fn sync_read_reply_bytes(n: usize, len: usize) -> usize {
    n * (STATUS_OVERHEAD + len)
}
/// Fast Sync Read answer: one packet, `ERR ID DATA CRC` per servo after an 8-byte head.
pub fn fast_sync_read_reply_bytes(n: usize, len: usize) -> usize {
    8 + n * (len + 4)
}

/// Ping: the instruction and its 3-byte answer (model number, firmware).
pub const PING_BYTES: (usize, usize) = (INSTRUCTION_OVERHEAD, STATUS_OVERHEAD + 3);

/// Read of `len` bytes from one servo: (request, answer) bytes.
pub fn read_bytes(len: usize) -> (usize, usize) {
    (INSTRUCTION_OVERHEAD + 4, STATUS_OVERHEAD + len)
}
/// Write of `len` bytes to one servo: (request, answer) bytes.
pub fn write_bytes(len: usize) -> (usize, usize) {
    (INSTRUCTION_OVERHEAD + 2 + len, STATUS_OVERHEAD)
}

/// What bounds one transaction's wait for its answer, after the ROBOTIS DYNAMIXEL SDK's
/// packet timeout (`PortHandlerLinux::setPacketTimeout`: bytes x byte time + 2 x USB
/// latency timer + 2 ms): the bytes of request and answer at the baud rate, one Return
/// Delay Time per status packet, the latency timer twice (it can hold the request on the
/// way out and the answer on the way in), and a slack for the host.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Bit rate (8N1: 10 bits a byte).
    pub baud: u32,
    /// Return Delay Time the servos were set to.
    pub return_delay: Duration,
    /// The USB-serial adapter's latency timer (zero for a pty or an on-board UART).
    pub latency_timer: Duration,
    /// Added to every timeout.
    pub slack: Duration,
}

impl Timing {
    /// Time of `bytes` on the wire.
    pub fn wire(&self, bytes: usize) -> Duration {
        Duration::from_secs_f64(10.0 * bytes as f64 / f64::from(self.baud.max(1)))
    }
    /// How long to wait for the answers of a transaction that sends `tx` bytes and expects
    /// `rx` bytes in `replies` status packets.
    pub fn timeout(&self, tx: usize, rx: usize, replies: usize) -> Duration {
        self.wire(tx + rx)
            + self.return_delay * u32::try_from(replies).unwrap_or(u32::MAX)
            + self.latency_timer * 2
            + self.slack
    }
}

/// One cycle's traffic.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CycleBudget {
    /// Bytes host -> servos.
    pub tx_bytes: usize,
    /// Bytes servos -> host.
    pub rx_bytes: usize,
    /// Status packets (each waits Return Delay Time before it starts).
    pub replies: usize,
}

impl CycleBudget {
    /// The protocol minimum for `n` servos with `len`-byte goal/present fields.
    pub fn minimum(n: usize, len: usize, fast: bool) -> Self {
        Self {
            tx_bytes: sync_write_bytes(n, len) + sync_read_request_bytes(n),
            rx_bytes: if fast {
                fast_sync_read_reply_bytes(n, len)
            } else {
                sync_read_reply_bytes(n, len)
            },
            replies: if fast { 1 } else { n },
        }
    }
    /// Seconds on the wire at `baud` (10 bits a byte, 8N1) plus the return delays.
    pub fn seconds(&self, baud: u32, return_delay_us: u32) -> f64 {
        let bits = 10.0 * (self.tx_bytes + self.rx_bytes) as f64;
        bits / f64::from(baud) + self.replies as f64 * f64::from(return_delay_us) * 1e-6
    }
    /// Highest loop rate the wire leaves, Hz.
    pub fn max_rate_hz(&self, baud: u32, return_delay_us: u32) -> f64 {
        1.0 / self.seconds(baud, return_delay_us)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sizes_match_the_emanual_examples() {
        // e-Manual Sync Write example: 2 servos, 4 bytes: LEN 0x11 = 17 -> 7 + 17 = 24 bytes.
        assert_eq!(sync_write_bytes(2, 4), 24);
        // Sync Read example: 2 ids: LEN 0x09 -> 16 bytes; each status LEN 0x08 -> 15 bytes.
        assert_eq!(sync_read_request_bytes(2), 16);
        assert_eq!(sync_read_reply_bytes(2, 4), 30);
        assert_eq!(fast_sync_read_reply_bytes(2, 4), 24);
    }

    #[test]
    fn timeouts_follow_the_sdk_formula() {
        let t = Timing {
            baud: 1_000_000,
            return_delay: Duration::ZERO,
            latency_timer: Duration::from_millis(1),
            slack: Duration::from_millis(2),
        };
        // Read of 4 bytes: 14 + 15 bytes = 290 us, + 2 x 1 ms + 2 ms.
        let (tx, rx) = read_bytes(4);
        assert_eq!(t.timeout(tx, rx, 1), Duration::from_micros(4290));
        // Fast Sync Read of 9 servos at 57600 with the factory 500 us return delay.
        let slow = Timing {
            baud: 57_600,
            return_delay: Duration::from_micros(500),
            ..t
        };
        let got = slow.timeout(
            sync_read_request_bytes(9),
            fast_sync_read_reply_bytes(9, 4),
            1,
        );
        let want = 10.0 * (23.0 + 80.0) / 57_600.0 + 500e-6 + 2e-3 + 2e-3;
        assert!((got.as_secs_f64() - want).abs() < 1e-9, "{got:?}");
        // Plain Sync Read waits one return delay per servo.
        let plain = slow.timeout(sync_read_request_bytes(9), sync_read_reply_bytes(9, 4), 9);
        assert!(plain > got + Duration::from_micros(4000));
    }

    #[test]
    fn nine_servos() {
        let fast = CycleBudget::minimum(9, 4, true);
        assert_eq!(fast.tx_bytes + fast.rx_bytes, 59 + 23 + 80);
        let t = fast.seconds(1_000_000, 0);
        assert!((t - 162e-5).abs() < 1e-12);
        let slow = CycleBudget::minimum(9, 4, false);
        assert!(slow.max_rate_hz(1_000_000, 0) < fast.max_rate_hz(1_000_000, 0));
    }
}
