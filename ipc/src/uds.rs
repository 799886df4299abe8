//! The Unix-domain-socket transport's plumbing (`peg run --transport uds`):
//! a per-game socket folder removed on drop, and a framed stream — each
//! frame a little-endian `u32` length and that many bytes, bounded — with
//! the same spin-then-block, deadline-bounded waits as [`crate::wait_for`].
//! It knows nothing of peg's types: the messages are `peg_protocol::uds`.
//!
//! Sockets stay non-blocking; a wait spins for up to `spin` (yielding the
//! core between tries), then blocks in `poll(2)` in slices of at most
//! [`crate::WAIT_SLICE`], checking the stop flag after each.

use crate::{IpcError, WAIT_SLICE, stop_requested};
use sha2::{Digest, Sha256};
use std::io::{ErrorKind, Read};
use std::os::fd::{AsRawFd, RawFd};
use std::os::unix::fs::DirBuilderExt;
use std::os::unix::net::{UnixListener, UnixStream};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Where the socket folders are made. Not `$TMPDIR`: a socket's path must
/// fit in 108 bytes.
pub const SOCKET_BASE: &str = "/tmp";

/// Name stem of the socket folders: `peg-uds-<hash>-<pid>` under the base.
const DIR_STEM: &str = "peg-uds-";

fn game_hash(game: &str) -> String {
    let digest = Sha256::digest(game.as_bytes());
    digest[..8].iter().map(|b| format!("{b:02x}")).collect()
}

/// The socket folders of `game` under `base` that exist (whatever the
/// supervisor's pid): tests assert there are none after a game.
pub fn socket_dirs(game: &str, base: &Path) -> Vec<PathBuf> {
    let stem = format!("{DIR_STEM}{}-", game_hash(game));
    let Ok(dir) = std::fs::read_dir(base) else {
        return Vec::new();
    };
    dir.flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&stem))
        .map(|e| e.path())
        .collect()
}

/// Why a framed read or write failed.
#[derive(Debug, thiserror::Error)]
pub enum FrameError {
    #[error("the peer closed the connection")]
    Closed,
    #[error("a frame of {len} bytes, more than the {max} allowed")]
    TooLarge { len: usize, max: usize },
    #[error("interrupted")]
    Stopped,
    #[error("not written within the deadline")]
    WriteTimeout,
    #[error(transparent)]
    Io(#[from] std::io::Error),
}

/// One game's socket folder: `<base>/peg-uds-<h>-<pid>/` (mode 0700), where
/// `<h>` is the first 16 hex digits of SHA-256(game id) and `<pid>` the
/// supervisor's; it holds `owner.game`, the id. Dropping it removes the
/// folder and everything in it.
#[derive(Debug)]
pub struct SocketDir {
    path: PathBuf,
}

impl SocketDir {
    /// Creates the folder of `game` under `base`, first removing the
    /// folders that supervisors no longer alive left behind.
    pub fn create(game: &str, base: &Path) -> Result<SocketDir, IpcError> {
        crate::check_game_id(game)?;
        for d in clean_stale_socket_dirs(base) {
            tracing::info!(dir = %d.display(), "removed a killed game's socket folder");
        }
        let path = base.join(format!(
            "{DIR_STEM}{}-{}",
            game_hash(game),
            std::process::id()
        ));
        std::fs::DirBuilder::new()
            .mode(0o700)
            .create(&path)
            .map_err(|source| match source.kind() {
                ErrorKind::AlreadyExists => IpcError::GameRunning(game.to_string()),
                _ => IpcError::Io {
                    path: path.clone(),
                    source,
                },
            })?;
        let dir = SocketDir { path };
        // The game's id, for `peg ctl` without `--game` (as in a domain).
        let id = dir.path.join("owner.game");
        std::fs::write(&id, game).map_err(|source| IpcError::Io { path: id, source })?;
        Ok(dir)
    }

    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Binds a listening socket `<name>.sock` in the folder (non-blocking).
    pub fn listen(&self, name: &str) -> Result<(UnixListener, PathBuf), IpcError> {
        let path = self.path.join(format!("{name}.sock"));
        let io = |source| IpcError::Io {
            path: path.clone(),
            source,
        };
        let l = UnixListener::bind(&path).map_err(io)?;
        l.set_nonblocking(true).map_err(io)?;
        Ok((l, path))
    }
}

impl Drop for SocketDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.path);
    }
}

/// Removes the socket folders under `base` whose supervisor process is
/// gone (a killed game); returns them.
pub fn clean_stale_socket_dirs(base: &Path) -> Vec<PathBuf> {
    let Ok(dir) = std::fs::read_dir(base) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    for e in dir.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix(DIR_STEM) else {
            continue;
        };
        let Some(pid) = rest
            .rsplit_once('-')
            .and_then(|(_, p)| p.parse::<libc::pid_t>().ok())
        else {
            continue;
        };
        // SAFETY: signal 0 only checks that the process exists.
        let gone = pid > 0
            && unsafe { libc::kill(pid, 0) } != 0
            && std::io::Error::last_os_error().raw_os_error() == Some(libc::ESRCH);
        if gone && std::fs::remove_dir_all(e.path()).is_ok() {
            out.push(e.path());
        }
    }
    out
}

/// Waits until `fd` is ready for `events` or `timeout` passes (true when ready).
fn poll_fd(fd: i32, events: libc::c_short, timeout: Duration) -> std::io::Result<bool> {
    let mut p = libc::pollfd {
        fd,
        events,
        revents: 0,
    };
    let ms = timeout.as_micros().div_ceil(1000).min(i32::MAX as u128) as i32;
    // SAFETY: one valid pollfd.
    let r = unsafe { libc::poll(&mut p, 1, ms) };
    if r < 0 {
        let e = std::io::Error::last_os_error();
        return if e.kind() == ErrorKind::Interrupted {
            Ok(false)
        } else {
            Err(e)
        };
    }
    Ok(r > 0)
}

/// Waits until one of `fds` is readable (or closed) or `timeout` passes;
/// with no `fds`, sleeps for `timeout`. A signal is a plain wake-up.
pub fn poll_readable(fds: &[RawFd], timeout: Duration) -> std::io::Result<()> {
    let mut ps: Vec<libc::pollfd> = fds
        .iter()
        .map(|&fd| libc::pollfd {
            fd,
            events: libc::POLLIN,
            revents: 0,
        })
        .collect();
    let ms = timeout.as_micros().div_ceil(1000).min(i32::MAX as u128) as i32;
    // SAFETY: `ps` holds `ps.len()` valid pollfds.
    let r = unsafe { libc::poll(ps.as_mut_ptr(), ps.len() as libc::nfds_t, ms) };
    if r < 0 {
        let e = std::io::Error::last_os_error();
        if e.kind() != ErrorKind::Interrupted {
            return Err(e);
        }
    }
    Ok(())
}

/// Accepts one connection on `listener` (non-blocking), waiting until
/// `deadline`; `give_up` is asked after every slice (e.g. the child that
/// should connect has exited). `None`: timed out or gave up.
pub fn accept(
    listener: &UnixListener,
    deadline: Instant,
    mut give_up: impl FnMut() -> bool,
) -> Result<Option<UnixStream>, FrameError> {
    loop {
        match listener.accept() {
            Ok((s, _)) => {
                s.set_nonblocking(true)?;
                return Ok(Some(s));
            }
            Err(e) if e.kind() == ErrorKind::WouldBlock => {}
            Err(e) if e.kind() == ErrorKind::Interrupted => {}
            Err(e) => return Err(e.into()),
        }
        if stop_requested() {
            return Err(FrameError::Stopped);
        }
        let now = Instant::now();
        if now >= deadline || give_up() {
            return Ok(None);
        }
        poll_fd(
            listener.as_raw_fd(),
            libc::POLLIN,
            (deadline - now).min(WAIT_SLICE),
        )?;
    }
}

/// One `send(2)` with `MSG_NOSIGNAL`: a peer that closed its end is an
/// `EPIPE` error, never a SIGPIPE (`peg` restores SIGPIPE's default
/// action, which would kill it; not every std release of our
/// rust-version sets the flag itself).
fn send_nosignal(stream: &UnixStream, bytes: &[u8]) -> std::io::Result<usize> {
    // SAFETY: `bytes` is valid for `bytes.len()` bytes; the descriptor is
    // the stream's own, open while it lives.
    let n = unsafe {
        libc::send(
            stream.as_raw_fd(),
            bytes.as_ptr().cast(),
            bytes.len(),
            libc::MSG_NOSIGNAL,
        )
    };
    if n < 0 {
        Err(std::io::Error::last_os_error())
    } else {
        Ok(n as usize)
    }
}

/// Connects to `path` and makes the stream non-blocking.
pub fn connect(path: &Path) -> std::io::Result<UnixStream> {
    let s = UnixStream::connect(path)?;
    s.set_nonblocking(true)?;
    Ok(s)
}

/// A framed, non-blocking Unix stream: frames in, frames out, each wait
/// bounded by a deadline.
#[derive(Debug)]
pub struct Framed {
    stream: UnixStream,
    /// Received bytes `buf[start..end]` not yet taken as frames.
    buf: Vec<u8>,
    start: usize,
    end: usize,
    /// Longest frame accepted.
    max: usize,
    /// The frame being written (reused).
    out: Vec<u8>,
}

const CHUNK: usize = 64 * 1024;

impl Framed {
    /// `stream` must be non-blocking ([`accept`], [`connect`]); frames
    /// longer than `max` bytes are refused.
    pub fn new(stream: UnixStream, max: usize) -> Framed {
        Framed {
            stream,
            buf: vec![0; CHUNK],
            start: 0,
            end: 0,
            max,
            out: Vec::with_capacity(256),
        }
    }

    /// The socket's descriptor, for [`poll_readable`].
    pub fn fd(&self) -> RawFd {
        self.stream.as_raw_fd()
    }

    /// Sends one frame whose body `body` appends to the buffer it is given.
    pub fn send_with(
        &mut self,
        deadline: Instant,
        body: impl FnOnce(&mut Vec<u8>),
    ) -> Result<(), FrameError> {
        let mut out = std::mem::take(&mut self.out);
        out.clear();
        out.extend_from_slice(&[0; 4]);
        body(&mut out);
        let len = out.len() - 4;
        let r = match u32::try_from(len) {
            Ok(n) if len <= self.max => {
                out[..4].copy_from_slice(&n.to_le_bytes());
                self.write_all(&out, deadline)
            }
            _ => Err(FrameError::TooLarge { len, max: self.max }),
        };
        self.out = out;
        r
    }

    /// Sends `bytes` as one frame without a length limit (the raw terrain).
    pub fn send_raw(&mut self, bytes: &[u8], deadline: Instant) -> Result<(), FrameError> {
        let n = u32::try_from(bytes.len()).map_err(|_| FrameError::TooLarge {
            len: bytes.len(),
            max: u32::MAX as usize,
        })?;
        self.write_all(&n.to_le_bytes(), deadline)?;
        self.write_all(bytes, deadline)
    }

    fn write_all(&mut self, mut bytes: &[u8], deadline: Instant) -> Result<(), FrameError> {
        while !bytes.is_empty() {
            match send_nosignal(&self.stream, bytes) {
                Ok(0) => return Err(FrameError::Closed),
                Ok(n) => bytes = &bytes[n..],
                Err(e) if e.kind() == ErrorKind::WouldBlock => {
                    if stop_requested() {
                        return Err(FrameError::Stopped);
                    }
                    let now = Instant::now();
                    if now >= deadline {
                        return Err(FrameError::WriteTimeout);
                    }
                    poll_fd(
                        self.stream.as_raw_fd(),
                        libc::POLLOUT,
                        (deadline - now).min(WAIT_SLICE),
                    )?;
                }
                Err(e) if e.kind() == ErrorKind::Interrupted => {}
                Err(e) if e.kind() == ErrorKind::BrokenPipe => return Err(FrameError::Closed),
                Err(e) => return Err(e.into()),
            }
        }
        Ok(())
    }

    /// The length of the next frame once its prefix is buffered.
    fn next_len(&self) -> Option<usize> {
        let b = self.buf.get(self.start..self.start + 4)?;
        (self.end - self.start >= 4).then(|| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize)
    }

    /// Reads what the socket has (one `read`); `Ok(false)` when nothing was there.
    fn fill(&mut self) -> Result<bool, FrameError> {
        if self.start == self.end {
            self.start = 0;
            self.end = 0;
        }
        let need = self.next_len().map_or(CHUNK, |n| n + 4);
        if self.buf.len() - self.start < need.max(CHUNK) {
            // Move the partial frame to the front, then grow if needed.
            self.buf.copy_within(self.start..self.end, 0);
            self.end -= self.start;
            self.start = 0;
            if self.buf.len() < need {
                self.buf.resize(need, 0);
            }
        }
        if self.end == self.buf.len() {
            self.buf.resize(self.buf.len() + CHUNK, 0);
        }
        match self.stream.read(&mut self.buf[self.end..]) {
            Ok(0) => Err(FrameError::Closed),
            Ok(n) => {
                self.end += n;
                Ok(true)
            }
            Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::Interrupted) => {
                Ok(false)
            }
            Err(e) => Err(e.into()),
        }
    }

    /// Waits for the socket to be readable: spinning until `spin_until`,
    /// then one blocking slice. `Ok(false)`: the deadline passed.
    fn wait_readable(&self, deadline: Instant, spin_until: Instant) -> Result<bool, FrameError> {
        if stop_requested() {
            return Err(FrameError::Stopped);
        }
        let now = Instant::now();
        if now >= deadline {
            return Ok(false);
        }
        if now < spin_until {
            std::thread::yield_now();
        } else {
            poll_fd(
                self.stream.as_raw_fd(),
                libc::POLLIN,
                (deadline - now).min(WAIT_SLICE),
            )?;
        }
        Ok(true)
    }

    /// The next frame's body, waiting until `deadline` (spinning for the
    /// first `spin`); `None` when the deadline passed first. A frame longer
    /// than the limit is an error (the stream cannot be trusted after it).
    pub fn recv(&mut self, deadline: Instant, spin: Duration) -> Result<Option<&[u8]>, FrameError> {
        let spin_until = Instant::now() + spin;
        loop {
            if let Some(len) = self.next_len() {
                if len > self.max {
                    return Err(FrameError::TooLarge { len, max: self.max });
                }
                if self.end - self.start >= 4 + len {
                    let at = self.start + 4;
                    self.start = at + len;
                    return Ok(Some(&self.buf[at..at + len]));
                }
            }
            if self.fill()? {
                continue;
            }
            if !self.wait_readable(deadline, spin_until)? {
                return Ok(None);
            }
        }
    }

    /// Reads the next frame, which must be exactly `dst.len()` bytes long,
    /// straight into `dst` (the raw terrain: no copy through the buffer
    /// beyond what was read ahead). `Ok(false)`: the deadline passed.
    pub fn recv_raw_into(&mut self, dst: &mut [u8], deadline: Instant) -> Result<bool, FrameError> {
        loop {
            if let Some(len) = self.next_len() {
                if len != dst.len() {
                    return Err(FrameError::TooLarge {
                        len,
                        max: dst.len(),
                    });
                }
                self.start += 4;
                break;
            }
            if self.fill()? {
                continue;
            }
            if !self.wait_readable(deadline, Instant::now())? {
                return Ok(false);
            }
        }
        let ahead = (self.end - self.start).min(dst.len());
        dst[..ahead].copy_from_slice(&self.buf[self.start..self.start + ahead]);
        self.start += ahead;
        let mut got = ahead;
        while got < dst.len() {
            match self.stream.read(&mut dst[got..]) {
                Ok(0) => return Err(FrameError::Closed),
                Ok(n) => got += n,
                Err(e) if matches!(e.kind(), ErrorKind::WouldBlock | ErrorKind::Interrupted) => {
                    if !self.wait_readable(deadline, Instant::now())? {
                        return Ok(false);
                    }
                }
                Err(e) => return Err(e.into()),
            }
        }
        Ok(true)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn pair(max: usize) -> (Framed, Framed) {
        let (a, b) = UnixStream::pair().unwrap();
        a.set_nonblocking(true).unwrap();
        b.set_nonblocking(true).unwrap();
        (Framed::new(a, max), Framed::new(b, max))
    }

    fn soon() -> Instant {
        Instant::now() + Duration::from_secs(5)
    }

    #[test]
    fn frames_round_trip_in_order() {
        let (mut a, mut b) = pair(1 << 20);
        for n in [0usize, 1, 3, 70_000, 5] {
            a.send_with(soon(), |o| o.extend(std::iter::repeat_n(n as u8, n)))
                .unwrap();
        }
        for n in [0usize, 1, 3, 70_000, 5] {
            let f = b.recv(soon(), Duration::ZERO).unwrap().unwrap();
            assert_eq!(f.len(), n);
            assert!(f.iter().all(|&x| x == n as u8));
        }
        let t = Instant::now();
        assert!(
            b.recv(Instant::now() + Duration::from_millis(20), Duration::ZERO)
                .unwrap()
                .is_none()
        );
        assert!(t.elapsed() >= Duration::from_millis(20));
    }

    #[test]
    fn raw_frames_go_straight_into_the_destination() {
        let (mut a, mut b) = pair(64);
        let big: Vec<u8> = (0..300_000u32).map(|i| i as u8).collect();
        a.send_with(soon(), |o| o.push(1)).unwrap();
        let writer = std::thread::spawn(move || {
            a.send_raw(&big, soon()).unwrap();
            a.send_with(soon(), |o| o.push(2)).unwrap();
            big
        });
        assert_eq!(b.recv(soon(), Duration::ZERO).unwrap().unwrap(), &[1]);
        let mut dst = vec![0u8; 300_000];
        assert!(b.recv_raw_into(&mut dst, soon()).unwrap());
        assert_eq!(b.recv(soon(), Duration::ZERO).unwrap().unwrap(), &[2]);
        assert_eq!(dst, writer.join().unwrap());
    }

    #[test]
    fn oversized_and_closed_are_errors() {
        let (mut a, mut b) = pair(8);
        assert!(matches!(
            a.send_with(soon(), |o| o.extend([0; 9])),
            Err(FrameError::TooLarge { len: 9, max: 8 })
        ));
        a.send_raw(&[0; 100], soon()).unwrap();
        assert!(matches!(
            b.recv(soon(), Duration::ZERO),
            Err(FrameError::TooLarge { len: 100, .. })
        ));
        let (mut a, mut b) = pair(8);
        a.send_with(soon(), |o| o.extend([1, 2])).unwrap();
        drop(a);
        assert_eq!(b.recv(soon(), Duration::ZERO).unwrap().unwrap(), &[1, 2]);
        assert!(matches!(
            b.recv(soon(), Duration::ZERO),
            Err(FrameError::Closed)
        ));
    }

    #[test]
    fn a_socket_folder_is_removed_on_drop() {
        let base = tempfile::tempdir().unwrap();
        let d = SocketDir::create("uds-test", base.path()).unwrap();
        let (l, path) = d.listen("evader").unwrap();
        let c = connect(&path).unwrap();
        let s = accept(&l, soon(), || false).unwrap().unwrap();
        drop((c, s, l));
        let p = d.path().to_path_buf();
        assert!(p.exists());
        assert_eq!(socket_dirs("uds-test", base.path()), vec![p.clone()]);
        drop(d);
        assert!(!p.exists());
        assert!(socket_dirs("uds-test", base.path()).is_empty());
        // A folder of a dead pid is stale; ours is not.
        std::fs::create_dir(base.path().join("peg-uds-0123456789abcdef-999999999")).unwrap();
        let _live = SocketDir::create("uds-test", base.path()).unwrap();
        assert!(
            !base
                .path()
                .join("peg-uds-0123456789abcdef-999999999")
                .exists()
        );
    }
}
