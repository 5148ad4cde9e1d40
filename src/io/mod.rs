//! File output: every file is written atomically (a temporary file in the same directory,
//! flushed, then renamed over the target). The only part of the library that writes files.

use crate::report::OutputError;
use std::path::{Path, PathBuf};

/// Write `contents` to `path` atomically: a temporary file in the same directory, flushed, then
/// renamed over the target. Creates the directory if needed.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), OutputError> {
    use std::io::Write;
    let err = |e: std::io::Error| OutputError::Io {
        path: path.display().to_string(),
        source: e,
    };
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty());
    if let Some(d) = dir {
        std::fs::create_dir_all(d).map_err(err)?;
    }
    let file_name = path
        .file_name()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = path.with_file_name(format!(".{file_name}.tmp{}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp).map_err(err)?;
        f.write_all(contents).map_err(err)?;
        f.sync_all().map_err(err)?;
    }
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(e)
    })
}

/// Make sure `dir` is a directory the process can write into (created if needed), before any
/// work is done: a probe file is created and removed.
pub fn writable_dir(dir: &Path) -> Result<(), std::io::Error> {
    if dir.exists() && !dir.is_dir() {
        return Err(std::io::Error::other(
            "a file of that name exists (not a directory)",
        ));
    }
    std::fs::create_dir_all(dir)?;
    let probe = dir.join(format!(".gearopt-probe{}", std::process::id()));
    std::fs::File::create(&probe)?;
    std::fs::remove_file(&probe)?;
    remove_stale_temporaries(dir);
    Ok(())
}

/// Remove the temporary files (`.NAME.tmpPID`, see [`write_atomic`]) that a killed run left in
/// `dir`: those of a process that no longer runs, or, where that cannot be told (no /proc),
/// older than a day. Best effort: a file that cannot be removed stays.
fn remove_stale_temporaries(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let proc_fs = Path::new("/proc/self").exists();
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(pid) = temporary_pid(&name) else {
            continue;
        };
        let stale = if proc_fs {
            pid != std::process::id() && !Path::new(&format!("/proc/{pid}")).exists()
        } else {
            e.metadata()
                .and_then(|m| m.modified())
                .ok()
                .and_then(|t| t.elapsed().ok())
                .is_some_and(|age| age.as_secs() > 86_400)
        };
        if stale {
            let _ = std::fs::remove_file(e.path());
        }
    }
}

/// The process id in a temporary file name `.NAME.tmpPID`.
fn temporary_pid(name: &str) -> Option<u32> {
    let rest = name.strip_prefix('.')?;
    let (_, pid) = rest.rsplit_once(".tmp")?;
    pid.parse().ok()
}

/// An append-only text file: every line is written by one `write` call and synced, so that a
/// process killed at any moment leaves whole lines plus at most one unterminated last line,
/// which the next [`LineLog::open`] removes.
pub struct LineLog {
    path: PathBuf,
    file: std::sync::Mutex<std::fs::File>,
}

impl LineLog {
    /// Write `contents` (whole lines) atomically to `path` and open it for appending.
    pub fn create(path: &Path, contents: &str) -> Result<LineLog, OutputError> {
        write_atomic(path, contents.as_bytes())?;
        let file = std::fs::OpenOptions::new()
            .append(true)
            .open(path)
            .map_err(|e| io_error(path, e))?;
        Ok(LineLog {
            path: path.to_path_buf(),
            file: std::sync::Mutex::new(file),
        })
    }

    /// Append one line (a trailing newline is added).
    pub fn append(&self, line: &str) -> Result<(), OutputError> {
        use std::io::Write;
        let mut buf = String::with_capacity(line.len() + 1);
        buf.push_str(line);
        buf.push('\n');
        let mut f = self.file.lock().map_err(|_| OutputError::Io {
            path: self.path.display().to_string(),
            source: std::io::Error::other("the log's lock is poisoned"),
        })?;
        f.write_all(buf.as_bytes())
            .and_then(|_| f.sync_data())
            .map_err(|e| io_error(&self.path, e))
    }
}

/// The whole lines of a text file (an unterminated last line, from a killed writer, left out);
/// an absent file has none.
pub fn read_lines(path: &Path) -> Result<Vec<String>, OutputError> {
    match std::fs::read_to_string(path) {
        Ok(text) => {
            let whole = match text.rfind('\n') {
                Some(i) => &text[..=i],
                None => "",
            };
            Ok(whole.lines().map(str::to_string).collect())
        }
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(io_error(path, e)),
    }
}

fn io_error(path: &Path, e: std::io::Error) -> OutputError {
    OutputError::Io {
        path: path.display().to_string(),
        source: e,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stale_temporaries_are_removed_and_live_ones_kept() {
        let d = std::env::temp_dir().join(format!("gearopt-io-stale-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        // pid 4194304 is above Linux's pid_max limit: never a running process.
        let dead = d.join(".map.csv.tmp4194304");
        let mine = d.join(format!(".map.csv.tmp{}", std::process::id()));
        let other = d.join("map.csv");
        for f in [&dead, &mine, &other] {
            std::fs::write(f, "x").unwrap();
        }
        writable_dir(&d).unwrap();
        assert_eq!(dead.exists(), !Path::new("/proc/self").exists());
        assert!(mine.exists() && other.exists());
        assert_eq!(temporary_pid(".summary.json.tmp123"), Some(123));
        assert_eq!(temporary_pid("summary.json"), None);
        let _ = std::fs::remove_dir_all(&d);
    }
}
