//! The one check of a command's output files, before any work: an output
//! must not be an input (by device and inode as well as by path), a folder or
//! a special file, a name ending in `/`, in a missing folder or a folder
//! basecal cannot create a file in ([`check_paths`]); and without
//! `overwrite` it must not exist ([`refuse_existing`]). [`check`] is both.

use std::fs::Metadata;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};
use crate::files::{AtomicFile, folder_of, not_regular, special_kind};

/// Every check of a command's outputs: [`check_paths`], then, without
/// `overwrite`, [`refuse_existing`] of every output.
pub fn check(inputs: &[&Path], outputs: &[&Path], overwrite: bool) -> Result<()> {
    check_paths(inputs, outputs)?;
    refuse_existing(outputs, overwrite)
}

/// Without `overwrite`, refuses the first of `outputs` that names something
/// (a file, a link, anything).
pub fn refuse_existing(outputs: &[&Path], overwrite: bool) -> Result<()> {
    match outputs.iter().find(|path| !overwrite && exists(path)) {
        Some(path) => Err(Error::file_exists(path)),
        None => Ok(()),
    }
}

/// Whether a path names something (a file, a link, anything).
pub fn exists(path: &Path) -> bool {
    std::fs::symlink_metadata(path).is_ok()
}

/// A file's identity: its device and inode.
type FileId = (u64, u64);

/// Device and inode of an existing file (symbolic links followed).
#[cfg(unix)]
fn identity(metadata: &Metadata) -> Option<FileId> {
    use std::os::unix::fs::MetadataExt;
    Some((metadata.dev(), metadata.ino()))
}

/// No file identity on this platform: paths alone are compared.
#[cfg(not(unix))]
fn identity(_metadata: &Metadata) -> Option<FileId> {
    None
}

/// Where a path points once resolved (symbolic links and `..` followed);
/// for a file that does not exist yet, its resolved folder and its name.
fn resolved(path: &Path) -> PathBuf {
    if let Ok(real) = std::fs::canonicalize(path) {
        return real;
    }
    match (std::fs::canonicalize(folder_of(path)), path.file_name()) {
        (Ok(folder), Some(name)) => folder.join(name),
        _ => path.to_path_buf(),
    }
}

/// Whether the path as written ends in a separator (`out/`), so it names a folder.
fn ends_in_separator(path: &Path) -> bool {
    let text = path.as_os_str().as_encoded_bytes();
    text.last().is_some_and(|&b| b == b'/' || (cfg!(windows) && b == b'\\'))
}

/// Refuses, before any work, an output that the command cannot or must not
/// write, `--force` or not: one of the `inputs` (the same file by device and
/// inode, a hard link included, or the same path), two outputs that are one
/// file, a folder or a special file, a name ending in `/`, a missing folder,
/// or a folder in which a file cannot be created (read-only file system,
/// permissions, `/proc`; probed by creating and removing a temporary file).
/// Whether an existing output may be replaced is [`refuse_existing`].
pub fn check_paths(inputs: &[&Path], outputs: &[&Path]) -> Result<()> {
    let input_paths: Vec<PathBuf> = inputs.iter().map(|p| resolved(p)).collect();
    let input_ids: Vec<FileId> = inputs
        .iter()
        .filter_map(|p| std::fs::metadata(p).ok())
        .filter_map(|m| identity(&m))
        .collect();
    let mut seen: Vec<(PathBuf, Option<FileId>, &Path)> = Vec::new();
    for output in outputs {
        if ends_in_separator(output) || output.file_name().is_none() {
            return Err(Error::invalid(
                output,
                "",
                "names a folder (it ends in '/' or '..'): give the output's file name",
            ));
        }
        let id = match std::fs::metadata(output) {
            Ok(metadata) => {
                if let Some(special) = special_kind(&metadata) {
                    let why = if metadata.is_dir() {
                        "is a folder: give a file name for this output (--force does not replace a folder)".to_string()
                    } else {
                        format!("{}: basecal writes only regular files", not_regular(special))
                    };
                    return Err(Error::invalid(output, "", why));
                }
                identity(&metadata)
            }
            Err(error) if error.kind() == std::io::ErrorKind::NotFound => None,
            Err(error) => {
                return Err(Error::Io {
                    path: output.to_path_buf(),
                    error,
                });
            }
        };
        let real = resolved(output);
        if input_paths.contains(&real) || id.is_some_and(|id| input_ids.contains(&id)) {
            return Err(Error::invalid(
                output,
                "",
                "this output is also an input of the command (the same file, by path or by hard link): \
                 refusing to overwrite it",
            ));
        }
        let folder = folder_of(output);
        if !folder.is_dir() {
            return Err(Error::invalid(
                output,
                "",
                format!("the folder {} does not exist", folder.display()),
            ));
        }
        if let Some((_, _, first)) = seen
            .iter()
            .find(|(other, other_id, _)| *other == real || (id.is_some() && *other_id == id))
        {
            return Err(Error::invalid(
                output,
                "",
                format!(
                    "given for two outputs (also as {}): each output needs its own file",
                    first.display()
                ),
            ));
        }
        // A file that can be created in the folder now can be at the end of
        // the work (short of a full disk): probe with the writer's own temporary file.
        drop(AtomicFile::create(output, true).map_err(|error| match error {
            Error::Io { error, .. } => Error::invalid(
                output,
                "",
                format!("cannot create a file in the folder {}: {error}", folder.display()),
            ),
            other => other,
        })?);
        seen.push((real, id, output));
    }
    Ok(())
}
