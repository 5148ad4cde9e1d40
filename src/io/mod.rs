//! File output: every file is written atomically (a temporary file in the same directory,
//! flushed, then renamed over the target); a file alone is synced to disk first, the files of
//! an [`OutputSet`] are vouched for by their synced manifest instead. The only part of the
//! library that writes files.

use crate::report::OutputError;
use std::path::{Path, PathBuf};

/// Write `contents` to `path` atomically: a temporary file in the same directory, flushed and
/// synced to disk, then renamed over the target. Creates the directory if needed.
pub fn write_atomic(path: &Path, contents: &[u8]) -> Result<(), OutputError> {
    replace_file(path, contents, Durability::Synced)
}

/// Whether a file is synced to disk before it replaces its target.
#[derive(Clone, Copy)]
enum Durability {
    /// On disk when the write returns (a file alone, a manifest).
    Synced,
    /// Left to the operating system: for the files of an [`OutputSet`], whose synced manifest
    /// records their sizes and hashes, so that a file a power failure lost or cut short fails
    /// [`read_manifest`] instead of passing it.
    Unsynced,
}

/// [`write_atomic`] with the given durability.
fn replace_file(path: &Path, contents: &[u8], durability: Durability) -> Result<(), OutputError> {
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
    let written = std::fs::File::create(&tmp)
        .and_then(|mut f| {
            f.write_all(contents)?;
            match durability {
                Durability::Synced => f.sync_all(),
                Durability::Unsynced => Ok(()),
            }
        })
        .and_then(|()| std::fs::rename(&tmp, path));
    written.map_err(|e| {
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

/// The files of one command's run, made visible together (docs/model.md §13.2): the command's
/// manifest `NAME.manifest.json` is removed before the first file is written and written last,
/// listing every file with its size and XXH3 hash. A reader (or a rerun) trusts the files of a
/// command only when [`read_manifest`] accepts its manifest; a run killed midway leaves none.
/// Only the manifest is synced to disk: the files are checked against it, so one that a power
/// failure lost or cut short fails the check.
pub struct OutputSet {
    dir: PathBuf,
    command: String,
    files: Vec<ManifestFile>,
}

/// One file of a [`Manifest`].
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ManifestFile {
    pub name: String,
    pub bytes: u64,
    /// XXH3 64-bit hash of the contents, 16 hexadecimal digits (those `xxhsum -H3` prints
    /// after `XXH3_`).
    pub xxh3: String,
}

/// The manifest of one command's run in an output folder.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Manifest {
    pub command: String,
    pub gearopt: String,
    pub files: Vec<ManifestFile>,
}

impl OutputSet {
    /// Start the run of `command` in `dir`: its previous manifest is removed first.
    pub fn begin(dir: &Path, command: &str) -> Result<OutputSet, OutputError> {
        let path = manifest_path(dir, command);
        match std::fs::remove_file(&path) {
            Ok(()) => {}
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(io_error(&path, e)),
        }
        Ok(OutputSet {
            dir: dir.to_path_buf(),
            command: command.to_string(),
            files: Vec::new(),
        })
    }

    /// Write one file of the set atomically; a text file holding a non-finite token (NaN, inf)
    /// is refused.
    pub fn write(&mut self, name: &str, contents: &[u8]) -> Result<(), OutputError> {
        check_tokens(name, contents)?;
        let entry = fingerprinted_write(&self.dir, name, contents)?;
        self.record(entry);
        Ok(())
    }

    fn record(&mut self, entry: ManifestFile) {
        self.files.retain(|f| f.name != entry.name);
        self.files.push(entry);
    }

    /// Write `files` as the whole set of `command`'s run in `dir`. Every text file is checked
    /// for non-finite tokens before any is written (the first refused one in order is the
    /// error, and nothing is written); then the files are written in parallel. When a write
    /// fails, the others may have been written, but no manifest is, so the set is not trusted.
    /// A name given twice keeps its last contents, as with [`OutputSet::write`].
    pub fn write_all(
        dir: &Path,
        command: &str,
        files: &[(&str, Vec<u8>)],
    ) -> Result<(), OutputError> {
        use rayon::prelude::*;
        let mut set = OutputSet::begin(dir, command)?;
        let checked: Vec<Result<(), OutputError>> = files
            .par_iter()
            .map(|(name, bytes)| check_tokens(name, bytes))
            .collect();
        checked.into_iter().collect::<Result<Vec<()>, _>>()?;
        // The last file of each name only: two writes of one name would share a temporary.
        let last: Vec<&(&str, Vec<u8>)> = files
            .iter()
            .enumerate()
            .filter(|(i, (name, _))| !files[i + 1..].iter().any(|(n, _)| n == name))
            .map(|(_, f)| f)
            .collect();
        let written: Vec<Result<ManifestFile, OutputError>> = last
            .par_iter()
            .map(|(name, bytes)| fingerprinted_write(dir, name, bytes))
            .collect();
        for entry in written {
            set.record(entry?);
        }
        set.finish()
    }

    /// The path of a file of the set.
    pub fn path(&self, name: &str) -> PathBuf {
        self.dir.join(name)
    }

    /// Write the manifest: the set is complete.
    pub fn finish(self) -> Result<(), OutputError> {
        let m = Manifest {
            command: self.command.clone(),
            gearopt: env!("CARGO_PKG_VERSION").to_string(),
            files: self.files,
        };
        let json = crate::report::to_json("manifest", &m)?;
        write_atomic(&manifest_path(&self.dir, &self.command), json.as_bytes())
    }
}

fn manifest_path(dir: &Path, command: &str) -> PathBuf {
    dir.join(format!("{command}.manifest.json"))
}

/// The manifest of `command` in `dir`, checked against the files: an error when it is missing
/// (the run did not finish) or a file's size or hash differs (it was replaced since).
pub fn read_manifest(dir: &Path, command: &str) -> Result<Manifest, OutputError> {
    let path = manifest_path(dir, command);
    let text = std::fs::read_to_string(&path).map_err(|e| io_error(&path, e))?;
    let m: Manifest = serde_json::from_str(&text).map_err(|e| OutputError::Serialise {
        what: path.display().to_string(),
        // Manifests before XXH3 listed FNV-1a hashes: their sets are not checked, but rerun.
        message: if text.contains("\"fnv1a\"") {
            "a manifest of an older gearopt (FNV-1a hashes, not XXH3): rerun the command to \
             write its files again"
                .to_string()
        } else {
            e.to_string()
        },
    })?;
    for f in &m.files {
        let p = dir.join(&f.name);
        let bytes = std::fs::read(&p).map_err(|e| io_error(&p, e))?;
        if bytes.len() as u64 != f.bytes || format!("{:016x}", xxh3(&bytes)) != f.xxh3 {
            return Err(io_error(
                &p,
                std::io::Error::other(format!(
                    "not the file the {command} run wrote (size or hash differ from {})",
                    path.display()
                )),
            ));
        }
    }
    Ok(m)
}

/// Refuse a text file holding a non-finite token (NaN, inf), naming the file and the line.
fn check_tokens(name: &str, contents: &[u8]) -> Result<(), OutputError> {
    match non_finite_token(contents) {
        Some((line, token)) => Err(OutputError::NonFiniteToken {
            what: name.to_string(),
            token,
            line,
        }),
        None => Ok(()),
    }
}

/// Write `dir/name` atomically, not synced (its tokens checked by the caller); its manifest
/// entry. The fingerprint is computed while the bytes are written.
fn fingerprinted_write(
    dir: &Path,
    name: &str,
    contents: &[u8],
) -> Result<ManifestFile, OutputError> {
    let path = dir.join(name);
    let (hash, written) = rayon::join(
        || xxh3(contents),
        || replace_file(&path, contents, Durability::Unsynced),
    );
    written?;
    Ok(ManifestFile {
        name: name.to_string(),
        bytes: contents.len() as u64,
        xxh3: format!("{hash:016x}"),
    })
}

/// XXH3, 64 bits: the fingerprint of a file in a manifest (docs/model.md §13.2; not a
/// cryptographic hash), computed at memory speed.
pub fn xxh3(bytes: &[u8]) -> u64 {
    xxhash_rust::xxh3::xxh3_64(bytes)
}

/// The first non-finite token of a text file (`NaN`, `inf`, `infinity`, any case, as a whole
/// word), with its line; `None` for binary contents (a PNG) and clean text.
pub fn non_finite_token(contents: &[u8]) -> Option<(usize, String)> {
    // No allocation, and only the words around an `n` are read (each token holds one): maps
    // write CSVs of 12 MB with hardly any.
    let bytes = std::str::from_utf8(contents).ok()?.as_bytes();
    let is_word = |b: u8| b.is_ascii_alphanumeric() || b == b'_' || b >= 0x80;
    let mut after = 0; // end of the last word read: a non-word byte or the end
    for at in memchr::memchr2_iter(b'n', b'N', bytes) {
        if at < after {
            continue;
        }
        let start = bytes[after..at]
            .iter()
            .rposition(|&b| !is_word(b))
            .map_or(after, |p| after + p + 1);
        let end = bytes[at..]
            .iter()
            .position(|&b| !is_word(b))
            .map_or(bytes.len(), |p| at + p);
        after = end;
        let w = &bytes[start..end];
        if [&b"nan"[..], b"inf", b"infinity"]
            .iter()
            .any(|t| w.eq_ignore_ascii_case(t))
        {
            let line = 1 + memchr::memchr_iter(b'\n', &bytes[..start]).count();
            return Some((line, String::from_utf8_lossy(w).into_owned()));
        }
    }
    None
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
    use proptest::prelude::*;

    /// Every word read in order: the plain statement of what [`non_finite_token`] finds.
    fn first_token_word_by_word(contents: &[u8]) -> Option<(usize, String)> {
        let text = std::str::from_utf8(contents).ok()?;
        let is_word = |c: char| c.is_ascii_alphanumeric() || c == '_' || !c.is_ascii();
        for (k, line) in text.split('\n').enumerate() {
            for w in line.split(|c: char| !is_word(c)) {
                if ["nan", "inf", "infinity"]
                    .iter()
                    .any(|t| w.eq_ignore_ascii_case(t))
                {
                    return Some((k + 1, w.to_string()));
                }
            }
        }
        None
    }

    #[test]
    fn a_set_with_a_refused_file_writes_nothing_and_a_repeated_name_keeps_its_last_contents() {
        let d = std::env::temp_dir().join(format!("gearopt-io-all-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        let files: Vec<(&str, Vec<u8>)> = vec![
            ("a.csv", b"x\n1\n".to_vec()),
            ("b.csv", b"x\n2\nnan\n".to_vec()),
            ("c.csv", b"x\ninf\n".to_vec()),
        ];
        match OutputSet::write_all(&d, "map", &files) {
            Err(OutputError::NonFiniteToken { what, line, .. }) => {
                assert_eq!((what.as_str(), line), ("b.csv", 3))
            }
            other => panic!("expected the token of b.csv, got {other:?}"),
        }
        assert!(!d.join("a.csv").exists() && !d.join("map.manifest.json").exists());
        let files: Vec<(&str, Vec<u8>)> = vec![
            ("a.csv", b"first\n".to_vec()),
            ("b.csv", b"b\n".to_vec()),
            ("a.csv", b"last\n".to_vec()),
        ];
        OutputSet::write_all(&d, "map", &files).unwrap();
        assert_eq!(std::fs::read(d.join("a.csv")).unwrap(), b"last\n");
        let m = read_manifest(&d, "map").unwrap();
        let names: Vec<&str> = m.files.iter().map(|f| f.name.as_str()).collect();
        assert_eq!(names, ["b.csv", "a.csv"]);
        let _ = std::fs::remove_dir_all(&d);
    }

    proptest! {
        #[test]
        fn the_token_scan_reads_every_word(
            parts in proptest::collection::vec(
                prop_oneof![
                    Just("nan"), Just("NaN"), Just("inf"), Just("-Infinity"), Just("n"),
                    Just("nn"), Just("info"), Just("nano"), Just("1e-9"), Just(","),
                    Just("\n"), Just(" "), Just("_"), Just("é"), Just("Ωn"), Just("x"),
                    Just("0.5"), Just("NAN\n"),
                ],
                0..40,
            ),
            bad_utf8 in any::<bool>(),
        ) {
            let mut bytes = parts.concat().into_bytes();
            if bad_utf8 {
                bytes.push(0xff);
            }
            prop_assert_eq!(non_finite_token(&bytes), first_token_word_by_word(&bytes));
        }
    }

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

    #[test]
    fn a_set_is_trusted_only_when_complete_and_unchanged() {
        let d = std::env::temp_dir().join(format!("gearopt-io-set-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        let mut set = OutputSet::begin(&d, "sweep").unwrap();
        set.write("a.csv", b"x,y\n1,2\n").unwrap();
        // Refused: a non-finite token, in any case, as a word; words containing it are fine.
        for bad in ["x\n1,NaN\n", "v = -inf", "Infinity"] {
            assert!(set.write("b.csv", bad.as_bytes()).is_err(), "{bad}");
        }
        assert_eq!(non_finite_token(b"information, nanometre, 1e-9"), None);
        // Not finished: no manifest, nothing to trust.
        assert!(read_manifest(&d, "sweep").is_err());
        set.write("b.png", &[0x89, b'P', b'N', b'G', 0xff]).unwrap();
        set.finish().unwrap();
        let m = read_manifest(&d, "sweep").unwrap();
        assert_eq!(m.files.len(), 2);
        // A rerun removes the manifest before writing; a file replaced since is detected.
        std::fs::write(d.join("a.csv"), "x,y\n1,3\n").unwrap();
        assert!(read_manifest(&d, "sweep").is_err());
        let again = OutputSet::begin(&d, "sweep").unwrap();
        assert!(!d.join("sweep.manifest.json").exists());
        again.finish().unwrap();
        assert!(read_manifest(&d, "sweep").unwrap().files.is_empty());
        let _ = std::fs::remove_dir_all(&d);
    }
}
