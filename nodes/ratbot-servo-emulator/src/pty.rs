//! The chain on a pseudo-terminal: a thread that reads instruction packets from the pty
//! master and writes status packets back, and a symlink so any program can open the slave
//! as its serial port.

use std::{
    io,
    os::fd::{AsFd, OwnedFd},
    path::{Path, PathBuf},
    sync::{
        Arc, Mutex,
        atomic::{AtomicBool, Ordering},
    },
    thread::JoinHandle,
    time::{Duration, Instant},
};

use nix::{
    poll::{PollFd, PollFlags, PollTimeout, poll},
    pty::openpty,
    sys::termios::{SetArg, cfmakeraw, tcgetattr, tcsetattr},
};

use crate::{chain::Chain, packet::Framer};

/// A running emulator. Dropping it stops the thread, closes the pty (like pulling the USB
/// adapter: the client's port hangs up) and removes the link.
pub struct Emulator {
    chain: Arc<Mutex<Chain>>,
    stop: Arc<AtomicBool>,
    thread: Option<JoinHandle<()>>,
    link: PathBuf,
    slave_path: PathBuf,
}

fn nix_io(e: nix::Error) -> io::Error {
    io::Error::from_raw_os_error(e as i32)
}

impl Emulator {
    /// Opens a raw pty, links `link` to its slave and serves `chain` on it.
    pub fn start(link: &Path, chain: Chain) -> io::Result<Self> {
        let pty = openpty(None, None).map_err(nix_io)?;
        // Raw mode on the slave from the start: no echo, no line discipline, so no byte the
        // host sends comes back before the host's own serial library sets the mode.
        let mut t = tcgetattr(&pty.slave).map_err(nix_io)?;
        cfmakeraw(&mut t);
        tcsetattr(&pty.slave, SetArg::TCSANOW, &t).map_err(nix_io)?;
        let slave_path = nix::unistd::ttyname(&pty.slave).map_err(nix_io)?;
        match std::fs::symlink_metadata(link) {
            Ok(m) if m.file_type().is_symlink() => std::fs::remove_file(link)?,
            Ok(_) => {
                return Err(io::Error::new(
                    io::ErrorKind::AlreadyExists,
                    format!(
                        "{} exists and is not a symlink; not replacing it",
                        link.display()
                    ),
                ));
            }
            Err(_) => {}
        }
        std::os::unix::fs::symlink(&slave_path, link)?;
        let chain = Arc::new(Mutex::new(chain));
        let stop = Arc::new(AtomicBool::new(false));
        let (c, s) = (chain.clone(), stop.clone());
        let master = pty.master;
        // The slave stays open here too, so the master never reads EIO between clients.
        let slave = pty.slave;
        let thread = std::thread::Builder::new()
            .name("servo-emulator".into())
            .spawn(move || serve(master, slave, c, s))?;
        Ok(Self {
            chain,
            stop,
            thread: Some(thread),
            link: link.to_path_buf(),
            slave_path,
        })
    }

    /// The chain, to inspect servos, inject faults and read counters while it runs.
    pub fn chain(&self) -> &Arc<Mutex<Chain>> {
        &self.chain
    }

    /// Runs `f` on the locked chain.
    pub fn with<R>(&self, f: impl FnOnce(&mut Chain) -> R) -> R {
        let mut g = self.chain.lock().unwrap_or_else(|p| p.into_inner());
        f(&mut g)
    }

    /// The pty slave (what the link points to).
    pub fn slave_path(&self) -> &Path {
        &self.slave_path
    }

    /// The link.
    pub fn link(&self) -> &Path {
        &self.link
    }

    /// Stops and returns the chain's final state.
    pub fn stop(mut self) -> Chain {
        self.shutdown();
        self.with(|c| c.clone())
    }

    fn shutdown(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        if std::fs::read_link(&self.link).ok().as_deref() == Some(self.slave_path.as_path()) {
            let _ = std::fs::remove_file(&self.link);
        }
    }
}

impl Drop for Emulator {
    fn drop(&mut self) {
        self.shutdown();
    }
}

fn serve(master: OwnedFd, _slave: OwnedFd, chain: Arc<Mutex<Chain>>, stop: Arc<AtomicBool>) {
    let mut framer = Framer::default();
    let mut buf = [0u8; 1024];
    let mut last = Instant::now();
    while !stop.load(Ordering::Relaxed) {
        let mut fds = [PollFd::new(master.as_fd(), PollFlags::POLLIN)];
        let ready = poll(&mut fds, PollTimeout::from(1u8)).unwrap_or(0);
        let now = Instant::now();
        let dt = now.duration_since(last).as_secs_f64();
        last = now;
        let mut c = chain.lock().unwrap_or_else(|p| p.into_inner());
        c.advance(dt);
        if ready <= 0 {
            continue;
        }
        let n = match nix::unistd::read(&master, &mut buf) {
            Ok(n) => n,
            Err(nix::Error::EAGAIN | nix::Error::EINTR) => continue,
            Err(e) => {
                tracing::warn!("pty read failed: {e}");
                std::thread::sleep(Duration::from_millis(5));
                continue;
            }
        };
        c.stats.rx_bytes += n as u64;
        let frames = framer.push(&buf[..n]);
        let mut replies = Vec::new();
        for f in &frames {
            replies.extend(c.handle(f));
        }
        // The request's own time on the wire, then each answer's return delay and bytes.
        let request_time = c.wire(n);
        let reply_times: Vec<Duration> = replies.iter().map(|r| c.wire(r.bytes.len())).collect();
        drop(c);
        if !replies.is_empty() {
            std::thread::sleep(request_time);
        }
        let mut sent = 0u64;
        for (r, wire) in replies.into_iter().zip(reply_times) {
            let wait = r.delay + wire;
            if !wait.is_zero() {
                std::thread::sleep(wait);
            }
            if write_all(&master, &r.bytes).is_ok() {
                sent += r.bytes.len() as u64;
            }
        }
        if sent > 0 {
            chain
                .lock()
                .unwrap_or_else(|p| p.into_inner())
                .stats
                .tx_bytes += sent;
        }
    }
}

fn write_all(fd: &OwnedFd, mut bytes: &[u8]) -> io::Result<()> {
    while !bytes.is_empty() {
        match nix::unistd::write(fd, bytes) {
            Ok(0) => return Err(io::ErrorKind::WriteZero.into()),
            Ok(n) => bytes = &bytes[n..],
            Err(nix::Error::EAGAIN | nix::Error::EINTR) => {
                std::thread::sleep(Duration::from_micros(100));
            }
            Err(e) => return Err(nix_io(e)),
        }
    }
    Ok(())
}
