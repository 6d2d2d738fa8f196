//! The edited file on disk: read whole, and written so that a reader (or a crash) only
//! ever sees the old text or the new one.

use std::io::Write;
use std::path::{Path, PathBuf};

/// The file's text as last read or written.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Disk {
    pub text: String,
}

/// Reads the file.
pub fn read(path: &Path) -> Result<Disk, String> {
    std::fs::read_to_string(path)
        .map(|text| Disk { text })
        .map_err(|e| format!("cannot read `{}`: {e}", path.display()))
}

/// Writes `text` to `path` atomically: into a new file beside it (with the old file's
/// permissions), flushed to the disk, then renamed over it. A crash at any moment leaves
/// the old file or the new one, never a mixture.
pub fn write_atomically(path: &Path, text: &str) -> Result<(), String> {
    let fail = |e: std::io::Error| format!("cannot write `{}`: {e}", path.display());
    let temp = temp_path(path);
    let result = (|| {
        let mut f = std::fs::File::create(&temp)?;
        if let Ok(meta) = std::fs::metadata(path) {
            f.set_permissions(meta.permissions())?;
        }
        f.write_all(text.as_bytes())?;
        f.sync_all()?;
        std::fs::rename(&temp, path)
    })();
    if result.is_err() {
        let _ = std::fs::remove_file(&temp);
    }
    result.map_err(fail)
}

/// A name beside `path` for the file being written, unique to this process.
fn temp_path(path: &Path) -> PathBuf {
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    path.with_file_name(format!(".{name}.tcasm-edit-{}", std::process::id()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn an_atomic_write_replaces_the_text_and_leaves_no_temporary_file() {
        let dir = std::env::temp_dir().join(format!("tcasm-files-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("a temporary folder");
        let file = dir.join("t.tc");
        std::fs::write(&file, "old\n").expect("written");
        write_atomically(&file, "new\n").expect("saved");
        assert_eq!(read(&file).expect("read").text, "new\n");
        let names: Vec<_> = std::fs::read_dir(&dir).expect("listed").filter_map(|e| e.ok()).collect();
        assert_eq!(names.len(), 1, "only the file remains");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
