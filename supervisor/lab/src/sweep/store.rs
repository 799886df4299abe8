//! The results file: the rows it already holds (resumption), rows as CSV
//! text, and appending whole rows under a lock.

use super::SweepError;
use std::collections::HashSet;
use std::io::Write as _;
use std::os::fd::AsRawFd as _;
use std::path::Path;

/// The rows already in a results file.
#[derive(Debug, Default)]
pub struct Existing {
    /// The rows, header excluded.
    pub rows: Vec<csv::StringRecord>,
    pub keys: HashSet<String>,
    /// The file exists and has a header.
    pub has_header: bool,
    /// Bytes of whole lines; a torn last line (a killed run) is past it.
    pub valid_len: u64,
    /// A torn last line was found (it is dropped).
    pub torn: bool,
}

/// Reads the results file at `path` (absent: nothing yet). Its header must
/// be `header`; a last line without its newline is torn (the run writing it
/// was killed) and left out.
pub fn read_csv(path: &Path, header: &[String]) -> Result<Existing, SweepError> {
    let file = path.display().to_string();
    let bytes = match std::fs::read(path) {
        Ok(b) => b,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Existing::default()),
        Err(source) => return Err(SweepError::Io { file, source }),
    };
    let valid = bytes.iter().rposition(|b| *b == b'\n').map_or(0, |i| i + 1);
    let mut ex = Existing {
        valid_len: valid as u64,
        torn: valid < bytes.len(),
        ..Existing::default()
    };
    if valid == 0 {
        return Ok(ex);
    }
    let mut rd = csv::ReaderBuilder::new()
        .has_headers(true)
        .from_reader(&bytes[..valid]);
    let found = rd
        .headers()
        .map_err(|e| SweepError::Csv {
            file: file.clone(),
            line: 1,
            message: e.to_string(),
        })?
        .clone();
    if found.iter().ne(header.iter().map(String::as_str)) {
        let diff = header
            .iter()
            .map(String::as_str)
            .zip(found.iter())
            .position(|(a, b)| a != b)
            .unwrap_or(header.len().min(found.len()));
        let name = |h: Option<&str>| h.map_or("nothing".to_string(), |c| format!("`{c}`"));
        return Err(SweepError::Foreign {
            file,
            message: format!(
                "its columns are not this sweep's (the results of another sweep?): column {} is {} there and {} here; write to another file",
                diff + 1,
                name(found.get(diff)),
                name(header.get(diff).map(String::as_str)),
            ),
        });
    }
    ex.has_header = true;
    for rec in rd.records() {
        let rec = rec.map_err(|e| SweepError::Csv {
            file: file.clone(),
            line: e.position().map_or(0, |p| p.line()),
            message: e.to_string(),
        })?;
        let key = rec.get(0).unwrap_or_default().to_string();
        if key.is_empty() {
            return Err(SweepError::Csv {
                file: file.clone(),
                line: rec.position().map_or(0, |p| p.line()),
                message: "a row without a key".into(),
            });
        }
        ex.keys.insert(key);
        ex.rows.push(rec);
    }
    Ok(ex)
}

/// CSV text of `rows`, each ending in `\n`.
pub fn encode_rows(rows: &[Vec<String>]) -> Vec<u8> {
    let mut w = csv::WriterBuilder::new()
        .terminator(csv::Terminator::Any(b'\n'))
        .from_writer(Vec::new());
    for r in rows {
        // Writing to memory cannot fail.
        let _ = w.write_record(r);
    }
    w.into_inner().unwrap_or_default()
}

/// One writer per results file: a second `peg sweep` on the same file
/// would append the same games again (and could cut the first one's last
/// line as torn), and a merge would replace the file under it. An advisory
/// lock, taken before anything is cut or written; released when the file
/// is closed.
fn lock(file: &std::fs::File, name: &str) -> Result<(), SweepError> {
    // By hand (libc::flock) rather than `File::try_lock`, which needs a
    // newer Rust than the workspace's rust-version.
    // SAFETY: flock on a descriptor the caller owns.
    if unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) } != 0 {
        let e = std::io::Error::last_os_error();
        return Err(if e.raw_os_error() == Some(libc::EWOULDBLOCK) {
            SweepError::Busy {
                file: name.to_string(),
            }
        } else {
            SweepError::Io {
                file: name.to_string(),
                source: e,
            }
        });
    }
    Ok(())
}

/// Holds the results file's lock while it is replaced as a whole (`peg
/// sweep --merge`); `None` when there is no file yet.
pub fn lock_results_file(path: &Path) -> Result<Option<std::fs::File>, SweepError> {
    let name = path.display().to_string();
    match std::fs::File::open(path) {
        Ok(file) => lock(&file, &name).map(|()| Some(file)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        Err(source) => Err(SweepError::Io { file: name, source }),
    }
}

/// The results file, open for appending whole rows.
#[derive(Debug)]
pub struct CsvOut {
    file: std::fs::File,
    name: String,
}

impl CsvOut {
    /// Opens (or creates) the results file: drops a torn last line, writes
    /// the header to a new or header-less file.
    pub fn open(path: &Path, header: &[String], ex: &Existing) -> Result<CsvOut, SweepError> {
        let name = path.display().to_string();
        let io = |source| SweepError::Io {
            file: name.clone(),
            source,
        };
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir).map_err(io)?;
        }
        let file = std::fs::OpenOptions::new()
            .create(true)
            .append(true)
            .open(path)
            .map_err(io)?;
        lock(&file, &name)?;
        let keep = if ex.has_header { ex.valid_len } else { 0 };
        if file.metadata().map_err(io)?.len() != keep {
            file.set_len(keep).map_err(io)?;
        }
        let mut out = CsvOut { file, name };
        if !ex.has_header {
            out.append(&[header.to_vec()])?;
        }
        Ok(out)
    }

    /// Appends `rows` in one write and flushes, so a killed run leaves at
    /// most one torn line.
    pub fn append(&mut self, rows: &[Vec<String>]) -> Result<(), SweepError> {
        let bytes = encode_rows(rows);
        self.file
            .write_all(&bytes)
            .and_then(|()| self.file.flush())
            .map_err(|source| SweepError::Io {
                file: self.name.clone(),
                source,
            })
    }

    /// Syncs the file to disk (at the end of a sweep).
    pub fn sync(&self) -> Result<(), SweepError> {
        self.file.sync_all().map_err(|source| SweepError::Io {
            file: self.name.clone(),
            source,
        })
    }
}
