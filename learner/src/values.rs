//! Value files: a learner's table and average reward between runs of the
//! same scenario (`SPEC §7`: runs 1, 2, 3 each start from the previous
//! run's values).
//!
//! # Format (version 1), all numbers little-endian
//!
//! | bytes | field |
//! |---|---|
//! | 8 | magic `PEGVALS\0` |
//! | 4 | format version, `u32` = 1 |
//! | 4 | state count, `u32`: 301 (thesis coding) or 256 (`radii` coding) |
//! | 4 | action count, `u32` = 8 |
//! | 8 | α, `f64` |
//! | 8 | β, `f64` |
//! | 4 + n | scenario identity: length `n` (`u32`, at most 4096), UTF-8 bytes |
//! | 4 + m | role: length `m` (`u32`, at most 4096), UTF-8 bytes |
//! | 8 | ρ, `f64` |
//! | states × 8 × 8 | `R(s, a)`, `f64`, state-major (`R(0,0), R(0,1), ..`) |
//! | 32 | SHA-256 of every byte before it |
//!
//! The file holds nothing but the game's own numbers (no time, host or
//! path), so equal learners write byte-identical files.
//!
//! [`save`] writes a temporary file in the target's folder, syncs it,
//! renames it over the target and syncs the folder, so a crash leaves the
//! old file or the new one, never a torn one. [`load`] only reads: a
//! damaged, truncated, foreign or mismatched file is an error naming the
//! file and what is wrong, and the file is left as it is.

use crate::learner::Rates;
use crate::{ACTIONS, Coding, Learner, STATES};
use sha2::{Digest, Sha256};
use std::fs;
use std::io::{self, Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// First bytes of every value file.
pub const MAGIC: [u8; 8] = *b"PEGVALS\0";
/// The format version this crate reads and writes.
pub const VERSION: u32 = 1;
/// Longest scenario identity or role, in bytes.
pub const MAX_NAME: usize = 4096;
/// File extension of value files.
pub const EXTENSION: &str = "values";

const HEADER: usize = 36; // magic, version, shape, alpha, beta
const DIGEST: usize = 32;
/// Length of a file with names of `n` and `m` bytes and a table of
/// `states` rows (after the names: ρ, the table, the digest).
const fn file_len(n: usize, m: usize, states: usize) -> usize {
    HEADER + 4 + n + 4 + m + 8 + states * ACTIONS * 8 + DIGEST
}

/// Longest possible value file (the thesis coding has the most states).
pub const MAX_FILE_LEN: usize = file_len(MAX_NAME, MAX_NAME, STATES);

/// The file for `role` in a `--values DIR` folder: `DIR/ROLE.values`.
pub fn values_path(dir: &Path, role: &str) -> PathBuf {
    dir.join(format!("{role}.{EXTENSION}"))
}

/// What went wrong with a value file. Every message names the file.
#[derive(Debug, thiserror::Error)]
pub enum ValueFileError {
    #[error("{}: cannot read value file: {source}", path.display())]
    Read { path: PathBuf, source: io::Error },
    #[error("{}: cannot write value file: {source}", path.display())]
    Write { path: PathBuf, source: io::Error },
    #[error("{}: cannot save value file: {source}", path.display())]
    Unsavable { path: PathBuf, source: NameTooLong },
    #[error("{}: not a peg value file (bad magic)", path.display())]
    NotValueFile { path: PathBuf },
    #[error(
        "{}: unsupported value file version {found} (expected {VERSION})",
        path.display()
    )]
    UnsupportedVersion { path: PathBuf, found: u32 },
    #[error(
        "{}: value file has the wrong shape: {states} states x {actions} actions, \
         expected 301 (thesis coding) or 256 (radii coding) x {ACTIONS}",
        path.display()
    )]
    WrongShape {
        path: PathBuf,
        states: u32,
        actions: u32,
    },
    #[error(
        "{}: truncated value file ({len} bytes, expected {}{expected})",
        path.display(),
        if *at_least { "at least " } else { "" }
    )]
    Truncated {
        path: PathBuf,
        len: u64,
        expected: u64,
        /// The expected length is a lower bound (the names' lengths lie
        /// past the end).
        at_least: bool,
    },
    #[error("{}: damaged value file (checksum mismatch)", path.display())]
    ChecksumMismatch { path: PathBuf },
    #[error("{}: damaged value file ({reason})", path.display())]
    Damaged { path: PathBuf, reason: String },
    #[error(
        "{}: value file is from another scenario (file: `{found}`, expected: `{expected}`)",
        path.display()
    )]
    OtherScenario {
        path: PathBuf,
        found: String,
        expected: String,
    },
    #[error(
        "{}: value file is for role `{found}`, expected `{expected}`",
        path.display()
    )]
    OtherRole {
        path: PathBuf,
        found: String,
        expected: String,
    },
    #[error(
        "{}: value file was learned with alpha = {file_alpha}, beta = {file_beta}, \
         but this game uses alpha = {alpha}, beta = {beta}",
        path.display()
    )]
    RatesDiffer {
        path: PathBuf,
        file_alpha: f64,
        file_beta: f64,
        alpha: f64,
        beta: f64,
    },
    #[error("{}: value file holds a non-finite {what}", path.display())]
    NonFinite { path: PathBuf, what: String },
    #[error(
        "{}: value file was learned with the `{}` state coding ({} states), \
         but this game uses `learning.state = \"{}\"` ({} states)",
        path.display(),
        file.name(),
        file.states(),
        expected.name(),
        expected.states()
    )]
    OtherCoding {
        path: PathBuf,
        file: Coding,
        expected: Coding,
    },
}

impl ValueFileError {
    /// The file the error is about.
    pub fn path(&self) -> &Path {
        match self {
            ValueFileError::Read { path, .. }
            | ValueFileError::Write { path, .. }
            | ValueFileError::Unsavable { path, .. }
            | ValueFileError::NotValueFile { path }
            | ValueFileError::UnsupportedVersion { path, .. }
            | ValueFileError::WrongShape { path, .. }
            | ValueFileError::Truncated { path, .. }
            | ValueFileError::ChecksumMismatch { path }
            | ValueFileError::Damaged { path, .. }
            | ValueFileError::OtherScenario { path, .. }
            | ValueFileError::OtherRole { path, .. }
            | ValueFileError::RatesDiffer { path, .. }
            | ValueFileError::NonFinite { path, .. }
            | ValueFileError::OtherCoding { path, .. } => path,
        }
    }
}

/// A scenario identity or role longer than [`MAX_NAME`] bytes.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("the {what} is {len} bytes long, at most {MAX_NAME} allowed")]
pub struct NameTooLong {
    pub what: &'static str,
    pub len: usize,
}

/// A value file's contents, before they are checked against a game.
#[derive(Debug, Clone, PartialEq)]
pub struct ValueFile {
    /// The scenario identity the learner was trained on.
    pub identity: String,
    /// The role the learner belongs to.
    pub role: String,
    /// The learner, with the rates it was trained with.
    pub learner: Learner,
}

/// The bytes of a value file for `learner` (the format above).
pub fn encode(learner: &Learner, identity: &str, role: &str) -> Result<Vec<u8>, NameTooLong> {
    for (what, name) in [("scenario identity", identity), ("role", role)] {
        if name.len() > MAX_NAME {
            return Err(NameTooLong {
                what,
                len: name.len(),
            });
        }
    }
    let states = learner.values().len();
    let mut b = Vec::with_capacity(file_len(identity.len(), role.len(), states));
    b.extend_from_slice(&MAGIC);
    b.extend_from_slice(&VERSION.to_le_bytes());
    b.extend_from_slice(&(states as u32).to_le_bytes());
    b.extend_from_slice(&(ACTIONS as u32).to_le_bytes());
    b.extend_from_slice(&learner.rates().alpha().to_le_bytes());
    b.extend_from_slice(&learner.rates().beta().to_le_bytes());
    for name in [identity, role] {
        b.extend_from_slice(&(name.len() as u32).to_le_bytes());
        b.extend_from_slice(name.as_bytes());
    }
    b.extend_from_slice(&learner.rho().to_le_bytes());
    for row in learner.values() {
        for v in row {
            b.extend_from_slice(&v.to_le_bytes());
        }
    }
    let digest = Sha256::digest(&b);
    b.extend_from_slice(&digest);
    debug_assert_eq!(b.len(), file_len(identity.len(), role.len(), states));
    Ok(b)
}

/// Reads the fields of a value file from `bytes`; `path` only names the
/// file in errors. Checks, in order: magic, version, shape, length,
/// checksum, then the contents (names, rates, finite numbers). Never
/// panics, whatever the bytes.
pub fn decode(bytes: &[u8], path: &Path) -> Result<ValueFile, ValueFileError> {
    let path_buf = || path.to_path_buf();
    let len = bytes.len();
    let truncated = |expected: usize, at_least: bool| ValueFileError::Truncated {
        path: path_buf(),
        len: len as u64,
        expected: expected as u64,
        at_least,
    };
    let states = check_header(bytes, path, &truncated)?;

    // Names: lengths, then the full length they imply.
    let mut at = HEADER;
    let mut name_lens = [0usize; 2];
    for (i, what) in ["scenario identity", "role"].into_iter().enumerate() {
        let Some(n) = u32_at(bytes, at) else {
            return Err(truncated(file_len(name_lens[0], 0, states), true));
        };
        let n = n as usize;
        if n > MAX_NAME {
            return Err(ValueFileError::Damaged {
                path: path_buf(),
                reason: format!("{what} length {n} exceeds {MAX_NAME}"),
            });
        }
        name_lens[i] = n;
        at += 4 + n;
    }
    let expected = file_len(name_lens[0], name_lens[1], states);
    if len < expected {
        return Err(truncated(expected, false));
    }
    if len > expected {
        return Err(ValueFileError::Damaged {
            path: path_buf(),
            reason: format!("{} bytes after the end", len - expected),
        });
    }
    let (content, digest) = bytes.split_at(len - DIGEST);
    if Sha256::digest(content).as_slice() != digest {
        return Err(ValueFileError::ChecksumMismatch { path: path_buf() });
    }

    // Contents: the checksum holds, so every offset below is in range.
    let alpha = f64_at(bytes, 20);
    let beta = f64_at(bytes, 28);
    let rates = Rates::new(alpha, beta).map_err(|e| ValueFileError::Damaged {
        path: path_buf(),
        reason: e.to_string(),
    })?;
    let mut at = HEADER;
    let mut names = Vec::with_capacity(2);
    for (what, n) in ["scenario identity", "role"].into_iter().zip(name_lens) {
        let raw = &bytes[at + 4..at + 4 + n];
        let name = std::str::from_utf8(raw).map_err(|_| ValueFileError::Damaged {
            path: path_buf(),
            reason: format!("{what} is not UTF-8"),
        })?;
        names.push(name.to_owned());
        at += 4 + n;
    }
    let rho = f64_at(bytes, at);
    at += 8;
    let mut values = vec![[0.0; ACTIONS]; states];
    for row in &mut values {
        for v in row.iter_mut() {
            *v = f64_at(bytes, at);
            at += 8;
        }
    }
    let learner = Learner::from_parts(rates, values, rho).map_err(|e| {
        use crate::learner::PartsError;
        let what = match e {
            PartsError::NonFiniteValue { state, action } => {
                format!("value R({state}, {action})")
            }
            PartsError::NonFiniteRho => "average reward rho".to_owned(),
            PartsError::WrongLength(_) => unreachable!("the header names a coding's rows"),
        };
        ValueFileError::NonFinite {
            path: path_buf(),
            what,
        }
    })?;
    let role = names.pop().unwrap_or_default();
    let identity = names.pop().unwrap_or_default();
    Ok(ValueFile {
        identity,
        role,
        learner,
    })
}

/// Magic, version and shape, on the first bytes of a file; the number of
/// states (of a known coding).
fn check_header(
    bytes: &[u8],
    path: &Path,
    truncated: &dyn Fn(usize, bool) -> ValueFileError,
) -> Result<usize, ValueFileError> {
    let min = file_len(0, 0, crate::RADII_STATES);
    if bytes.len() < MAGIC.len() {
        return if MAGIC.starts_with(bytes) {
            Err(truncated(min, true))
        } else {
            Err(ValueFileError::NotValueFile {
                path: path.to_path_buf(),
            })
        };
    }
    if bytes[..MAGIC.len()] != MAGIC {
        return Err(ValueFileError::NotValueFile {
            path: path.to_path_buf(),
        });
    }
    let Some(version) = u32_at(bytes, 8) else {
        return Err(truncated(min, true));
    };
    if version != VERSION {
        return Err(ValueFileError::UnsupportedVersion {
            path: path.to_path_buf(),
            found: version,
        });
    }
    let (Some(states), Some(actions)) = (u32_at(bytes, 12), u32_at(bytes, 16)) else {
        return Err(truncated(min, true));
    };
    if Coding::of_states(states as usize).is_none() || actions as usize != ACTIONS {
        return Err(ValueFileError::WrongShape {
            path: path.to_path_buf(),
            states,
            actions,
        });
    }
    if bytes.len() < HEADER {
        return Err(truncated(min, true));
    }
    Ok(states as usize)
}

fn u32_at(bytes: &[u8], at: usize) -> Option<u32> {
    let b = bytes.get(at..at.checked_add(4)?)?;
    Some(u32::from_le_bytes(b.try_into().ok()?))
}

/// Only called on offsets the length check has proven in range.
fn f64_at(bytes: &[u8], at: usize) -> f64 {
    let mut b = [0u8; 8];
    b.copy_from_slice(&bytes[at..at + 8]);
    f64::from_le_bytes(b)
}

/// Reads a value file without checking it against a game. Never writes.
pub fn read(path: &Path) -> Result<ValueFile, ValueFileError> {
    let read_err = |source| ValueFileError::Read {
        path: path.to_path_buf(),
        source,
    };
    let file = fs::File::open(path).map_err(read_err)?;
    let file_len = file.metadata().map_err(read_err)?.len();
    let mut bytes = Vec::new();
    file.take(MAX_FILE_LEN as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(read_err)?;
    if bytes.len() > MAX_FILE_LEN {
        // Too long for any value file: say what the header says, or that.
        let truncated = |_: usize, _: bool| ValueFileError::NotValueFile {
            path: path.to_path_buf(),
        };
        check_header(&bytes, path, &truncated)?;
        return Err(ValueFileError::Damaged {
            path: path.to_path_buf(),
            reason: format!(
                "{} bytes, longer than any value file ({MAX_FILE_LEN} at most)",
                file_len.max(bytes.len() as u64)
            ),
        });
    }
    decode(&bytes, path)
}

/// Loads the learner saved for `role` of the scenario `identity`, trained
/// with `rates` in the state coding `coding` (`SPEC §7`). Every mismatch
/// is an error: another scenario, another role, other rates (a silent
/// change of α or β would make the game differ from the one the saved
/// values imply), another coding. Never writes.
pub fn load(
    path: &Path,
    identity: &str,
    role: &str,
    rates: Rates,
    coding: Coding,
) -> Result<Learner, ValueFileError> {
    let file = read(path)?;
    check(file, path, identity, role, rates, coding)
}

/// [`load`]'s checks of a decoded file against a game.
pub fn check(
    file: ValueFile,
    path: &Path,
    identity: &str,
    role: &str,
    rates: Rates,
    coding: Coding,
) -> Result<Learner, ValueFileError> {
    if file.identity != identity {
        return Err(ValueFileError::OtherScenario {
            path: path.to_path_buf(),
            found: file.identity,
            expected: identity.to_owned(),
        });
    }
    if file.role != role {
        return Err(ValueFileError::OtherRole {
            path: path.to_path_buf(),
            found: file.role,
            expected: role.to_owned(),
        });
    }
    let fr = file.learner.rates();
    if fr.alpha().to_bits() != rates.alpha().to_bits()
        || fr.beta().to_bits() != rates.beta().to_bits()
    {
        return Err(ValueFileError::RatesDiffer {
            path: path.to_path_buf(),
            file_alpha: fr.alpha(),
            file_beta: fr.beta(),
            alpha: rates.alpha(),
            beta: rates.beta(),
        });
    }
    if file.learner.coding() != coding {
        return Err(ValueFileError::OtherCoding {
            path: path.to_path_buf(),
            file: file.learner.coding(),
            expected: coding,
        });
    }
    Ok(file.learner)
}

/// Saves `learner` atomically: the bytes go to a temporary file in the
/// target's folder (created if missing), which is synced, renamed over
/// `path`, and the folder synced. On error the temporary file is removed
/// and `path` is untouched (or already holds the complete new file).
pub fn save(
    path: &Path,
    learner: &Learner,
    identity: &str,
    role: &str,
) -> Result<(), ValueFileError> {
    let bytes = encode(learner, identity, role).map_err(|source| ValueFileError::Unsavable {
        path: path.to_path_buf(),
        source,
    })?;
    write_atomically(path, &bytes).map_err(|source| ValueFileError::Write {
        path: path.to_path_buf(),
        source,
    })
}

fn write_atomically(path: &Path, bytes: &[u8]) -> io::Result<()> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let name = path
        .file_name()
        .ok_or_else(|| io::Error::new(io::ErrorKind::InvalidInput, "no file name"))?;
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    fs::create_dir_all(dir)?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}-{}",
        name.to_string_lossy(),
        std::process::id(),
        COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        let mut f = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        drop(f);
        fs::rename(&tmp, path)?;
        sync_dir(dir)
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result
}

#[cfg(unix)]
fn sync_dir(dir: &Path) -> io::Result<()> {
    fs::File::open(dir)?.sync_all()
}

#[cfg(not(unix))]
fn sync_dir(_dir: &Path) -> io::Result<()> {
    // Folders cannot be opened for syncing here; the rename is the commit.
    Ok(())
}

/// Where a game's learner came from ([`init_or_load`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Origin {
    /// Read from the value file.
    Loaded,
    /// No value file yet: new random values.
    New,
    /// `--fresh`: new random values on purpose; any existing file is
    /// neither read nor checked, and the next [`save`] replaces it.
    Fresh,
}

/// The learner a game starts from (`SPEC §7`): with `fresh`, or when
/// `path` does not exist, a new one of `coding` from `draw`
/// ([`Learner::new_random_coded`]); otherwise the checked contents of
/// `path` ([`load`]). An unreadable or mismatched file is an error, never
/// replaced. Never writes.
pub fn init_or_load(
    path: &Path,
    identity: &str,
    role: &str,
    rates: Rates,
    coding: Coding,
    fresh: bool,
    draw: impl FnMut() -> f64,
) -> Result<(Learner, Origin), ValueFileError> {
    let new = |draw| Learner::new_random_coded(coding, rates, draw);
    if fresh {
        return Ok((new(draw), Origin::Fresh));
    }
    match fs::symlink_metadata(path) {
        Err(e) if e.kind() == io::ErrorKind::NotFound => Ok((new(draw), Origin::New)),
        _ => load(path, identity, role, rates, coding).map(|l| (l, Origin::Loaded)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_lengths() {
        assert_eq!(file_len(0, 0, STATES), 36 + 8 + 8 + 2408 * 8 + 32);
        let l = Learner::new_random(Rates::THESIS, || 0.5);
        let b = encode(&l, "abc", "evader").unwrap();
        assert_eq!(b.len(), file_len(3, 6, STATES));
        assert_eq!(&b[..8], b"PEGVALS\0");
        assert_eq!(u32_at(&b, 8), Some(1));
        assert_eq!(u32_at(&b, 12), Some(301));
        assert_eq!(u32_at(&b, 16), Some(8));
        assert_eq!(f64_at(&b, 20), 0.3);
        assert_eq!(f64_at(&b, 28), 0.01);
        assert_eq!(u32_at(&b, 36), Some(3));
        assert_eq!(&b[40..43], b"abc");
        assert_eq!(u32_at(&b, 43), Some(6));
        assert_eq!(&b[47..53], b"evader");
        assert_eq!(f64_at(&b, 53), 0.05);
    }

    #[test]
    fn values_path_names_the_role() {
        assert_eq!(
            values_path(Path::new("runs/v"), "pursuer"),
            PathBuf::from("runs/v/pursuer.values")
        );
    }
}
