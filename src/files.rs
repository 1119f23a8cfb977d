//! File input and output: every file basecal reads or writes goes through
//! here.
//!
//! - Reads are bounded: an input must be a regular file (checked with
//!   `stat`, which does not block, before `open`, so a FIFO with no writer
//!   or a device is refused at once) and at most the cap of its kind
//!   ([`Input::max_bytes`]); the read stops one byte past the cap.
//! - Writes are atomic: the output is written to a temporary file in the
//!   same folder (`.NAME.tmp-PID-N`), flushed and synced, then moved into
//!   place ([`AtomicFile`]). Without `overwrite` the move cannot replace a
//!   file (a hard link, which fails if the name exists); with it, a rename
//!   replaces the old file in one step. On any failure the temporary file is
//!   removed and the old file is untouched.
//! - Outputs written as they are made (a sweep's rows, as its trials
//!   finish) go to `NAME.partial` ([`PartialFile`]), which is renamed to
//!   `NAME` once complete: an interrupted process leaves the partial file.
//! - The check of a command's outputs before its work is
//!   [`crate::output`].

use std::fs::{File, Metadata};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use crate::error::{Error, Result};

/// What an input file is: sets its size cap and its name in messages.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Input {
    /// A scene TOML (at most 1000 contacts; the shipped scenes are at most 6.4 kB).
    Scene,
    /// A `basecal/readings@1` JSON file (at most 100000 contacts; as `run`
    /// writes them, with their `meta`, about 1.35 kB each).
    Readings,
    /// A sweep's results CSV, read by `merge` (300 to 540 bytes a row).
    SweepCsv,
    /// A URDF file (meshes live in separate files; the shipped URDFs are at most 6.5 kB).
    Urdf,
    /// A UR kinematics file (`default_kinematics.yaml` layout; a real one is about 1 kB).
    UrKinematics,
}

impl Input {
    /// The largest file of this kind that is read, bytes.
    pub const fn max_bytes(self) -> u64 {
        match self {
            Input::Scene => 4 << 20,
            Input::Readings => 256 << 20,
            Input::SweepCsv => 1 << 30,
            Input::Urdf => 64 << 20,
            Input::UrKinematics => 64 << 10,
        }
    }

    /// The kind's name in messages ("a scene", "a URDF").
    pub const fn noun(self) -> &'static str {
        match self {
            Input::Scene => "a scene",
            Input::Readings => "a readings file",
            Input::SweepCsv => "a results CSV",
            Input::Urdf => "a URDF",
            Input::UrKinematics => "a UR kinematics file",
        }
    }

    fn error(self, path: &Path, message: String) -> Error {
        match self {
            Input::Urdf => Error::Urdf {
                path: path.to_path_buf(),
                message,
            },
            _ => Error::invalid(path, "", message),
        }
    }
}

/// What a file that is not a regular file is, for messages.
pub(crate) fn special_kind(metadata: &Metadata) -> Option<&'static str> {
    let kind = metadata.file_type();
    if kind.is_file() {
        return None;
    }
    if kind.is_dir() {
        return Some("a folder");
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        if kind.is_fifo() {
            return Some("a named pipe (FIFO)");
        }
        if kind.is_char_device() {
            return Some("a character device");
        }
        if kind.is_block_device() {
            return Some("a block device");
        }
        if kind.is_socket() {
            return Some("a socket");
        }
    }
    Some("not a regular file")
}

/// `"is a named pipe (FIFO), not a regular file"` and the like.
pub(crate) fn not_regular(kind: &str) -> String {
    if kind == "not a regular file" {
        "is not a regular file".to_string()
    } else {
        format!("is {kind}, not a regular file")
    }
}

/// Reads an input file as UTF-8 text: a regular file of at most
/// [`Input::max_bytes`] bytes (checked before it is opened, and again
/// while reading, for a file that grows).
pub fn read_text(path: &Path, kind: Input) -> Result<String> {
    let io = |error| Error::Io {
        path: path.to_path_buf(),
        error,
    };
    let cap = kind.max_bytes();
    let too_large = || {
        kind.error(
            path,
            format!("larger than {} MiB: not {} basecal reads", cap >> 20, kind.noun()),
        )
    };
    // `metadata` (stat) does not open the file: it cannot block on a FIFO.
    let metadata = std::fs::metadata(path).map_err(io)?;
    if let Some(special) = special_kind(&metadata) {
        return Err(kind.error(
            path,
            format!("{}: basecal reads only regular files", not_regular(special)),
        ));
    }
    if metadata.len() > cap {
        return Err(too_large());
    }
    let file = File::open(path).map_err(io)?;
    // The name may have been swapped between the stat and the open.
    let opened = file.metadata().map_err(io)?;
    if let Some(special) = special_kind(&opened) {
        return Err(kind.error(
            path,
            format!("{}: basecal reads only regular files", not_regular(special)),
        ));
    }
    let mut text = String::new();
    file.take(cap + 1).read_to_string(&mut text).map_err(io)?;
    if text.len() as u64 > cap {
        return Err(too_large());
    }
    Ok(text)
}

/// The folder a path names a file in (`.` for a bare name).
pub(crate) fn folder_of(path: &Path) -> &Path {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
}

/// Temporary files made by this process (part of their names).
static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Attempts at a fresh temporary name before giving up.
const MAX_TEMP_ATTEMPTS: usize = 100;

/// An output being written: a temporary file beside the target, moved into
/// place by [`AtomicFile::commit`]; dropped without a commit, it is removed
/// and the target is left as it was.
#[derive(Debug)]
pub struct AtomicFile {
    /// The temporary file (`.NAME.tmp-PID-N` in the target's folder).
    temp: PathBuf,
    /// The output's path.
    target: PathBuf,
    /// The open temporary file (`None` once committed).
    file: Option<File>,
    /// Whether the commit may replace an existing target.
    overwrite: bool,
}

impl AtomicFile {
    /// Creates the temporary file for `target` in its folder; an existing
    /// `target` is an error unless `overwrite` (checked again at the commit).
    pub fn create(target: &Path, overwrite: bool) -> Result<AtomicFile> {
        if !overwrite && std::fs::symlink_metadata(target).is_ok() {
            return Err(Error::file_exists(target));
        }
        let name = target
            .file_name()
            .ok_or_else(|| Error::invalid(target, "", "names a folder: give the output's file name"))?;
        let folder = folder_of(target);
        let mut last_error = None;
        for _ in 0..MAX_TEMP_ATTEMPTS {
            let n = TEMP_COUNTER.fetch_add(1, Ordering::Relaxed);
            let mut temp_name = std::ffi::OsString::from(".");
            temp_name.push(name);
            temp_name.push(format!(".tmp-{}-{n}", std::process::id()));
            let temp = folder.join(temp_name);
            match std::fs::OpenOptions::new().write(true).create_new(true).open(&temp) {
                Ok(file) => {
                    return Ok(AtomicFile {
                        temp,
                        target: target.to_path_buf(),
                        file: Some(file),
                        overwrite,
                    });
                }
                Err(error) if error.kind() == std::io::ErrorKind::AlreadyExists => last_error = Some(error),
                Err(error) => {
                    return Err(Error::Io {
                        path: target.to_path_buf(),
                        error,
                    });
                }
            }
        }
        Err(Error::Io {
            path: target.to_path_buf(),
            error: last_error.unwrap_or_else(|| std::io::Error::other("no free temporary file name")),
        })
    }

    /// The output's path.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// The temporary file's path.
    pub fn temp_path(&self) -> &Path {
        &self.temp
    }

    fn io_error(&self, error: std::io::Error) -> Error {
        Error::Io {
            path: self.target.clone(),
            error,
        }
    }

    /// Flushes and syncs the temporary file and moves it into place: with
    /// `overwrite` by a rename (an old file is replaced in one step, its
    /// permissions kept); without, by a hard link, which fails if the target
    /// exists (so a file made meanwhile is not replaced either), then the
    /// temporary name is removed. Where hard links are not supported it
    /// checks that the target is absent and renames. On failure the
    /// temporary file is removed and the target is untouched.
    pub fn commit(mut self) -> Result<()> {
        let Some(mut file) = self.file.take() else {
            return Err(self.io_error(std::io::Error::other("already committed")));
        };
        file.flush().map_err(|e| self.io_error(e))?;
        if self.overwrite
            && let Ok(old) = std::fs::metadata(&self.target)
        {
            // Best effort: a failure leaves the default permissions.
            let _ = file.set_permissions(old.permissions());
        }
        file.sync_all().map_err(|e| self.io_error(e))?;
        drop(file);
        if self.overwrite {
            std::fs::rename(&self.temp, &self.target).map_err(|e| self.io_error(e))?;
        } else {
            match std::fs::hard_link(&self.temp, &self.target) {
                Ok(()) => {
                    // The output is in place; a temporary name that cannot be
                    // removed is only a hidden extra link.
                    let _ = std::fs::remove_file(&self.temp);
                }
                Err(error) if error.kind() == std::io::ErrorKind::AlreadyExists => {
                    return Err(Error::file_exists(&self.target));
                }
                Err(_) => {
                    // No hard links here (some FUSE or FAT file systems).
                    if std::fs::symlink_metadata(&self.target).is_ok() {
                        return Err(Error::file_exists(&self.target));
                    }
                    std::fs::rename(&self.temp, &self.target).map_err(|e| self.io_error(e))?;
                }
            }
        }
        // The rename is durable once the folder is synced (best effort: not
        // every platform lets a folder be opened).
        if let Ok(folder) = File::open(folder_of(&self.target)) {
            let _ = folder.sync_all();
        }
        // Nothing left for `drop` to remove.
        self.temp = PathBuf::new();
        Ok(())
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match &mut self.file {
            Some(file) => file.write(buf),
            None => Err(std::io::Error::other("the file is already committed")),
        }
    }

    fn flush(&mut self) -> std::io::Result<()> {
        match &mut self.file {
            Some(file) => file.flush(),
            None => Ok(()),
        }
    }
}

/// Seeking within the temporary file (the MCAP writer goes back to fill in
/// its section lengths).
impl std::io::Seek for AtomicFile {
    fn seek(&mut self, position: std::io::SeekFrom) -> std::io::Result<u64> {
        match &mut self.file {
            Some(file) => file.seek(position),
            None => Err(std::io::Error::other("the file is already committed")),
        }
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        drop(self.file.take());
        if !self.temp.as_os_str().is_empty() {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Writes `bytes` to `path` atomically (see [`AtomicFile`]); an existing
/// file is an error unless `overwrite`.
pub fn write_atomic(path: &Path, bytes: &[u8], overwrite: bool) -> Result<()> {
    write_atomic_with(path, overwrite, |file| file.write_all(bytes))
}

/// Writes `path` atomically with `write` (see [`AtomicFile`]); an error from
/// `write` removes the temporary file and leaves an old file as it was.
pub fn write_atomic_with(
    path: &Path,
    overwrite: bool,
    write: impl FnOnce(&mut AtomicFile) -> std::io::Result<()>,
) -> Result<()> {
    let mut file = AtomicFile::create(path, overwrite)?;
    write(&mut file).map_err(|error| Error::Io {
        path: path.to_path_buf(),
        error,
    })?;
    file.commit()
}

/// The name of an output's partial file: `NAME.partial` beside it.
pub fn partial_path(target: &Path) -> PathBuf {
    let mut name = target.as_os_str().to_os_string();
    name.push(".partial");
    PathBuf::from(name)
}

/// An output written as its parts finish (a sweep's rows): appended to
/// `NAME.partial` ([`partial_path`]), each part written in one `write` and
/// so in the file when the call returns, whatever happens to the process
/// after. [`PartialFile::finish`] then makes the partial file the output:
/// it is replaced by the final content (atomically, as [`AtomicFile`]
/// writes) and renamed into place. An interrupted process leaves
/// `NAME.partial`, never a short `NAME`.
#[derive(Debug)]
pub struct PartialFile {
    /// `NAME.partial`.
    path: PathBuf,
    /// `NAME`.
    target: PathBuf,
    /// The partial file, open for appending.
    file: File,
}

impl PartialFile {
    /// Starts `target`'s partial file with `header`: a new file, or with
    /// `overwrite` an existing partial file emptied first.
    pub fn create(target: &Path, header: &[u8], overwrite: bool) -> Result<PartialFile> {
        let path = partial_path(target);
        let mut options = std::fs::OpenOptions::new();
        options.write(true);
        if overwrite {
            options.create(true).truncate(true);
        } else {
            options.create_new(true);
        }
        let file = options.open(&path).map_err(|error| {
            if error.kind() == std::io::ErrorKind::AlreadyExists {
                Error::file_exists(&path)
            } else {
                Error::Io {
                    path: path.clone(),
                    error,
                }
            }
        })?;
        let partial = PartialFile {
            path,
            target: target.to_path_buf(),
            file,
        };
        partial.append(header)?;
        Ok(partial)
    }

    /// Continues `target`'s existing partial file after its first
    /// `keep_bytes` bytes (what is past them, a line cut off when the
    /// process that wrote it stopped, is removed).
    pub fn resume(target: &Path, keep_bytes: u64) -> Result<PartialFile> {
        let path = partial_path(target);
        let io = |error| Error::Io {
            path: path.clone(),
            error,
        };
        let file = std::fs::OpenOptions::new().write(true).open(&path).map_err(io)?;
        file.set_len(keep_bytes).map_err(io)?;
        let mut partial = PartialFile {
            path: path.clone(),
            target: target.to_path_buf(),
            file,
        };
        std::io::Seek::seek(&mut partial.file, std::io::SeekFrom::End(0)).map_err(io)?;
        Ok(partial)
    }

    /// The partial file's path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Appends `bytes` (one part, e.g. one CSV line) to the partial file.
    pub fn append(&self, bytes: &[u8]) -> Result<()> {
        (&self.file).write_all(bytes).map_err(|error| Error::Io {
            path: self.path.clone(),
            error,
        })
    }

    /// Makes the output: the partial file's content replaced by `content`
    /// (the parts in their final order) in one step, then the partial file
    /// renamed to the target — without `overwrite` by a hard link, which
    /// fails if the target exists, and the partial name removed.
    pub fn finish(self, content: &[u8], overwrite: bool) -> Result<()> {
        let PartialFile { path, target, file } = self;
        drop(file);
        write_atomic(&path, content, true)?;
        let io = |error| Error::Io {
            path: target.clone(),
            error,
        };
        if overwrite {
            std::fs::rename(&path, &target).map_err(io)?;
        } else {
            match std::fs::hard_link(&path, &target) {
                Ok(()) => std::fs::remove_file(&path).map_err(|error| Error::Io {
                    path: path.clone(),
                    error,
                })?,
                Err(error) if error.kind() == std::io::ErrorKind::AlreadyExists => {
                    return Err(Error::file_exists(&target));
                }
                Err(_) => {
                    if std::fs::symlink_metadata(&target).is_ok() {
                        return Err(Error::file_exists(&target));
                    }
                    std::fs::rename(&path, &target).map_err(io)?;
                }
            }
        }
        if let Ok(folder) = File::open(folder_of(&target)) {
            let _ = folder.sync_all();
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names_in(folder: &Path) -> Vec<String> {
        let mut names: Vec<String> = std::fs::read_dir(folder)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        names.sort();
        names
    }

    #[test]
    fn a_failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        std::fs::write(&path, "old\n").unwrap();
        let error = write_atomic_with(&path, true, |file| {
            file.write_all(b"half of the new")?;
            Err(std::io::Error::new(std::io::ErrorKind::StorageFull, "disk full"))
        })
        .unwrap_err()
        .to_string();
        assert!(error.contains("out.csv") && error.contains("disk full"), "{error}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old\n");
        assert_eq!(names_in(dir.path()), ["out.csv"]);
    }

    #[test]
    fn without_overwrite_an_existing_file_is_kept() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        std::fs::write(&path, "old\n").unwrap();
        let error = write_atomic(&path, b"new\n", false).unwrap_err().to_string();
        assert!(error.contains("file exists"), "{error}");
        // A file made between the create and the commit is kept too.
        let other = dir.path().join("late.csv");
        let mut file = AtomicFile::create(&other, false).unwrap();
        file.write_all(b"new\n").unwrap();
        std::fs::write(&other, "late\n").unwrap();
        let error = file.commit().unwrap_err().to_string();
        assert!(error.contains("file exists"), "{error}");
        assert_eq!(std::fs::read_to_string(&other).unwrap(), "late\n");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old\n");
        assert_eq!(names_in(dir.path()), ["late.csv", "out.csv"]);
    }

    #[test]
    fn overwrite_replaces_in_one_step_and_keeps_permissions() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        std::fs::write(&path, "old\n").unwrap();
        std::fs::set_permissions(&path, std::fs::Permissions::from_mode(0o640)).unwrap();
        write_atomic(&path, b"new\n", true).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "new\n");
        let mode = std::fs::metadata(&path).unwrap().permissions().mode() & 0o777;
        assert_eq!(mode, 0o640);
        assert_eq!(names_in(dir.path()), ["out.csv"]);
        write_atomic(&dir.path().join("new.csv"), b"x", false).unwrap();
        assert_eq!(names_in(dir.path()), ["new.csv", "out.csv"]);
    }

    #[test]
    fn a_partial_file_becomes_the_output_only_when_finished() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("rows.csv");
        let partial = PartialFile::create(&path, b"h\n", false).unwrap();
        partial.append(b"2\n").unwrap();
        partial.append(b"1\n").unwrap();
        assert_eq!(names_in(dir.path()), ["rows.csv.partial"]);
        assert_eq!(std::fs::read_to_string(partial.path()).unwrap(), "h\n2\n1\n");
        // A second writer of the same partial file is refused.
        let error = PartialFile::create(&path, b"h\n", false).unwrap_err().to_string();
        assert!(error.contains("rows.csv.partial: file exists"), "{error}");
        // Continued after its first two lines (a cut-off third one dropped).
        drop(partial);
        std::fs::write(partial_path(&path), "h\n2\n1").unwrap();
        let partial = PartialFile::resume(&path, 4).unwrap();
        partial.append(b"3\n").unwrap();
        assert_eq!(std::fs::read_to_string(partial_path(&path)).unwrap(), "h\n2\n3\n");
        // Without overwrite an existing output is kept, and so are the rows.
        std::fs::write(&path, "old\n").unwrap();
        let error = partial.finish(b"h\n1\n2\n3\n", false).unwrap_err().to_string();
        assert!(error.contains("file exists"), "{error}");
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "old\n");
        assert_eq!(names_in(dir.path()), ["rows.csv", "rows.csv.partial"]);
        std::fs::remove_file(&path).unwrap();
        let partial = PartialFile::resume(&path, 8).unwrap();
        partial.finish(b"h\n1\n2\n3\n", false).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "h\n1\n2\n3\n");
        assert_eq!(names_in(dir.path()), ["rows.csv"]);
    }

    #[test]
    fn temporary_names_are_hidden_and_unique() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("out.csv");
        let a = AtomicFile::create(&path, false).unwrap();
        let b = AtomicFile::create(&path, false).unwrap();
        assert_ne!(a.temp_path(), b.temp_path());
        let name = a.temp_path().file_name().unwrap().to_string_lossy().into_owned();
        assert!(name.starts_with(".out.csv.tmp-"), "{name}");
        drop((a, b));
        assert!(names_in(dir.path()).is_empty());
    }

    #[test]
    fn reads_refuse_oversized_and_special_files() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("big.toml");
        let file = File::create(&path).unwrap();
        file.set_len(Input::Scene.max_bytes() + 1).unwrap();
        let error = read_text(&path, Input::Scene).unwrap_err().to_string();
        assert!(
            error.ends_with("big.toml: larger than 4 MiB: not a scene basecal reads"),
            "{error}"
        );
        let error = read_text(dir.path(), Input::Readings).unwrap_err().to_string();
        assert!(error.contains("is a folder, not a regular file"), "{error}");
        let error = read_text(Path::new("/dev/null"), Input::SweepCsv)
            .unwrap_err()
            .to_string();
        assert!(
            error.contains("/dev/null: is a character device, not a regular file"),
            "{error}"
        );
        std::fs::write(&path, "name = \"x\"\n").unwrap();
        assert_eq!(read_text(&path, Input::Scene).unwrap(), "name = \"x\"\n");
    }
}
