//! Reading the files a user names (scene, OBJ, MTL, probe points): regular files only
//! (after following symlinks), and no larger than a documented cap, so that a FIFO or a
//! character device (`/dev/zero`, a terminal) is refused at once instead of blocking or
//! filling memory.

use std::io::{self, Read};
use std::path::Path;

/// Largest scene file (TOML): 64 MiB.
pub const MAX_SCENE_BYTES: u64 = 64 << 20;
/// Largest OBJ file: 4 GiB.
pub const MAX_OBJ_BYTES: u64 = 4 << 30;
/// Largest MTL file: 64 MiB.
pub const MAX_MTL_BYTES: u64 = 64 << 20;
/// Largest probe points file (CSV): 1 GiB.
pub const MAX_POINTS_BYTES: u64 = 1 << 30;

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
/// name the cause): not a regular file (checked before opening, so a FIFO is never opened,
/// and again on the open file), larger than `cap`, not UTF-8, or any I/O error.
pub fn read_text(path: &Path, cap: u64) -> io::Result<String> {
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
    String::from_utf8(bytes).map_err(|e| {
        io::Error::new(
            io::ErrorKind::InvalidData,
            format!(
                "not UTF-8 text (invalid byte at offset {})",
                e.utf8_error().valid_up_to()
            ),
        )
    })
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
}
