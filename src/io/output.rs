//! Output sets written as transactions: a command's files appear together and complete, or not at all, and a
//! failed or interrupted run leaves the earlier run's files exactly as they were.
//!
//! An [`OutputSet`] writes every file into a fresh hidden staging folder (`.hollowface-staging-PID-NONCE`,
//! created exclusively, its files created with `create_new`, so no planted link is ever followed), inside the
//! target folder when it exists and beside it (in its nearest existing ancestor) when it does not.
//! [`OutputSet::commit`] then swaps the set in:
//!
//! - a new target folder is the staging folder renamed, in one step;
//! - into an existing folder, under an exclusive lock of that folder, the earlier set's files (those of the
//!   same names, and those the folder's manifest lists for the same command or file) are moved aside into the
//!   staging folder, the new files moved in, and only then the old ones removed with the staging folder. A
//!   failure on the way moves everything back.
//!
//! The manifest, `.hollowface-outputs.json` in the target folder, lists each set's files by its key (the
//! command for a folder of its own, `print NAME.stl` for files beside others), so a shorter re-run removes the
//! earlier run's extra files (a longer net's last pages) and nothing else: a user's own files are never
//! touched. Every live staging folder holds an `flock`; one whose lock is free belongs to a dead run and is
//! removed (after undoing a swap it died in) by the next run into the same place. [`abandon_all`] is what the
//! command line's SIGINT and SIGTERM handler calls: it waits for a swap in progress to end and removes every
//! staging folder, so an interrupted run leaves no debris.
//!
//! No file is written over one of the run's inputs ([`crate::io::inputs`]), and an output name that exists as
//! something other than a regular file (a folder, a device, a FIFO, a symbolic link) is refused by name.

use crate::error::{Error, ErrorKind, Result};
use crate::io::inputs;
use std::collections::BTreeMap;
use std::path::{Component, Path, PathBuf};
use std::sync::Mutex;

/// The manifest of the output sets in a folder.
pub const MANIFEST: &str = ".hollowface-outputs.json";
/// The start of every staging folder's name.
pub const STAGING_PREFIX: &str = ".hollowface-staging-";
const REPLACED: &str = ".replaced";
const JOURNAL: &str = ".journal";
const DONE: &str = ".done";

/// The staging folders of this process, and whether an interrupt has abandoned them.
struct Live {
    staging: Vec<PathBuf>,
    interrupted: bool,
}

static LIVE: Mutex<Live> = Mutex::new(Live { staging: Vec::new(), interrupted: false });

fn live() -> std::sync::MutexGuard<'static, Live> {
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes every staging folder of this process and makes later commits fail; waits for a swap in progress
/// to finish first. For the interrupt handler: call it, then exit.
pub fn abandon_all() {
    let mut live = live();
    live.interrupted = true;
    for dir in live.staging.drain(..) {
        remove_tree(&dir);
    }
}

/// A set of output files written as one transaction (see the module documentation).
#[derive(Debug)]
pub struct OutputSet {
    target: PathBuf,
    /// The manifest key; `None` for a single file, which needs no manifest.
    key: Option<String>,
    staging: PathBuf,
    _lock: Option<lock::DirLock>,
    names: Vec<String>,
    committed: bool,
}

impl OutputSet {
    /// A set that is the command's own folder (`relief`, `preview`, …): `key` is the command's name.
    pub fn folder(path: &Path, key: &str) -> Result<OutputSet> {
        OutputSet::create(path, Some(key.to_string()))
    }

    /// A set of files beside others in `dir` (a print's STL, its report and colour files), named by `key`.
    pub fn beside(dir: &Path, key: &str) -> Result<OutputSet> {
        OutputSet::create(dir, Some(key.to_string()))
    }

    /// One file written atomically (its folder is `path`'s parent); write it with its file name.
    pub fn single(path: &Path) -> Result<OutputSet> {
        OutputSet::create(&parent_of(path), None)
    }

    fn create(target: &Path, key: Option<String>) -> Result<OutputSet> {
        let home = home_of(target)?;
        clean_stale(&home);
        let (staging, lock) = make_staging(&home).map_err(|e| {
            let hint = match e.kind() {
                std::io::ErrorKind::PermissionDenied => " (check the folder's permissions)",
                _ => "",
            };
            let message = if home == target {
                format!("cannot write to the output folder {}: {e}{hint}", target.display())
            } else {
                format!(
                    "cannot create the output folder {} in {}: {e}{hint}",
                    target.display(),
                    home.display()
                )
            };
            Error::new(ErrorKind::Io, message)
        })?;
        live().staging.push(staging.clone());
        Ok(OutputSet {
            target: target.to_path_buf(),
            key,
            staging,
            _lock: lock,
            names: Vec::new(),
            committed: false,
        })
    }

    /// The folder the set is written into.
    pub fn path(&self) -> &Path {
        &self.target
    }

    /// Checks that `name` may be written: not over an input, not over anything but a regular file.
    pub fn check(&self, name: &str) -> Result<()> {
        relative(name)?;
        let mut dir = self.target.clone();
        for part in Path::new(name).parent().into_iter().flat_map(Path::components) {
            dir.push(part);
            match std::fs::symlink_metadata(&dir) {
                Ok(m) if m.is_dir() => {}
                Ok(m) => return Err(not_regular(&dir, &m, "folder")),
                Err(_) => return Ok(()),
            }
        }
        let path = self.target.join(name);
        match std::fs::symlink_metadata(&path) {
            Ok(m) if !m.is_file() => Err(not_regular(&path, &m, "regular file")),
            Ok(_) => match inputs::read_as(&path) {
                Some(input) => Err(Error::new(
                    ErrorKind::Io,
                    format!(
                        "refusing to write {}: it is one of this run's inputs ({}); choose another output {}",
                        path.display(),
                        input.display(),
                        if self.key.is_some() { "folder or name" } else { "path" }
                    ),
                )),
                None => Ok(()),
            },
            Err(_) => Ok(()),
        }
    }

    /// Stages one file (a relative name, possibly in a subfolder); returns the path it will have.
    pub fn write(&mut self, name: &str, bytes: &[u8]) -> Result<PathBuf> {
        self.check(name)?;
        if self.names.iter().any(|n| n == name) || (self.key.is_none() && !self.names.is_empty()) {
            return Err(Error::new(ErrorKind::Internal, format!("{name} written twice into one output set")));
        }
        let staged = self.staging.join(name);
        let fail = |e: std::io::Error| {
            Error::new(ErrorKind::Io, format!("cannot write {}: {e}", self.target.join(name).display()))
        };
        if let Some(parent) = staged.parent() {
            std::fs::create_dir_all(parent).map_err(fail)?;
        }
        write_new(&staged, bytes).map_err(fail)?;
        self.names.push(name.to_string());
        pause_for_tests();
        Ok(self.target.join(name))
    }

    /// Swaps the set in: the earlier set is replaced whole, or, on an error, left exactly as it was.
    pub fn commit(mut self) -> Result<Vec<PathBuf>> {
        let mut live = live();
        if live.interrupted || !live.staging.contains(&self.staging) {
            return Err(Error::new(ErrorKind::Io, "interrupted: nothing was written"));
        }
        let result = self.swap_in();
        if result.is_ok() {
            self.committed = true;
            live.staging.retain(|s| s != &self.staging);
        }
        drop(live);
        result.map(|()| self.names.iter().map(|n| self.target.join(n)).collect())
    }

    fn swap_in(&mut self) -> Result<()> {
        let target = self.target.clone();
        let fail = |e: std::io::Error| {
            Error::new(ErrorKind::Io, format!("cannot write into {}: {e}", target.display()))
        };
        if std::fs::symlink_metadata(&self.target).is_err() {
            let home = self.staging.parent().map(Path::to_path_buf).unwrap_or_default();
            let _guard = lock::DirLock::acquire(&home, true).map_err(fail)?;
            if std::fs::symlink_metadata(&self.target).is_err() {
                let manifest = self.manifest(&BTreeMap::new());
                return self.rename_whole(manifest).map_err(fail);
            }
        }
        let _guard = lock::DirLock::acquire(&self.target, true).map_err(fail)?;
        let sets = read_manifest(&self.target);
        let manifest = self.manifest(&sets);
        let mut old: Vec<String> = self.key.as_ref().and_then(|k| sets.get(k)).cloned().unwrap_or_default();
        old.retain(|n| relative(n).is_ok() && !self.names.contains(n));
        self.exchange(manifest, &old)
    }

    /// The manifest with this set's entry: its files, taken out of every other set's list.
    fn manifest(&self, sets: &BTreeMap<String, Vec<String>>) -> Option<Vec<u8>> {
        let key = self.key.as_ref()?;
        let mut sets = sets.clone();
        for files in sets.values_mut() {
            files.retain(|f| !self.names.contains(f));
        }
        sets.retain(|_, files| !files.is_empty());
        sets.insert(key.clone(), self.names.clone());
        let json = serde_json::json!({ "hollowface": env!("CARGO_PKG_VERSION"), "sets": sets });
        serde_json::to_vec_pretty(&json).ok()
    }

    /// A new target folder: the staging folder, with its manifest, renamed into place.
    fn rename_whole(&mut self, manifest: Option<Vec<u8>>) -> std::io::Result<()> {
        if let Some(bytes) = manifest {
            write_new(&self.staging.join(MANIFEST), &bytes)?;
        }
        let created = create_parents(&self.target)?;
        std::fs::rename(&self.staging, &self.target).inspect_err(|_| remove_empty(&created))
    }

    /// Into an existing folder: old files aside, new files in, old files removed; undone on any error.
    fn exchange(&mut self, manifest: Option<Vec<u8>>, old: &[String]) -> Result<()> {
        let mut moving = self.names.clone();
        if let Some(bytes) = &manifest {
            write_new(&self.staging.join(MANIFEST), bytes).map_err(|e| self.io_error(MANIFEST, e))?;
            moving.push(MANIFEST.to_string());
        }
        let journal = serde_json::json!({ "target": absolute(&self.target), "files": moving });
        write_new(&self.staging.join(JOURNAL), journal.to_string().as_bytes())
            .map_err(|e| self.io_error(JOURNAL, e))?;
        for name in &self.names {
            self.check(name)?;
        }
        let result = self.move_all(&moving, old);
        if result.is_err() {
            roll_back(&self.staging, &self.target, &moving);
            return result;
        }
        let _ = write_new(&self.staging.join(DONE), b"");
        remove_tree(&self.staging);
        for name in old {
            let mut dir = Path::new(name).parent();
            while let Some(d) = dir.filter(|d| !d.as_os_str().is_empty()) {
                let _ = std::fs::remove_dir(self.target.join(d));
                dir = d.parent();
            }
        }
        Ok(())
    }

    fn move_all(&self, moving: &[String], old: &[String]) -> Result<()> {
        let replaced = self.staging.join(REPLACED);
        for name in moving.iter().chain(old) {
            let from = self.target.join(name);
            let Ok(meta) = std::fs::symlink_metadata(&from) else { continue };
            let is_ours = meta.is_file() || name == MANIFEST && !meta.is_dir();
            if !is_ours || (old.contains(name) && inputs::read_as(&from).is_some()) {
                continue;
            }
            let to = replaced.join(name);
            create_parents(&to)
                .and_then(|_| std::fs::rename(&from, &to))
                .map_err(|e| self.io_error(name, e))?;
        }
        for (k, name) in moving.iter().enumerate() {
            #[cfg(test)]
            if tests::FAIL_AT.with(|f| f.get()) == Some(k) {
                return Err(self.io_error(name, std::io::Error::other("injected failure")));
            }
            #[cfg(not(test))]
            let _ = k;
            let to = self.target.join(name);
            create_parents(&to)
                .and_then(|_| std::fs::rename(self.staging.join(name), &to))
                .map_err(|e| self.io_error(name, e))?;
        }
        Ok(())
    }

    fn io_error(&self, name: &str, e: std::io::Error) -> Error {
        Error::new(ErrorKind::Io, format!("cannot write {}: {e}", self.target.join(name).display()))
    }
}

impl Drop for OutputSet {
    fn drop(&mut self) {
        if !self.committed {
            live().staging.retain(|s| s != &self.staging);
            remove_tree(&self.staging);
        }
    }
}

/// `HOLLOWFACE_TEST_WRITE_DELAY_MS`, for the tests of interrupted runs: a pause after each staged file, so
/// that a signal can be sent while a set is half staged.
fn pause_for_tests() {
    static DELAY: std::sync::OnceLock<Option<u64>> = std::sync::OnceLock::new();
    let delay = DELAY.get_or_init(|| std::env::var("HOLLOWFACE_TEST_WRITE_DELAY_MS").ok()?.parse().ok());
    if let Some(ms) = delay {
        std::thread::sleep(std::time::Duration::from_millis(*ms));
    }
}

/// Writes a file that must not exist yet (never through a link).
fn write_new(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let mut file = std::fs::File::create_new(path)?;
    file.write_all(bytes)?;
    file.flush()
}

/// A name inside a set: relative, without `..`, not one of the staging folder's own names.
fn relative(name: &str) -> Result<()> {
    let path = Path::new(name);
    let plain = !name.is_empty() && path.components().all(|c| matches!(c, Component::Normal(_)));
    if plain && ![REPLACED, JOURNAL, DONE].contains(&name) {
        Ok(())
    } else {
        Err(Error::new(ErrorKind::Internal, format!("output name {name:?} is not a plain relative path")))
    }
}

fn not_regular(path: &Path, meta: &std::fs::Metadata, wanted: &str) -> Error {
    let what = kind_of(meta);
    let fix = if meta.file_type().is_symlink() {
        "hollowface does not write through links: remove the link or choose another output path"
    } else {
        "choose another output path"
    };
    Error::new(
        ErrorKind::Io,
        format!("cannot write {}: it exists and is {what}, not a {wanted}; {fix}", path.display()),
    )
}

fn kind_of(meta: &std::fs::Metadata) -> &'static str {
    let t = meta.file_type();
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if t.is_fifo() {
            return "a FIFO";
        } else if t.is_char_device() || t.is_block_device() {
            return "a device";
        } else if t.is_socket() {
            return "a socket";
        }
    }
    if t.is_symlink() {
        "a symbolic link"
    } else if t.is_dir() {
        "a folder"
    } else {
        "a file"
    }
}

fn parent_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

fn absolute(path: &Path) -> String {
    std::path::absolute(path).unwrap_or_else(|_| path.to_path_buf()).display().to_string()
}

/// Where the staging folder goes: the target folder if it exists, else its nearest existing ancestor.
fn home_of(target: &Path) -> Result<PathBuf> {
    let cannot =
        |why: String| Error::new(ErrorKind::Io, format!("cannot write to {}: {why}", target.display()));
    if let Ok(link) = std::fs::symlink_metadata(target) {
        return match std::fs::metadata(target) {
            Ok(m) if m.is_dir() => Ok(target.to_path_buf()),
            Ok(_) => Err(cannot("it exists and is not a folder".into())),
            Err(_) if link.file_type().is_symlink() => Err(cannot(
                "it is a symbolic link to nothing; remove the link or choose another output folder".into(),
            )),
            Err(e) => Err(cannot(e.to_string())),
        };
    }
    let mut home = parent_of(target);
    loop {
        match std::fs::metadata(&home) {
            Ok(m) if m.is_dir() => return Ok(home),
            Ok(_) => return Err(cannot(format!("{} is not a folder", home.display()))),
            Err(_) => home = parent_of(&home),
        }
        if home == Path::new(".") && std::fs::metadata(&home).is_err() {
            return Err(cannot("no existing folder to create it in".into()));
        }
    }
}

/// Creates a fresh, locked staging folder in `home` under an unpredictable name.
fn make_staging(home: &Path) -> std::io::Result<(PathBuf, Option<lock::DirLock>)> {
    use std::hash::{BuildHasher, Hasher};
    loop {
        let mut hasher = std::collections::hash_map::RandomState::new().build_hasher();
        hasher.write_u128(
            std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).unwrap_or_default().as_nanos(),
        );
        let name = format!("{STAGING_PREFIX}{}-{:016x}", std::process::id(), hasher.finish());
        let dir = home.join(name);
        match std::fs::create_dir(&dir) {
            Ok(()) => {
                let lock = lock::DirLock::acquire(&dir, false).ok().flatten();
                return Ok((dir, lock));
            }
            Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists => continue,
            Err(e) => return Err(e),
        }
    }
}

/// Creates the missing folders above `path`; returns them, innermost first.
fn create_parents(path: &Path) -> std::io::Result<Vec<PathBuf>> {
    let Some(parent) = path.parent().filter(|p| !p.as_os_str().is_empty()) else { return Ok(Vec::new()) };
    let missing: Vec<PathBuf> = parent
        .ancestors()
        .take_while(|a| !a.as_os_str().is_empty() && !a.exists())
        .map(Path::to_path_buf)
        .collect();
    std::fs::create_dir_all(parent)?;
    Ok(missing)
}

fn remove_empty(dirs: &[PathBuf]) {
    for d in dirs {
        let _ = std::fs::remove_dir(d);
    }
}

/// Removes a folder and everything in it, never following links (retried once for a file created meanwhile).
fn remove_tree(dir: &Path) {
    if std::fs::remove_dir_all(dir).is_err() {
        let _ = std::fs::remove_dir_all(dir);
    }
}

/// The sets of a folder's manifest; empty when there is none or it cannot be read.
fn read_manifest(dir: &Path) -> BTreeMap<String, Vec<String>> {
    let path = dir.join(MANIFEST);
    let regular = std::fs::symlink_metadata(&path).is_ok_and(|m| m.is_file() && m.len() < 1 << 24);
    let parsed = regular
        .then(|| std::fs::read(&path).ok())
        .flatten()
        .and_then(|b| serde_json::from_slice::<serde_json::Value>(&b).ok());
    let mut sets = BTreeMap::new();
    if let Some(map) = parsed.as_ref().and_then(|v| v["sets"].as_object()) {
        for (key, files) in map {
            let files = files.as_array().into_iter().flatten().filter_map(|f| f.as_str().map(String::from));
            sets.insert(key.clone(), files.collect());
        }
    }
    sets
}

/// Undoes a swap: the new files that were moved in are removed, the old ones moved back.
fn roll_back(staging: &Path, target: &Path, moving: &[String]) {
    for name in moving {
        let new = target.join(name);
        if !staging.join(name).exists() && std::fs::symlink_metadata(&new).is_ok_and(|m| m.is_file()) {
            let _ = std::fs::remove_file(&new);
        }
    }
    let replaced = staging.join(REPLACED);
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        for entry in std::fs::read_dir(replaced.join(&rel)).into_iter().flatten().flatten() {
            let rel = rel.join(entry.file_name());
            if entry.file_type().is_ok_and(|t| t.is_dir()) {
                stack.push(rel);
            } else {
                let to = target.join(&rel);
                let _ = create_parents(&to).and_then(|_| std::fs::rename(replaced.join(&rel), &to));
            }
        }
    }
}

/// Removes the staging folders of dead runs in `home`, undoing a swap that one of them died in.
fn clean_stale(home: &Path) {
    for entry in std::fs::read_dir(home).into_iter().flatten().flatten() {
        let name = entry.file_name();
        let is_staging = name.to_string_lossy().starts_with(STAGING_PREFIX);
        if !is_staging || !entry.file_type().is_ok_and(|t| t.is_dir()) {
            continue;
        }
        let dir = entry.path();
        // A live run holds its staging folder's lock.
        let _stale = match lock::DirLock::acquire(&dir, false) {
            Ok(Some(l)) if l.held() => l,
            _ => continue,
        };
        if dir.join(JOURNAL).exists() && !dir.join(DONE).exists() {
            recover(&dir);
        }
        remove_tree(&dir);
    }
}

/// Undoes the swap a dead run was in the middle of, as its journal describes it.
fn recover(staging: &Path) {
    let Ok(text) = std::fs::read(staging.join(JOURNAL)) else { return };
    let Ok(journal) = serde_json::from_slice::<serde_json::Value>(&text) else { return };
    let Some(target) = journal["target"].as_str().map(PathBuf::from) else { return };
    let files: Vec<String> = journal["files"]
        .as_array()
        .into_iter()
        .flatten()
        .filter_map(|f| f.as_str().map(String::from))
        .collect();
    if files.iter().any(|f| relative(f).is_err() && f != MANIFEST) {
        return;
    }
    let _guard = lock::DirLock::acquire(&target, true);
    roll_back(staging, &target, &files);
}

mod lock {
    //! Advisory locks on folders (`flock` on unix; none elsewhere).
    use std::path::Path;

    /// An open folder, locked exclusively while it lives (when the file system supports locks).
    #[derive(Debug)]
    pub struct DirLock {
        _file: std::fs::File,
        held: bool,
    }

    impl DirLock {
        /// Locks `dir`, waiting for another holder when `wait`; `Ok(None)` when it is held and not waiting.
        pub fn acquire(dir: &Path, wait: bool) -> std::io::Result<Option<DirLock>> {
            let file = std::fs::File::open(dir)?;
            #[cfg(unix)]
            {
                use std::os::unix::io::AsRawFd;
                let op = libc::LOCK_EX | if wait { 0 } else { libc::LOCK_NB };
                loop {
                    // SAFETY: flock on a file descriptor this function owns; no memory is passed.
                    if unsafe { libc::flock(file.as_raw_fd(), op) } == 0 {
                        return Ok(Some(DirLock { _file: file, held: true }));
                    }
                    let e = std::io::Error::last_os_error();
                    match e.raw_os_error() {
                        Some(libc::EINTR) => continue,
                        Some(libc::EWOULDBLOCK) => return Ok(None),
                        // A file system without locks: go on unlocked.
                        _ => return Ok(Some(DirLock { _file: file, held: false })),
                    }
                }
            }
            #[cfg(not(unix))]
            {
                let _ = wait;
                Ok(Some(DirLock { _file: file, held: false }))
            }
        }

        /// Whether the lock is really held (false where the file system has no locks).
        pub fn held(&self) -> bool {
            self.held
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::cell::Cell;

    thread_local! {
        /// Makes the swap fail before moving in the file of this index.
        pub static FAIL_AT: Cell<Option<usize>> = const { Cell::new(None) };
    }

    struct Scratch(PathBuf);

    impl Scratch {
        fn new(name: &str) -> Scratch {
            let dir = std::env::temp_dir().join(format!("hollowface-output-{name}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&dir);
            std::fs::create_dir_all(&dir).unwrap();
            Scratch(dir)
        }
    }

    impl Drop for Scratch {
        fn drop(&mut self) {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }

    /// Every entry below `dir` with its bytes (folders as empty), sorted.
    fn snapshot(dir: &Path) -> Vec<(String, Vec<u8>)> {
        let mut out = Vec::new();
        let mut stack = vec![dir.to_path_buf()];
        while let Some(d) = stack.pop() {
            for e in std::fs::read_dir(&d).unwrap().flatten() {
                let rel = e.path().strip_prefix(dir).unwrap().display().to_string();
                if e.file_type().unwrap().is_dir() {
                    stack.push(e.path());
                    out.push((rel + "/", Vec::new()));
                } else {
                    out.push((rel, std::fs::read(e.path()).unwrap()));
                }
            }
        }
        out.sort();
        out
    }

    fn write_set(target: &Path, key: &str, files: &[(&str, &str)]) -> Result<Vec<PathBuf>> {
        let mut set = OutputSet::folder(target, key)?;
        for (name, text) in files {
            set.write(name, text.as_bytes())?;
        }
        set.commit()
    }

    #[test]
    fn a_new_folder_appears_complete_and_nothing_else_is_left() {
        let s = Scratch::new("new");
        let target = s.0.join("a").join("b");
        let set = {
            let mut set = OutputSet::folder(&target, "t").unwrap();
            set.write("x.txt", b"1").unwrap();
            set.write("sub/y.txt", b"2").unwrap();
            assert!(!target.exists(), "the folder appears only when complete");
            set
        };
        set.commit().unwrap();
        let names: Vec<String> = snapshot(&s.0).into_iter().map(|(n, _)| n).collect();
        assert_eq!(
            names,
            ["a/", "a/b/", "a/b/.hollowface-outputs.json", "a/b/sub/", "a/b/sub/y.txt", "a/b/x.txt"]
        );
    }

    #[test]
    fn a_dropped_set_leaves_nothing() {
        let s = Scratch::new("dropped");
        {
            let mut set = OutputSet::folder(&s.0.join("out"), "t").unwrap();
            set.write("x.txt", b"1").unwrap();
        }
        assert!(snapshot(&s.0).is_empty());
    }

    #[test]
    fn a_rerun_replaces_its_own_set_and_keeps_other_files() {
        let s = Scratch::new("rerun");
        let out = s.0.join("out");
        write_set(&out, "t", &[("a.txt", "old a"), ("page-3.svg", "old 3"), ("sub/c.txt", "old c")]).unwrap();
        std::fs::write(out.join("mine.txt"), "the user's").unwrap();
        write_set(&out, "other", &[("o.txt", "other")]).unwrap();
        write_set(&out, "t", &[("a.txt", "new a")]).unwrap();
        let snap = snapshot(&out);
        let names: Vec<&str> = snap.iter().map(|(n, _)| n.as_str()).collect();
        assert_eq!(names, [".hollowface-outputs.json", "a.txt", "mine.txt", "o.txt"]);
        assert_eq!(std::fs::read_to_string(out.join("a.txt")).unwrap(), "new a");
        let sets = read_manifest(&out);
        assert_eq!(sets["t"], ["a.txt"]);
        assert_eq!(sets["other"], ["o.txt"]);
    }

    #[test]
    fn a_failed_swap_leaves_the_earlier_set_exactly() {
        let s = Scratch::new("failed");
        let out = s.0.join("out");
        write_set(&out, "t", &[("a.txt", "old a"), ("b.txt", "old b"), ("c.txt", "old c")]).unwrap();
        let before = snapshot(&out);
        for k in 0..4 {
            FAIL_AT.with(|f| f.set(Some(k)));
            let err = write_set(&out, "t", &[("a.txt", "new a"), ("b.txt", "new b"), ("d.txt", "new d")]);
            FAIL_AT.with(|f| f.set(None));
            assert!(err.unwrap_err().to_string().contains("injected failure"));
            assert_eq!(snapshot(&out), before, "failure before file {k}");
        }
    }

    #[test]
    fn a_dead_runs_half_swap_is_undone_by_the_next_run() {
        let s = Scratch::new("dead");
        let out = s.0.join("out");
        write_set(&out, "t", &[("a.txt", "old a"), ("b.txt", "old b")]).unwrap();
        let before = snapshot(&out);
        // A run that died after moving a.txt aside and its new a.txt in, before b.txt.
        let staging = out.join(format!("{STAGING_PREFIX}1-dead"));
        std::fs::create_dir_all(staging.join(REPLACED)).unwrap();
        std::fs::rename(out.join("a.txt"), staging.join(REPLACED).join("a.txt")).unwrap();
        std::fs::rename(out.join("b.txt"), staging.join(REPLACED).join("b.txt")).unwrap();
        std::fs::write(out.join("a.txt"), "new a").unwrap();
        std::fs::write(staging.join("b.txt"), "new b").unwrap();
        let journal = serde_json::json!({ "target": absolute(&out), "files": ["a.txt", "b.txt"] });
        std::fs::write(staging.join(JOURNAL), journal.to_string()).unwrap();
        clean_stale(&out);
        assert_eq!(snapshot(&out), before);
    }

    #[test]
    fn a_live_staging_folder_is_not_taken_for_a_dead_one() {
        let s = Scratch::new("live");
        let out = s.0.join("out");
        write_set(&out, "t", &[("a.txt", "a")]).unwrap();
        let mut live = OutputSet::folder(&out, "t").unwrap();
        live.write("a.txt", b"b").unwrap();
        clean_stale(&out);
        assert!(live.staging.join("a.txt").exists());
        live.commit().unwrap();
        assert_eq!(std::fs::read_to_string(out.join("a.txt")).unwrap(), "b");
    }

    #[cfg(unix)]
    #[test]
    fn links_and_devices_are_refused_and_left_alone() {
        let s = Scratch::new("links");
        let out = s.0.join("out");
        let victim = s.0.join("victim.txt");
        std::fs::write(&victim, "precious").unwrap();
        std::fs::create_dir_all(&out).unwrap();
        std::os::unix::fs::symlink(&victim, out.join("a.txt")).unwrap();
        std::os::unix::fs::symlink(s.0.join("nowhere"), out.join("b.txt")).unwrap();
        for name in ["a.txt", "b.txt"] {
            let err = write_set(&out, "t", &[(name, "x")]).unwrap_err().to_string();
            assert!(err.contains("symbolic link") && err.contains(name), "{err}");
        }
        assert_eq!(std::fs::read_to_string(&victim).unwrap(), "precious");
        let err = OutputSet::single(Path::new("/dev/null")).unwrap().check("null").unwrap_err().to_string();
        assert!(err.contains("a device"), "{err}");
    }

    #[test]
    fn an_input_is_never_replaced() {
        let s = Scratch::new("input");
        let out = s.0.join("out");
        write_set(&out, "t", &[("mesh.obj", "v 0 0 0")]).unwrap();
        crate::io::fs::read(&out.join("mesh.obj")).unwrap();
        let err = write_set(&out, "t", &[("mesh.obj", "x")]).unwrap_err().to_string();
        assert!(err.contains("inputs"), "{err}");
        // An input that an earlier set listed is kept, not removed with that set.
        write_set(&out, "t", &[("other.obj", "y")]).unwrap();
        assert_eq!(std::fs::read_to_string(out.join("mesh.obj")).unwrap(), "v 0 0 0");
    }
}
