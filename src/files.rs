//! The files a user names. Reading them (scene, OBJ, MTL, textures, probe points): regular files only
//! (after following symlinks), and no larger than a documented cap, so that a FIFO or a
//! character device (`/dev/zero`, a terminal) is refused at once instead of blocking or
//! filling memory. Writing them (images, reports): through a temporary file beside the
//! target that is renamed over it once complete ([`AtomicFile`]), so that a failed or
//! interrupted write never leaves a broken file where the user asked for one, nor the
//! temporary file ([`remove_temporaries_on_signals`]).

use std::io::{self, Read, Write as _};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, MutexGuard};

/// Largest scene file (TOML): 64 MiB.
pub const MAX_SCENE_BYTES: u64 = 64 << 20;
/// Largest OBJ file: 4 GiB.
pub const MAX_OBJ_BYTES: u64 = 4 << 30;
/// Largest MTL file: 64 MiB.
pub const MAX_MTL_BYTES: u64 = 64 << 20;
/// Largest probe points file (CSV): 1 GiB.
pub const MAX_POINTS_BYTES: u64 = 1 << 30;
/// Largest texture file (PNG, JPEG): 256 MiB (a compressed image of the largest accepted
/// size, 2^28 texels, is far smaller unless it is noise).
pub const MAX_TEXTURE_BYTES: u64 = 256 << 20;

/// What kind of non-regular file `meta` describes, for messages.
fn kind(meta: &std::fs::Metadata) -> &'static str {
    use std::os::unix::fs::FileTypeExt;
    let t = meta.file_type();
    if t.is_dir() {
        "a directory"
    } else if t.is_fifo() {
        "a FIFO"
    } else if t.is_char_device() {
        "a character device"
    } else if t.is_block_device() {
        "a block device"
    } else if t.is_socket() {
        "a socket"
    } else {
        "not a plain file"
    }
}

fn refuse(meta: &std::fs::Metadata) -> io::Error {
    io::Error::new(
        io::ErrorKind::InvalidInput,
        format!("{}, not a regular file", kind(meta)),
    )
}

/// The text of the regular file at `path`, at most `cap` bytes. Errors (with messages that
/// name the cause): those of [`read_bytes`], or not UTF-8.
pub fn read_text(path: &Path, cap: u64) -> io::Result<String> {
    String::from_utf8(read_bytes(path, cap)?).map_err(|e| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
}

/// The bytes of the regular file at `path`, at most `cap`. Errors (with messages that name
/// the cause): not a regular file (checked before opening, so a FIFO is never opened, and
/// again on the open file), larger than `cap`, or any I/O error.
pub fn read_bytes(path: &Path, cap: u64) -> io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(refuse(&meta));
    }
    let file = std::fs::File::open(path)?;
    let meta = file.metadata()?;
    if !meta.is_file() {
        return Err(refuse(&meta));
    }
    let too_large = |size: u64| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!("{size} bytes, more than the limit of {cap} bytes"),
        )
    };
    if meta.len() > cap {
        return Err(too_large(meta.len()));
    }
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    // The file may grow while it is read: never read more than the cap.
    file.take(cap + 1).read_to_end(&mut bytes)?;
    if bytes.len() as u64 > cap {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// The temporary files being written. A path is added under the lock in the same critical
/// section that creates its file, and removed under the lock once the file is renamed or
/// removed; so the signal handler, which takes the lock and keeps it until the process is
/// gone, sees every temporary file that exists and no file about to be created.
static WRITING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

/// The registry of temporary files, whatever a panicking holder left in it.
fn writing() -> MutexGuard<'static, Vec<PathBuf>> {
    WRITING.lock().unwrap_or_else(|e| e.into_inner())
}

/// Checks that the file at `path`, if there is one, may be replaced: an existing regular file
/// must be writable, as `cp` requires. Refused (`PermissionDenied`): a file with no write
/// bit in its mode ([`std::fs::Permissions::readonly`], mode 444 and the like), even for root,
/// who could write it (a file made read-only is taken as one its owner wants kept); and a
/// file the user may not open for writing (someone else's file in a folder the user may
/// write in, which the rename would otherwise replace). A missing file, or anything but a
/// regular file, is left to the write itself.
pub fn check_replaceable(path: &Path) -> io::Result<()> {
    let Ok(meta) = std::fs::metadata(path) else {
        return Ok(());
    };
    if !meta.is_file() {
        return Ok(());
    }
    if meta.permissions().readonly() {
        use std::os::unix::fs::PermissionsExt;
        return Err(io::Error::new(
            io::ErrorKind::PermissionDenied,
            format!(
                "the file is read-only (mode {:o}) and is not replaced",
                meta.permissions().mode() & 0o7777
            ),
        ));
    }
    // Opening for writing (without truncating) changes nothing but asks the permission.
    match std::fs::OpenOptions::new().write(true).open(path) {
        Err(e) if e.kind() == io::ErrorKind::PermissionDenied => Err(io::Error::new(
            io::ErrorKind::PermissionDenied,
            format!("the file is read-only for this user ({e}) and is not replaced"),
        )),
        _ => Ok(()),
    }
}

/// A file being written in place of `path`: a temporary file beside it (hidden, named
/// `.NAME.penumbra-PID.RANDOM.tmp`, so that one left behind by SIGKILL is recognisable as
/// ours), renamed over `path` by [`AtomicFile::commit`] and removed if dropped before. Until
/// the commit, any old file at `path` is untouched. An old file that may not be replaced
/// ([`check_replaceable`]: read-only) is refused at [`AtomicFile::create`]; one that may is
/// replaced by a file of the same mode.
pub struct AtomicFile {
    /// None once committed or discarded.
    tmp: Option<tempfile::NamedTempFile>,
    path: PathBuf,
}

impl AtomicFile {
    /// Creates the temporary file for `path` in its folder (the current folder when `path`
    /// has none), with the mode of the file at `path` if there is one. Errors: the file at
    /// `path` is read-only ([`check_replaceable`]), the folder does not exist or no file can
    /// be created in it.
    pub fn create(path: &Path) -> io::Result<AtomicFile> {
        check_replaceable(path)?;
        let old_mode = std::fs::metadata(path)
            .ok()
            .filter(std::fs::Metadata::is_file)
            .map(|m| m.permissions());
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let prefix = format!(".{name}.penumbra-{}.", std::process::id());
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        // tempfile's default mode is 0600; the file becomes the user's output, so it gets
        // the mode any created file gets (0666 less the umask), as `File::create` gives, or
        // the mode of the file it replaces (set below, past the umask), as `cp` keeps it.
        let mode = <std::fs::Permissions as std::os::unix::fs::PermissionsExt>::from_mode(0o666);
        let mut registry = writing();
        let tmp = tempfile::Builder::new()
            .prefix(&prefix)
            .suffix(".tmp")
            .permissions(mode)
            .tempfile_in(dir)?;
        registry.push(tmp.path().to_path_buf());
        if let Some(mode) = old_mode {
            // Dropped on failure, the temporary file is removed (under the lock).
            let mut f = AtomicFile {
                tmp: Some(tmp),
                path: path.to_path_buf(),
            };
            drop(registry);
            f.file().set_permissions(mode)?;
            return Ok(f);
        }
        Ok(AtomicFile {
            tmp: Some(tmp),
            path: path.to_path_buf(),
        })
    }

    /// The temporary file, to write to (errors of its own, such as EFBIG and ENOSPC, come
    /// back as they are).
    pub fn file(&mut self) -> &mut std::fs::File {
        self.tmp
            .as_mut()
            .map(tempfile::NamedTempFile::as_file_mut)
            .expect("an AtomicFile holds its temporary file until it is consumed")
    }

    /// Renames the temporary file over the target: the error is the rename's, and the
    /// temporary file is removed when it fails.
    pub fn commit(mut self) -> io::Result<()> {
        let Some(tmp) = self.tmp.take() else {
            return Ok(());
        };
        let mut registry = writing();
        let at = tmp.path().to_path_buf();
        // A failed persist hands the file back inside the error: dropping it, under the
        // lock, removes it.
        let r = tmp.persist(&self.path).map(drop).map_err(|e| e.error);
        registry.retain(|p| *p != at);
        r
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        if let Some(tmp) = self.tmp.take() {
            let mut registry = writing();
            let at = tmp.path().to_path_buf();
            let _ = tmp.close();
            registry.retain(|p| *p != at);
        }
    }
}

/// Writes `data` to `path` whole or not at all, through an [`AtomicFile`].
pub fn write_atomic(path: &Path, data: &[u8]) -> io::Result<()> {
    let mut f = AtomicFile::create(path)?;
    f.file().write_all(data)?;
    f.commit()
}

/// The signals whose default action ends the process and that [`remove_temporaries_on_signals`]
/// catches: hangup, interrupt, quit, termination, the alarms (real, virtual, profiling), the
/// CPU-time limit (`ulimit -t`) and the two user signals. SIGKILL and SIGSTOP cannot be
/// caught; SIGPIPE is ignored by every Rust program (a write to a closed pipe returns EPIPE
/// instead, see `stdio`), so it never ends the process; SIGXFSZ is handled apart; the fault
/// signals (SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGABRT) come from a bug, not from outside.
pub const FATAL_SIGNALS: [i32; 10] = {
    use signal_hook::consts::*;
    [
        SIGHUP, SIGINT, SIGQUIT, SIGTERM, SIGALRM, SIGVTALRM, SIGPROF, SIGXCPU, SIGUSR1, SIGUSR2,
    ]
};

/// Makes each of the [`FATAL_SIGNALS`] (SIGINT, SIGTERM, SIGHUP, SIGQUIT, SIGALRM, SIGXCPU,
/// ...) remove the temporary files of the writes under way before the process dies of the
/// signal as it would have (so the shell sees 128 + the signal's number as usual: 130 for
/// SIGINT, 143 for SIGTERM, 129 for SIGHUP), and SIGXFSZ (a write past the file-size limit,
/// `ulimit -f`) fail the write with EFBIG instead of killing the process, so that the
/// write's error path removes the file and reports it (exit 2). Called once by the CLI
/// before any work; the signals are watched by a thread of their own.
pub fn remove_temporaries_on_signals() -> io::Result<()> {
    use signal_hook::consts::SIGXFSZ;
    let mut watched = FATAL_SIGNALS.to_vec();
    watched.push(SIGXFSZ);
    let mut signals = signal_hook::iterator::Signals::new(watched)?;
    std::thread::Builder::new()
        .name("signals".into())
        .spawn(move || {
            for sig in signals.forever() {
                if sig == SIGXFSZ {
                    // The write that exceeded the limit returns EFBIG and cleans up itself.
                    continue;
                }
                // The lock is held until the process is gone: no new temporary file appears.
                let registry = writing();
                for tmp in registry.iter() {
                    let _ = std::fs::remove_file(tmp);
                }
                if signal_hook::low_level::emulate_default_handler(sig).is_err() {
                    std::process::exit(128 + sig);
                }
            }
        })?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn regular_files_within_the_cap_are_read() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.txt");
        std::fs::write(&p, "hello").unwrap();
        assert_eq!(read_text(&p, 5).unwrap(), "hello");
        let e = read_text(&p, 4).unwrap_err().to_string();
        assert!(e.contains("5 bytes") && e.contains("limit of 4"), "{e}");
    }

    #[test]
    fn devices_and_directories_are_refused() {
        let e = read_text(Path::new("/dev/zero"), 10)
            .unwrap_err()
            .to_string();
        assert!(e.contains("character device"), "{e}");
        let dir = tempfile::tempdir().unwrap();
        let e = read_text(dir.path(), 10).unwrap_err().to_string();
        assert!(e.contains("directory"), "{e}");
    }

    fn names(dir: &Path) -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    /// A folder holding `name` with the text `old`, and a write of `data` to it under way.
    fn write_under_way(name: &str, data: &[u8]) -> (tempfile::TempDir, PathBuf, AtomicFile) {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join(name);
        std::fs::write(&p, "old").unwrap();
        let mut f = AtomicFile::create(&p).unwrap();
        f.file().write_all(data).unwrap();
        (dir, p, f)
    }

    #[test]
    fn an_atomic_write_replaces_the_file_whole() {
        let (dir, p, f) = write_under_way("out.csv", b"new");
        // Until the commit the old file is untouched and the temporary one is hidden beside
        // it, named after the target and this process, and registered for the signals.
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        let tmp = names(dir.path());
        assert_eq!(tmp.len(), 2, "{tmp:?}");
        let prefix = format!(".out.csv.penumbra-{}.", std::process::id());
        assert!(
            tmp[0].starts_with(&prefix) && tmp[0].ends_with(".tmp"),
            "{tmp:?}"
        );
        assert!(writing().contains(&dir.path().join(&tmp[0])));
        f.commit().unwrap();
        assert_eq!(std::fs::read(&p).unwrap(), b"new");
        assert_eq!(names(dir.path()), ["out.csv"]);
        assert!(!writing().iter().any(|t| t.starts_with(dir.path())));
        // The mode is that of any created file (0666 less the umask), not tempfile's 0600.
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        let plain = dir.path().join("plain");
        std::fs::write(&plain, "").unwrap();
        assert_eq!(
            mode,
            std::fs::metadata(&plain).unwrap().permissions().mode() & 0o777
        );
    }

    #[test]
    fn a_dropped_or_failed_write_leaves_nothing() {
        let (dir, p, f) = write_under_way("img.png", b"partial");
        drop(f);
        assert_eq!(names(dir.path()), ["img.png"]);
        assert_eq!(std::fs::read(&p).unwrap(), b"old");
        assert!(!writing().iter().any(|t| t.starts_with(dir.path())));
        // A rename over a folder fails: the error is the rename's and the file is removed.
        let sub = dir.path().join("sub");
        std::fs::create_dir(&sub).unwrap();
        std::fs::write(sub.join("x"), "").unwrap();
        assert!(write_atomic(&sub, b"data").is_err());
        assert_eq!(names(dir.path()), ["img.png", "sub"]);
        // No folder, no file.
        let e = write_atomic(&dir.path().join("no/such/file"), b"").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::NotFound, "{e}");
    }

    #[test]
    fn a_replaced_file_keeps_its_mode_and_a_read_only_one_is_refused() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("report.html");
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o7777;
        std::fs::write(&p, "old").unwrap();
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o600)).unwrap();
        write_atomic(&p, b"new").unwrap();
        assert_eq!(
            (std::fs::read(&p).unwrap(), mode(&p)),
            (b"new".to_vec(), 0o600)
        );
        std::fs::set_permissions(&p, std::fs::Permissions::from_mode(0o444)).unwrap();
        let e = write_atomic(&p, b"newer").unwrap_err();
        assert_eq!(e.kind(), io::ErrorKind::PermissionDenied, "{e}");
        assert!(e.to_string().contains("read-only (mode 444)"), "{e}");
        assert_eq!(
            (std::fs::read(&p).unwrap(), mode(&p)),
            (b"new".to_vec(), 0o444)
        );
        assert_eq!(names(dir.path()), ["report.html"]);
    }
}
