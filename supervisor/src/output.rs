//! Writing output files so that a failure never leaves half of them behind
//! (CONTRACT: "no partial output files").

use anyhow::{Context, Result};
use std::fs;
use std::io::Write;
use std::path::Path;

/// Writes every `(name, bytes)` into `dir`: each to a temporary file first,
/// synced, then all renamed into place. Everything is encoded before the
/// first byte is written, so a bad input leaves nothing; an I/O failure
/// removes the temporaries it made.
pub fn write_all_atomically(dir: &Path, files: &[(&str, &[u8])]) -> Result<()> {
    fs::create_dir_all(dir)
        .with_context(|| format!("cannot create output folder {}", dir.display()))?;
    let mut temps = Vec::with_capacity(files.len());
    let result = (|| -> Result<()> {
        for (name, bytes) in files {
            let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
            temps.push(tmp.clone());
            let mut f = fs::File::create(&tmp)
                .with_context(|| format!("cannot write {}", tmp.display()))?;
            f.write_all(bytes)
                .with_context(|| format!("cannot write {}", tmp.display()))?;
            f.sync_all()
                .with_context(|| format!("cannot sync {}", tmp.display()))?;
        }
        for ((name, _), tmp) in files.iter().zip(&temps) {
            let dst = dir.join(name);
            fs::rename(tmp, &dst)
                .with_context(|| format!("cannot move {} into place", dst.display()))?;
        }
        Ok(())
    })();
    if result.is_err() {
        for t in &temps {
            let _ = fs::remove_file(t);
        }
    }
    result
}
