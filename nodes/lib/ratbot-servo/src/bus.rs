//! A servo bus: the few transactions the bridge needs, over `rustypot`'s Protocol 2.0
//! handler and a `serialport` port. Errors become values naming the servo at fault.

use std::{
    io,
    path::{Path, PathBuf},
    time::Duration,
};

use rustypot::{CommunicationErrorKind, DynamixelProtocolHandler, SyncReadError};
use serialport::{ClearBuffer, SerialPort};

use crate::wire::{self, Timing};

/// A failed bus transaction.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum BusError {
    /// No (complete) status packet in time.
    #[error("servo {id:?}: no status packet (timeout)")]
    Timeout {
        /// The servo that did not answer, when known.
        id: Option<u8>,
    },
    /// A status packet with a bad CRC.
    #[error("servo {id:?}: status packet CRC error")]
    Checksum {
        /// The servo whose packet was corrupt, when known.
        id: Option<u8>,
    },
    /// Bytes that do not frame a status packet, or the wrong id.
    #[error("servo {id:?}: malformed status packet: {detail}")]
    Malformed {
        /// The servo, when known.
        id: Option<u8>,
        /// What was wrong.
        detail: String,
    },
    /// The servo answered with an instruction error number (bits 0-6 of the error byte).
    #[error("servo {id}: refused the instruction (error 0x{code:02X})")]
    Refused {
        /// Servo.
        id: u8,
        /// Error byte.
        code: u8,
    },
    /// The port is gone (adapter unplugged, pty closed) or failed below the protocol.
    #[error("serial port failed: {0}")]
    Disconnected(String),
    /// The protocol handler cannot do this.
    #[error("unsupported: {0}")]
    Unsupported(String),
}

impl BusError {
    /// The servo this error is pinned on, if any.
    pub fn servo(&self) -> Option<u8> {
        match self {
            BusError::Timeout { id }
            | BusError::Checksum { id }
            | BusError::Malformed { id, .. } => *id,
            BusError::Refused { id, .. } => Some(*id),
            _ => None,
        }
    }
    /// Whether the port itself is gone.
    pub fn is_disconnect(&self) -> bool {
        matches!(self, BusError::Disconnected(_))
    }
}

type DynError = Box<dyn std::error::Error>;

/// Maps rustypot's boxed errors to [`BusError`], pinning them on `id` unless a
/// [`SyncReadError`] names another servo.
fn classify(e: &DynError, id: Option<u8>) -> BusError {
    if let Some(s) = e.downcast_ref::<SyncReadError>() {
        return classify(&s.cause, Some(s.id));
    }
    if let Some(k) = e.downcast_ref::<CommunicationErrorKind>() {
        return match k {
            CommunicationErrorKind::ChecksumError => BusError::Checksum { id },
            CommunicationErrorKind::TimeoutError => BusError::Timeout { id },
            CommunicationErrorKind::ParsingError => BusError::Malformed {
                id,
                detail: "not a status packet".into(),
            },
            CommunicationErrorKind::IncorrectId(a, b) => BusError::Malformed {
                id,
                detail: format!("answer from id {b} instead of {a}"),
            },
            CommunicationErrorKind::Unsupported => BusError::Unsupported(k.to_string()),
        };
    }
    if let Some(io) = e.downcast_ref::<io::Error>() {
        return classify_io(io, id);
    }
    if let Some(se) = e.downcast_ref::<serialport::Error>() {
        return BusError::Disconnected(se.to_string());
    }
    BusError::Malformed {
        id,
        detail: e.to_string(),
    }
}

fn classify_io(e: &io::Error, id: Option<u8>) -> BusError {
    match e.kind() {
        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted => {
            BusError::Timeout { id }
        }
        _ => BusError::Disconnected(e.to_string()),
    }
}

/// The transactions the bridge uses. Addresses and lengths are control-table units.
pub trait ServoBus {
    /// Ping one servo.
    fn ping(&mut self, id: u8) -> Result<(), BusError>;
    /// Read `len` bytes at `addr`; returns the data and the status error byte (alert bit).
    fn read(&mut self, id: u8, addr: u16, len: u8) -> Result<(Vec<u8>, u8), BusError>;
    /// Write `data` at `addr`; returns the status error byte. Non-zero instruction errors are
    /// [`BusError::Refused`].
    fn write(&mut self, id: u8, addr: u16, data: &[u8]) -> Result<u8, BusError>;
    /// One Sync Write of `data[i]` to `ids[i]` (no answer).
    fn sync_write(&mut self, ids: &[u8], addr: u16, data: &[Vec<u8>]) -> Result<(), BusError>;
    /// One (Fast) Sync Read: data and error byte per id, in order.
    fn sync_read(&mut self, ids: &[u8], addr: u16, len: u8)
    -> Result<Vec<(Vec<u8>, u8)>, BusError>;
    /// Whether the port still leads to the device it was opened on.
    fn alive(&mut self) -> bool;
}

fn addr8(addr: u16) -> Result<u8, BusError> {
    // rustypot takes 8-bit addresses; everything the bridge touches is below 256.
    u8::try_from(addr).map_err(|_| BusError::Unsupported(format!("address {addr} above 255")))
}

/// The device number behind a path (follows symlinks), to notice a replaced device.
fn device_of(path: &Path) -> Option<u64> {
    use std::os::unix::fs::MetadataExt;
    std::fs::metadata(path).ok().map(|m| m.rdev())
}

/// A Protocol 2.0 bus on a serial port. Every transaction waits only as long as its own
/// bytes need ([`Timing::timeout`]), so one silent servo costs one short timeout.
pub struct DynamixelBus {
    port: Box<dyn SerialPort>,
    dph: DynamixelProtocolHandler,
    path: PathBuf,
    device: Option<u64>,
    timing: Timing,
    /// The last answer failed: a late one may still be on its way.
    dirty: bool,
}

impl std::fmt::Debug for DynamixelBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("DynamixelBus")
            .field("path", &self.path)
            .field("fast_sync_read", &self.dph.fast_sync_read_enabled())
            .finish()
    }
}

impl DynamixelBus {
    /// Opens `path` at `timing.baud`; each transaction's timeout comes from `timing`.
    pub fn open(path: &Path, timing: Timing) -> Result<Self, BusError> {
        let port = serialport::new(path.to_string_lossy(), timing.baud)
            .timeout(timing.slack.max(Duration::from_millis(1)))
            .open()
            .map_err(|e| BusError::Disconnected(format!("{}: {e}", path.display())))?;
        Ok(Self {
            port,
            dph: DynamixelProtocolHandler::v2(),
            path: path.to_path_buf(),
            device: device_of(path),
            timing,
            dirty: false,
        })
    }
    /// The timing the timeouts come from.
    pub fn timing(&self) -> Timing {
        self.timing
    }
    /// Changes it (e.g. once the servos' Return Delay Time is set).
    pub fn set_timing(&mut self, timing: Timing) {
        self.timing = timing;
    }
    /// Before a transaction: drop bytes left from an earlier answer that came too late (else
    /// the protocol handler flushes them itself, sleeping 5 ms a try), and arm the timeout.
    fn prepare(&mut self, (tx, rx): (usize, usize), replies: usize) -> Result<(), BusError> {
        let io = |e: serialport::Error| BusError::Disconnected(e.to_string());
        if self.dirty && replies > 0 {
            // After a failed answer, wait for the line to go quiet (one slack at most, a few
            // times) so a late answer is not read as this transaction's.
            self.port.set_timeout(self.timing.slack).map_err(io)?;
            let mut buf = [0u8; 256];
            for _ in 0..4 {
                match self.port.read(&mut buf) {
                    Ok(n) if n > 0 => continue,
                    Ok(_) => break,
                    Err(e) if e.kind() == io::ErrorKind::TimedOut => break,
                    Err(e) => return Err(classify_io(&e, None)),
                }
            }
            self.dirty = false;
        }
        self.port.clear(ClearBuffer::Input).map_err(io)?;
        self.port
            .set_timeout(self.timing.timeout(tx, rx, replies))
            .map_err(|e| BusError::Disconnected(e.to_string()))
    }
    /// Routes [`ServoBus::sync_read`] through Fast Sync Read (0x8A) or plain Sync Read.
    pub fn set_fast_sync_read(&mut self, on: bool) {
        self.dph.set_fast_sync_read(on);
    }
    /// Whether sync reads use Fast Sync Read.
    pub fn fast_sync_read(&self) -> bool {
        self.dph.fast_sync_read_enabled()
    }
    fn failed(&mut self, e: BusError) -> BusError {
        self.dirty = true;
        e
    }
    fn check<T>(&mut self, r: Result<T, BusError>) -> Result<T, BusError> {
        r.map_err(|e| self.failed(e))
    }
    /// The path this bus was opened on.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

impl ServoBus for DynamixelBus {
    fn ping(&mut self, id: u8) -> Result<(), BusError> {
        self.prepare(wire::PING_BYTES, 1)?;
        match self.dph.ping(self.port.as_mut(), id) {
            Ok(true) => Ok(()),
            Ok(false) => {
                self.dirty = true;
                Err(BusError::Timeout { id: Some(id) })
            }
            Err(e) => Err(self.failed(classify(&e, Some(id)))),
        }
    }

    fn read(&mut self, id: u8, addr: u16, len: u8) -> Result<(Vec<u8>, u8), BusError> {
        self.prepare(wire::read_bytes(usize::from(len)), 1)?;
        let res = self
            .dph
            .read_with_error(self.port.as_mut(), id, addr8(addr)?, len)
            .map_err(|e| classify(&e, Some(id)));
        let (data, st) = self.check(res)?;
        if st.v2_instruction_error() != 0 {
            return Err(BusError::Refused {
                id,
                code: st.byte(),
            });
        }
        if data.len() != usize::from(len) {
            return Err(BusError::Malformed {
                id: Some(id),
                detail: format!("{} bytes instead of {len}", data.len()),
            });
        }
        Ok((data, st.byte()))
    }

    fn write(&mut self, id: u8, addr: u16, data: &[u8]) -> Result<u8, BusError> {
        self.prepare(wire::write_bytes(data.len()), 1)?;
        let res = self
            .dph
            .write_with_error(self.port.as_mut(), id, addr8(addr)?, data)
            .map_err(|e| classify(&e, Some(id)));
        let st = self.check(res)?;
        if st.v2_instruction_error() != 0 {
            return Err(BusError::Refused {
                id,
                code: st.byte(),
            });
        }
        Ok(st.byte())
    }

    fn sync_write(&mut self, ids: &[u8], addr: u16, data: &[Vec<u8>]) -> Result<(), BusError> {
        let len = data.first().map_or(0, Vec::len);
        self.prepare((wire::sync_write_bytes(ids.len(), len), 0), 0)?;
        self.dph
            .sync_write(self.port.as_mut(), ids, addr8(addr)?, data)
            .map_err(|e| classify(&e, None))
    }

    fn sync_read(
        &mut self,
        ids: &[u8],
        addr: u16,
        len: u8,
    ) -> Result<Vec<(Vec<u8>, u8)>, BusError> {
        let (n, l) = (ids.len(), usize::from(len));
        let expect = if self.fast_sync_read() {
            (wire::fast_sync_read_reply_bytes(n, l), 1)
        } else {
            (wire::sync_read_reply_bytes(n, l), n)
        };
        self.prepare((wire::sync_read_request_bytes(n), expect.0), expect.1)?;
        let res = self
            .dph
            .sync_read_with_error(self.port.as_mut(), ids, addr8(addr)?, len)
            .map_err(|e| classify(&e, ids.first().copied()));
        let out = self.check(res)?;
        let mut v = Vec::with_capacity(out.len());
        for (i, (data, st)) in out.into_iter().enumerate() {
            let id = ids.get(i).copied();
            if data.len() != usize::from(len) {
                return Err(BusError::Malformed {
                    id,
                    detail: format!("{} bytes instead of {len}", data.len()),
                });
            }
            v.push((data, st.byte()));
        }
        if v.len() != ids.len() {
            return Err(BusError::Malformed {
                id: None,
                detail: format!("{} answers for {} servos", v.len(), ids.len()),
            });
        }
        Ok(v)
    }

    fn alive(&mut self) -> bool {
        // A USB adapter unplugged loses its node; a restarted emulator moves the link to a
        // new pty. Either way the path no longer leads to the device we hold open.
        if device_of(&self.path) != self.device {
            return false;
        }
        self.port.bytes_to_read().is_ok()
    }
}

/// Little-endian helpers for control-table values.
pub mod le {
    /// `u16` from the first two bytes, if there are two.
    pub fn u16(b: &[u8]) -> Option<u16> {
        Some(u16::from_le_bytes(b.get(..2)?.try_into().ok()?))
    }
    /// `i32` from the first four bytes, if there are four.
    pub fn i32(b: &[u8]) -> Option<i32> {
        Some(i32::from_le_bytes(b.get(..4)?.try_into().ok()?))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn classifies_rustypot_errors() {
        let e: DynError = Box::new(CommunicationErrorKind::ChecksumError);
        assert_eq!(classify(&e, Some(3)), BusError::Checksum { id: Some(3) });
        let e: DynError = Box::new(io::Error::new(io::ErrorKind::TimedOut, "t"));
        assert_eq!(classify(&e, Some(4)), BusError::Timeout { id: Some(4) });
        let e: DynError = Box::new(io::Error::from_raw_os_error(5)); // EIO
        assert!(classify(&e, None).is_disconnect());
        let e: DynError = Box::new(io::Error::new(io::ErrorKind::UnexpectedEof, "eof"));
        assert!(classify(&e, None).is_disconnect());
    }

    #[test]
    fn little_endian() {
        assert_eq!(le::u16(&[0xB0, 0x04]), Some(1200));
        assert_eq!(le::i32(&[0xFF, 0xFF, 0xFF, 0xFF]), Some(-1));
        assert_eq!(le::i32(&[1, 2]), None);
    }
}
