//! An output folder that belongs to one run.
//!
//! A run's outputs are several files (CSV tables, JSON, a robot file, a
//! report with its plots) that only make sense together. Writing them one
//! by one into the final folder leaves a mix when a run is killed, fails
//! half-way, or races another run. So a run:
//!
//! 1. **locks** the output folder (an advisory `flock` on the folder
//!    itself, which the kernel releases when the process dies, SIGKILL
//!    included); a second run into it is refused and told who holds it
//!    (`.straightedge-run` names the holder's pid and start while it holds
//!    the folder);
//! 2. writes everything into a fresh **staging** folder beside it
//!    (`.<name>.staging-<pid>`, same file system), locked as well;
//! 3. **swaps** the staging folder and the output folder in one atomic
//!    rename (`renameat2(RENAME_EXCHANGE)` on Linux; elsewhere two renames,
//!    between which the folder is briefly absent), then deletes the old
//!    contents.
//!
//! At every instant the folder holds a complete earlier result, a complete
//! new one, or nothing. Staging and old folders left by a killed run are
//! removed by the next run that claims the folder. Because the swap
//! replaces the folder as a whole, a folder that holds anything a run did
//! not write is refused rather than deleted.

use std::fs::File;
use std::path::{Path, PathBuf};

/// The file inside a claimed folder naming its holder.
pub const HOLDER_FILE: &str = ".straightedge-run";

/// Why an output folder cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    /// Another run holds the folder.
    #[error(
        "{path}: in use by another run ({holder}); wait for it to finish or choose another --out"
    )]
    InUse {
        /// The folder.
        path: PathBuf,
        /// Who holds it, from its holder file.
        holder: String,
    },
    /// The folder holds entries no run wrote: a run replaces the folder as
    /// a whole, so it would delete them.
    #[error(
        "{path}: holds {entries} that a run did not write; a run replaces the whole folder, so choose a new or empty folder"
    )]
    Foreign {
        /// The folder.
        path: PathBuf,
        /// The first few entries, quoted.
        entries: String,
    },
    /// The folder is where the inputs are.
    #[error(
        "{path}: --out holds the input {input}; a run replaces the whole folder, so choose another"
    )]
    HoldsInput {
        /// The folder.
        path: PathBuf,
        /// The input inside it.
        input: PathBuf,
    },
    /// An output path is an input, or a folder holding one.
    #[error("{path}: would overwrite the input {input}; write the outputs elsewhere")]
    IsInput {
        /// The output.
        path: PathBuf,
        /// The input.
        input: PathBuf,
    },
    /// The path exists and is not a folder, or is a mount point.
    #[error("{path}: {why}")]
    Unusable {
        /// The path.
        path: PathBuf,
        /// Why.
        why: String,
    },
    /// The finished outputs could not be moved into place: they are kept
    /// in the staging folder.
    #[error(
        "{path}: the outputs could not be moved into place ({source}); they are kept in {staging}"
    )]
    Commit {
        /// The folder.
        path: PathBuf,
        /// Where the outputs are.
        staging: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A file-system operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The path it failed on.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> FolderError + '_ {
    move |source| FolderError::Io {
        path: path.to_path_buf(),
        source,
    }
}

/// A claimed output folder: outputs go to [`staging`](Self::staging) and
/// appear in [`path`](Self::path) only at [`commit`](Self::commit).
/// Dropped without a commit, the staging folder is removed and the folder
/// keeps what it held.
#[derive(Debug)]
pub struct OutputFolder {
    path: PathBuf,
    staging: PathBuf,
    old: PathBuf,
    // Held for the value's life: the locks on the folder and the staging.
    _lock: File,
    _staging_lock: File,
    committed: bool,
    /// Set when a commit failed: the outputs stay in the staging folder.
    keep_staging: bool,
}

impl OutputFolder {
    /// Claims `out` (created when missing) for one run. `ours` names the
    /// entries a run writes; any other entry (besides hidden temporary
    /// files and the holder file) makes the folder [`FolderError::Foreign`].
    /// `inputs` are files and folders the run reads: one inside `out` is
    /// [`FolderError::HoldsInput`].
    /// Inside the folders among `ours` (`report/`, `overlays/`), only
    /// files ending in one of `nested` (and folders) count as a run's.
    pub fn claim(
        out: &Path,
        (ours, nested): (&[&str], &[&str]),
        inputs: &[PathBuf],
    ) -> Result<Self, FolderError> {
        if out.exists() && !out.is_dir() {
            return Err(FolderError::Unusable {
                path: out.to_path_buf(),
                why: "exists and is not a folder".into(),
            });
        }
        std::fs::create_dir_all(out).map_err(io_err(out))?;
        // The real folder: a symbolic link would otherwise be replaced
        // itself, leaving its target's old contents behind.
        let path = std::fs::canonicalize(out).map_err(io_err(out))?;
        let (parent, name) = match (path.parent(), path.file_name()) {
            (Some(p), Some(n)) => (p.to_path_buf(), n.to_string_lossy().into_owned()),
            _ => {
                return Err(FolderError::Unusable {
                    path,
                    why: "the root folder cannot be an output folder".into(),
                });
            }
        };
        for input in inputs {
            if let Ok(i) = std::fs::canonicalize(input)
                && i.starts_with(&path)
            {
                return Err(FolderError::HoldsInput {
                    path,
                    input: input.clone(),
                });
            }
        }
        // The swap would leave a shell or a program there in a deleted
        // folder.
        if let Ok(cwd) = std::env::current_dir().and_then(std::fs::canonicalize)
            && cwd.starts_with(&path)
        {
            return Err(FolderError::Unusable {
                path,
                why: "is the current folder or holds it; a run replaces the whole folder, so name one beside it".into(),
            });
        }
        check_not_mount_point(&path, &parent)?;
        let lock = lock_folder(&path)?;
        check_ours(&path, ours, nested)?;
        remove_stale(&parent, &name);
        let pid = std::process::id();
        let staging = parent.join(format!(".{name}.staging-{pid}"));
        let old = parent.join(format!(".{name}.old-{pid}"));
        std::fs::create_dir(&staging).map_err(|e| FolderError::Unusable {
            path: staging.clone(),
            why: format!(
                "cannot create the staging folder beside --out ({e}); a run needs the folder that holds --out writable"
            ),
        })?;
        let staging_lock = match open_locked(&staging) {
            Ok(Some(f)) => f,
            Ok(None) => {
                return Err(FolderError::Unusable {
                    path: staging,
                    why: "staging folder locked by another process".into(),
                });
            }
            Err(e) => return Err(e),
        };
        let folder = OutputFolder {
            path,
            staging,
            old,
            _lock: lock,
            _staging_lock: staging_lock,
            committed: false,
            keep_staging: false,
        };
        // Both get the holder's name: the folder now, the staging for after
        // the swap. Writing it also proves the folder writable before any
        // frame is measured.
        let holder = holder_text();
        for dir in [&folder.path, &folder.staging] {
            crate::io::write_atomic(&dir.join(HOLDER_FILE), holder.as_bytes()).map_err(|e| {
                FolderError::Io {
                    path: e.path,
                    source: e.source,
                }
            })?;
        }
        Ok(folder)
    }

    /// The folder the outputs will be in (canonical).
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Where to write the outputs until the commit.
    pub fn staging(&self) -> &Path {
        &self.staging
    }

    /// Makes the staging folder's contents the folder's, in one swap, and
    /// deletes what the folder held before.
    pub fn commit(mut self) -> Result<(), FolderError> {
        // The new folder keeps the old one's permissions.
        if let Ok(m) = std::fs::metadata(&self.path) {
            let _ = std::fs::set_permissions(&self.staging, m.permissions());
        }
        let old = match exchange(&self.staging, &self.path) {
            // The staging path now holds the old contents.
            Ok(()) => self.staging.clone(),
            // No atomic exchange here: move the old folder aside, then the
            // new one in (the folder is absent in between, never mixed).
            Err(e) if unsupported(&e) => {
                if let Err(e) = std::fs::rename(&self.path, &self.old) {
                    return Err(self.failed(e));
                }
                if let Err(e) = std::fs::rename(&self.staging, &self.path) {
                    let _ = std::fs::rename(&self.old, &self.path);
                    return Err(self.failed(e));
                }
                self.old.clone()
            }
            Err(e) => return Err(self.failed(e)),
        };
        self.committed = true;
        // A failure or a kill here leaves the old contents in a folder the
        // next run removes (it holds the holder file to the last): the
        // result is in place.
        remove_holder_last(&old);
        // The holder is named only while it holds the folder.
        let _ = std::fs::remove_file(self.path.join(HOLDER_FILE));
        Ok(())
    }

    /// The error of a failed commit; the outputs stay where they are.
    fn failed(&mut self, source: std::io::Error) -> FolderError {
        self.keep_staging = true;
        FolderError::Commit {
            path: self.path.clone(),
            staging: self.staging.clone(),
            source,
        }
    }
}

/// An exchange that the system or file system does not offer.
fn unsupported(e: &std::io::Error) -> bool {
    #[cfg(target_os = "linux")]
    if matches!(
        e.raw_os_error(),
        Some(libc::EINVAL | libc::ENOSYS | libc::EOPNOTSUPP)
    ) {
        return true;
    }
    e.kind() == std::io::ErrorKind::Unsupported
}

impl Drop for OutputFolder {
    fn drop(&mut self) {
        if !self.committed && !self.keep_staging {
            remove_holder_last(&self.staging);
            let _ = std::fs::remove_file(self.path.join(HOLDER_FILE));
        }
    }
}

/// `path` made absolute with its links resolved, also when it does not
/// exist yet: its nearest existing ancestor is resolved and the rest
/// appended (`.` dropped, `..` taken back).
fn resolved(path: &Path) -> Option<PathBuf> {
    let abs = if path.is_absolute() {
        path.to_path_buf()
    } else {
        std::env::current_dir().ok()?.join(path)
    };
    let mut rest = Vec::new();
    let mut base = abs.as_path();
    let real = loop {
        if let Ok(p) = std::fs::canonicalize(base) {
            break p;
        }
        rest.push(base.file_name()?.to_os_string());
        base = base.parent()?;
    };
    let mut out = real;
    for part in rest.iter().rev() {
        match part.to_str() {
            Some(".") => {}
            Some("..") => {
                out.pop();
            }
            _ => out.push(part),
        }
    }
    Some(out)
}

/// Refuses an output path that is one of the inputs, or a folder that
/// holds one: writing it would overwrite or mix with what is read.
pub fn check_outputs(outputs: &[&Path], inputs: &[PathBuf]) -> Result<(), FolderError> {
    let inputs: Vec<(PathBuf, &PathBuf)> = inputs
        .iter()
        .filter_map(|i| Some((resolved(i)?, i)))
        .collect();
    for o in outputs {
        let Some(out) = resolved(o) else { continue };
        if let Some((_, input)) = inputs.iter().find(|(i, _)| i.starts_with(&out)) {
            return Err(FolderError::IsInput {
                path: o.to_path_buf(),
                input: (*input).clone(),
            });
        }
    }
    Ok(())
}

/// Refuses an output that lies inside `folder`, an output folder that a
/// run replaces as a whole (the output would be lost, and the folder
/// refused by the next run).
pub fn check_not_inside(output: &Path, folder: &Path) -> Result<(), FolderError> {
    match (resolved(output), resolved(folder)) {
        (Some(o), Some(f)) if o.starts_with(&f) => Err(FolderError::Unusable {
            path: output.to_path_buf(),
            why: format!(
                "lies inside --out {}, which a run replaces as a whole; write it elsewhere",
                folder.display()
            ),
        }),
        _ => Ok(()),
    }
}

/// `pid N, started T s ago`, for the holder file.
fn holder_text() -> String {
    let since = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    format!("pid {}\nstarted_unix_s {since}\n", std::process::id())
}

/// The holder file's text as a phrase: `pid 123, started 4 s ago`.
fn holder_of(path: &Path) -> String {
    // The holder names itself just after taking the lock: give it a moment.
    let mut text = None;
    for _ in 0..20 {
        text = std::fs::read_to_string(path.join(HOLDER_FILE)).ok();
        if text.is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(25));
    }
    let Some(text) = text else {
        return "holder not named".into();
    };
    let field = |key: &str| {
        text.lines()
            .find_map(|l| l.strip_prefix(key))
            .map(|v| v.trim().to_string())
    };
    let pid = field("pid ").unwrap_or_else(|| "?".into());
    let now = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs());
    match field("started_unix_s ").and_then(|s| s.parse::<u64>().ok()) {
        Some(t) => format!("pid {pid}, started {} s ago", now.saturating_sub(t)),
        None => format!("pid {pid}"),
    }
}

/// Opens `dir` and takes its lock without waiting: `None` when another
/// holds it.
fn open_locked(dir: &Path) -> Result<Option<File>, FolderError> {
    let f = File::open(dir).map_err(io_err(dir))?;
    match f.try_lock() {
        Ok(()) => Ok(Some(f)),
        Err(std::fs::TryLockError::WouldBlock) => Ok(None),
        Err(std::fs::TryLockError::Error(e)) => Err(io_err(dir)(e)),
    }
}

/// Locks the folder at `path`, checking that the locked folder is still
/// the one at `path` (a run that just swapped it away would otherwise hand
/// over a folder already deleted).
fn lock_folder(path: &Path) -> Result<File, FolderError> {
    for _ in 0..10 {
        let Some(f) = open_locked(path)? else {
            return Err(FolderError::InUse {
                path: path.to_path_buf(),
                holder: holder_of(path),
            });
        };
        if same_file(&f, path) {
            return Ok(f);
        }
        std::fs::create_dir_all(path).map_err(io_err(path))?;
    }
    Err(FolderError::Unusable {
        path: path.to_path_buf(),
        why: "the folder keeps being replaced while it is locked".into(),
    })
}

#[cfg(unix)]
fn same_file(f: &File, path: &Path) -> bool {
    use std::os::unix::fs::MetadataExt as _;
    match (f.metadata(), std::fs::metadata(path)) {
        (Ok(a), Ok(b)) => a.dev() == b.dev() && a.ino() == b.ino(),
        _ => false,
    }
}

#[cfg(not(unix))]
fn same_file(_: &File, path: &Path) -> bool {
    path.is_dir()
}

/// A mount point cannot be renamed: refuse it before anything is written.
#[cfg(unix)]
fn check_not_mount_point(path: &Path, parent: &Path) -> Result<(), FolderError> {
    use std::os::unix::fs::MetadataExt as _;
    let dev = |p: &Path| std::fs::metadata(p).map(|m| m.dev()).map_err(io_err(p));
    if dev(path)? != dev(parent)? || mount_points().iter().any(|m| m == path) {
        return Err(FolderError::Unusable {
            path: path.to_path_buf(),
            why: "is a mount point; a run replaces its output folder as a whole, so use a folder inside it".into(),
        });
    }
    Ok(())
}

/// The mount points of the system (bind mounts share their device with
/// the folder around them, so the device alone does not tell).
#[cfg(unix)]
fn mount_points() -> Vec<PathBuf> {
    let Ok(text) = std::fs::read_to_string("/proc/self/mountinfo") else {
        return Vec::new();
    };
    text.lines()
        .filter_map(|l| l.split(' ').nth(4))
        .map(|m| PathBuf::from(unescape_mount(m)))
        .collect()
}

/// mountinfo writes a space as `\040` (and tab, newline, backslash alike).
#[cfg(unix)]
fn unescape_mount(m: &str) -> String {
    m.replace("\\040", " ")
        .replace("\\011", "\t")
        .replace("\\012", "\n")
        .replace("\\134", "\\")
}

#[cfg(not(unix))]
fn check_not_mount_point(_: &Path, _: &Path) -> Result<(), FolderError> {
    Ok(())
}

/// A hidden temporary file of an atomic write
/// (`.name.tmp-<pid>-ThreadId(<n>)`, as `write_atomic` names them).
fn is_temporary(name: &str) -> bool {
    let Some((_, rest)) = name.strip_prefix('.').and_then(|n| n.rsplit_once(".tmp-")) else {
        return false;
    };
    match rest.split_once("-ThreadId(") {
        Some((pid, n)) => {
            !pid.is_empty()
                && pid.bytes().all(|b| b.is_ascii_digit())
                && n.strip_suffix(')')
                    .is_some_and(|n| n.bytes().all(|b| b.is_ascii_digit()))
        }
        None => false,
    }
}

/// Every entry of `path` is one a run writes: a name of `ours` (inside
/// which every file ends in one of `nested`), the holder file or an atomic
/// write's temporary file.
fn check_ours(path: &Path, ours: &[&str], nested: &[&str]) -> Result<(), FolderError> {
    let mut foreign = Vec::new();
    for e in std::fs::read_dir(path).map_err(io_err(path))? {
        let e = e.map_err(io_err(path))?;
        let name = e.file_name().to_string_lossy().into_owned();
        if name == HOLDER_FILE || is_temporary(&name) {
            continue;
        }
        if !ours.contains(&name.as_str()) {
            foreign.push(name);
        } else if e.path().is_dir() && !e.path().is_symlink() {
            nested_foreign(&e.path(), &name, nested, &mut foreign)?;
        }
    }
    if foreign.is_empty() {
        return Ok(());
    }
    foreign.sort();
    let n = foreign.len();
    let mut entries: Vec<String> = foreign.iter().take(3).map(|s| format!("{s:?}")).collect();
    if n > 3 {
        entries.push(format!("{} more", n - 3));
    }
    Err(FolderError::Foreign {
        path: path.to_path_buf(),
        entries: entries.join(", "),
    })
}

/// The files under `dir` (shown as `rel/…`) that do not end in one of
/// `nested`, into `foreign`.
fn nested_foreign(
    dir: &Path,
    rel: &str,
    nested: &[&str],
    foreign: &mut Vec<String>,
) -> Result<(), FolderError> {
    for e in std::fs::read_dir(dir).map_err(io_err(dir))? {
        let e = e.map_err(io_err(dir))?;
        let name = e.file_name().to_string_lossy().into_owned();
        let shown = format!("{rel}/{name}");
        let p = e.path();
        if p.is_dir() && !p.is_symlink() {
            nested_foreign(&p, &shown, nested, foreign)?;
        } else if !(is_temporary(&name) || nested.iter().any(|x| name.ends_with(x))) {
            foreign.push(shown);
        }
    }
    Ok(())
}

/// Removes a staging or old folder, its holder file last: killed at any
/// point, what is left still holds the holder file or nothing, which
/// [`remove_stale`] knows for a run's and removes.
fn remove_holder_last(dir: &Path) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    let mut left = false;
    for e in entries.flatten() {
        if e.file_name() == HOLDER_FILE {
            continue;
        }
        let p = e.path();
        let removed = if p.is_dir() && !p.is_symlink() {
            std::fs::remove_dir_all(&p)
        } else {
            std::fs::remove_file(&p)
        };
        left |= removed.is_err();
    }
    // Anything that would not go keeps the holder file beside it, for
    // the next run to try again.
    if !left {
        let _ = std::fs::remove_file(dir.join(HOLDER_FILE));
        let _ = std::fs::remove_dir(dir);
    }
}

/// Removes staging and old folders of runs into `parent/name` that were
/// killed (their locks are free; a live run's are held).
fn remove_stale(parent: &Path, name: &str) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    let prefixes = [format!(".{name}.staging-"), format!(".{name}.old-")];
    for e in entries.flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        // Only names this module makes: the prefix, then a pid.
        let ours = prefixes.iter().any(|p| {
            n.strip_prefix(p.as_str())
                .is_some_and(|pid| !pid.is_empty() && pid.bytes().all(|b| b.is_ascii_digit()))
        });
        let p = e.path();
        if !ours || !p.is_dir() || p.is_symlink() {
            continue;
        }
        // A run's staging or old folder holds the holder file, or nothing
        // but the holder file's own temporary (killed while it named
        // itself), or nothing at all (killed before).
        let named = p.join(HOLDER_FILE).is_file();
        let holder_tmp = format!(".{HOLDER_FILE}.tmp-");
        let naming = std::fs::read_dir(&p).is_ok_and(|d| {
            d.flatten().all(|e| {
                let n = e.file_name().to_string_lossy().into_owned();
                n.starts_with(&holder_tmp) && is_temporary(&n)
            })
        });
        if !(named || naming) {
            continue;
        }
        if let Ok(Some(_lock)) = open_locked(&p) {
            let _ = std::fs::remove_dir_all(&p);
        }
    }
}

/// Swaps the two paths atomically.
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> std::io::Result<()> {
    use std::os::unix::ffi::OsStrExt as _;
    let c =
        |p: &Path| std::ffi::CString::new(p.as_os_str().as_bytes()).map_err(std::io::Error::other);
    let (a, b) = (c(a)?, c(b)?);
    // SAFETY: both are valid NUL-terminated paths that outlive the call;
    // renameat2 reads them and keeps no pointer.
    let r = unsafe {
        libc::syscall(
            libc::SYS_renameat2,
            libc::AT_FDCWD,
            a.as_ptr(),
            libc::AT_FDCWD,
            b.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        Ok(())
    } else {
        Err(std::io::Error::last_os_error())
    }
}

#[cfg(not(target_os = "linux"))]
fn exchange(_: &Path, _: &Path) -> std::io::Result<()> {
    Err(std::io::Error::from(std::io::ErrorKind::Unsupported))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn old_contents_go_holder_last_and_a_part_left_by_a_kill_is_cleaned() {
        let dir = tempfile::tempdir().unwrap();
        let old = dir.path().join(".r.staging-999999");
        let fill = |d: &Path| {
            std::fs::create_dir_all(d.join("report/plots")).unwrap();
            std::fs::write(d.join("report/plots/a.svg"), "x").unwrap();
            std::fs::write(d.join("steps.csv"), "x").unwrap();
            std::fs::write(d.join(HOLDER_FILE), "pid 999999").unwrap();
        };
        fill(&old);
        remove_holder_last(&old);
        assert!(!old.exists());
        // Killed part-way, the holder file is still there (it goes last):
        // the next claim of `r` knows the folder for a run's and removes it.
        fill(&old);
        std::fs::remove_file(old.join("steps.csv")).unwrap();
        let out = dir.path().join("r");
        let f = OutputFolder::claim(&out, (&["a.csv"], &[]), &[]).unwrap();
        assert!(!old.exists());
        drop(f);
        let beside: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(beside.len(), 1, "only the folder itself: {beside:?}");
    }

    #[test]
    fn a_commit_replaces_the_whole_folder_and_leaves_nothing_beside_it() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("r");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("a.csv"), "old").unwrap();
        std::fs::write(out.join(".a.csv.tmp-1-ThreadId(2)"), "stale").unwrap();
        let f = OutputFolder::claim(&out, (&["a.csv", "b.csv"], &[]), &[]).unwrap();
        std::fs::write(f.staging().join("b.csv"), "new").unwrap();
        // Until the commit the folder keeps the old result.
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "old");
        f.commit().unwrap();
        let mut names: Vec<String> = std::fs::read_dir(&out)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        assert_eq!(names, ["b.csv"]);
        let beside: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(beside.len(), 1, "only the folder itself");
    }

    #[test]
    fn a_second_claim_is_refused_naming_the_holder_and_a_drop_keeps_the_old() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("r");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("a.csv"), "old").unwrap();
        let first = OutputFolder::claim(&out, (&["a.csv"], &[]), &[]).unwrap();
        let e = OutputFolder::claim(&out, (&["a.csv"], &[]), &[]).unwrap_err();
        let text = e.to_string();
        assert!(matches!(e, FolderError::InUse { .. }), "{text}");
        assert!(
            text.contains(&format!("pid {}", std::process::id())),
            "{text}"
        );
        drop(first);
        assert_eq!(std::fs::read_to_string(out.join("a.csv")).unwrap(), "old");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 1);
        // Free again once dropped.
        OutputFolder::claim(&out, (&["a.csv"], &[]), &[]).unwrap();
    }

    #[test]
    fn foreign_entries_inputs_and_files_are_refused() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("r");
        std::fs::create_dir(&out).unwrap();
        std::fs::write(out.join("notes.txt"), "mine").unwrap();
        let e = OutputFolder::claim(&out, (&["a.csv"], &[]), &[]).unwrap_err();
        assert!(matches!(e, FolderError::Foreign { .. }), "{e}");
        assert!(e.to_string().contains("\"notes.txt\""), "{e}");
        assert!(out.join("notes.txt").is_file(), "nothing deleted");
        let e = OutputFolder::claim(&out, (&["a.csv"], &[]), &[out.join("notes.txt")]).unwrap_err();
        assert!(matches!(e, FolderError::HoldsInput { .. }), "{e}");
        let e = OutputFolder::claim(&out.join("notes.txt"), (&[], &[]), &[]).unwrap_err();
        assert!(matches!(e, FolderError::Unusable { .. }), "{e}");
        // An output that is an input, or a folder that holds one.
        let notes = out.join("notes.txt");
        let e = check_outputs(&[&notes], std::slice::from_ref(&notes)).unwrap_err();
        assert!(matches!(e, FolderError::IsInput { .. }), "{e}");
        let e = check_outputs(&[dir.path()], std::slice::from_ref(&notes)).unwrap_err();
        assert!(matches!(e, FolderError::IsInput { .. }), "{e}");
        check_outputs(&[&out.join("new.csv")], &[notes]).unwrap();
        let e = OutputFolder::claim(&out.join("notes.txt"), (&[], &[]), &[]).unwrap_err();
        assert!(matches!(e, FolderError::Unusable { .. }), "{e}");
    }

    #[test]
    fn stale_staging_folders_of_killed_runs_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("r");
        let stale = dir.path().join(".r.staging-999999");
        std::fs::create_dir_all(stale.join("report")).unwrap();
        std::fs::write(stale.join(HOLDER_FILE), "pid 999999\n").unwrap();
        std::fs::create_dir_all(dir.path().join(".r.old-999998")).unwrap();
        // Killed while naming itself: only the holder file's temporary.
        let naming = dir.path().join(".r.staging-999997");
        std::fs::create_dir_all(&naming).unwrap();
        std::fs::write(
            naming.join(format!(".{HOLDER_FILE}.tmp-999997-ThreadId(1)")),
            "pid",
        )
        .unwrap();
        // Not of this module's making: kept.
        std::fs::create_dir_all(dir.path().join(".r.staging-old")).unwrap();
        std::fs::create_dir_all(dir.path().join(".r.old-2023/thesis")).unwrap();
        std::fs::write(dir.path().join(".r.staging-7"), "a file").unwrap();
        let f = OutputFolder::claim(&out, (&[], &[]), &[]).unwrap();
        assert!(!stale.exists());
        assert!(!dir.path().join(".r.old-999998").exists());
        assert!(!naming.exists());
        assert!(dir.path().join(".r.staging-old").is_dir());
        assert!(dir.path().join(".r.old-2023/thesis").is_dir());
        assert!(dir.path().join(".r.staging-7").is_file());
        f.commit().unwrap();
    }
}
