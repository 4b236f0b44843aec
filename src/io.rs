//! The one guarded open for reading and for writing: every file Tactus reads or writes, at
//! every entry point (scripts, URDFs, logs, `--summary`, `--plot`, `--log`, `compile -o`,
//! the REPL's `load` and `save`, the bench's cell files and outputs), goes through here.
//!
//! Reading takes only a regular file (a FIFO never blocks the open, `/dev/zero` and
//! directories are refused) of at most its kind's size cap, and remembers the file as an
//! input of this invocation. Writing never replaces an input (compared by device and
//! inode, so a symlink or hard link to the script is caught too), replaces an existing
//! file only when the caller allows it (`--force`, `save! FILE`), and goes through a
//! temporary file in the same folder that is renamed into place, so a failed write leaves
//! nothing half-written.

use std::fs::{File, OpenOptions};
use std::io::{Read, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// What is read, for its size cap and for the messages.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Input {
    /// A task script (`*.tact`): [`crate::syntax::MAX_SOURCE_BYTES`].
    Script,
    /// A robot description: [`crate::robot::urdf_guard::MAX_URDF_BYTES`].
    Urdf,
    /// A `tactus run --log` MCAP file: [`MAX_LOG_BYTES`].
    Log,
    /// A bench cell's result or trace (`DIR/cells/*.json`, `*.trace`): [`MAX_CELL_BYTES`].
    Cell,
}

/// Largest log `tactus plot` reads (into memory, whole): 2 GiB, about 40 minutes of the
/// whiteboard's run at 1 kHz (0.87 MB a simulated second). It was 256 MiB, under five
/// minutes, and `tactus plot` refused logs `tactus run --log` had written (tester round
/// 12: a 411 s run's 363 MB, a 2-million-triangle part's 306 MB).
pub const MAX_LOG_BYTES: usize = 2 << 30;
/// Largest bench cell file `--collect` reads: 16 MiB (a traced cell's series is ~1 MiB).
pub const MAX_CELL_BYTES: usize = 16 << 20;

impl Input {
    pub fn cap(self) -> usize {
        match self {
            // One byte past the limit, so the parser itself reports the size (E009).
            Input::Script => crate::syntax::MAX_SOURCE_BYTES + 1,
            Input::Urdf => crate::robot::urdf_guard::MAX_URDF_BYTES,
            Input::Log => MAX_LOG_BYTES,
            Input::Cell => MAX_CELL_BYTES,
        }
    }
}

/// Why a file could not be read or written, in words (without the path: callers say
/// `cannot read `PATH`: {reason}` in their own form).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("{reason}")]
pub struct FileError {
    pub reason: String,
    pub kind: FileErrorKind,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FileErrorKind {
    /// The file exists and the caller refused to replace it (the hint tells how to).
    Exists,
    /// The file has at least this many bytes, past its kind's cap.
    TooLarge(u64),
    Other,
}

impl FileError {
    fn new(reason: impl Into<String>) -> Self {
        FileError {
            reason: reason.into(),
            kind: FileErrorKind::Other,
        }
    }
    pub fn io(e: &std::io::Error) -> Self {
        FileError::new(e.to_string())
    }
}

/// Identity of a file: device and inode where the OS has them, else the canonical path.
#[derive(Clone, Debug, PartialEq, Eq)]
enum Identity {
    #[cfg(unix)]
    Inode(u64, u64),
    #[allow(dead_code)]
    Path(PathBuf),
}

fn identity(meta: &std::fs::Metadata, path: &Path) -> Identity {
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        let _ = path;
        Identity::Inode(meta.dev(), meta.ino())
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        Identity::Path(path.canonicalize().unwrap_or_else(|_| path.to_path_buf()))
    }
}

/// Every file this process has read through [`read`], with the path it was read by.
static INPUTS: Mutex<Vec<(Identity, PathBuf)>> = Mutex::new(Vec::new());

fn remember_input(id: Identity, path: &Path) {
    if let Ok(mut inputs) = INPUTS.lock() {
        if !inputs.iter().any(|(i, _)| *i == id) {
            inputs.push((id, path.to_path_buf()));
        }
    }
}

/// Files this process is writing in place and has not closed (an MCAP log: a flight
/// recorder written where the user asked), with their paths.
static OPEN_OUTPUTS: Mutex<Vec<(Identity, PathBuf)>> = Mutex::new(Vec::new());

/// `file`, just opened at `path`, is being written in place until [`closed_output`]: no
/// other output may replace it meanwhile (a tester's REPL `save! L.mcap` during `log start
/// L.mcap` had put the script where the log was being written).
pub fn open_output(file: &File, path: &Path) {
    if let (Ok(meta), Ok(mut open)) = (file.metadata(), OPEN_OUTPUTS.lock()) {
        open.push((identity(&meta, path), path.to_path_buf()));
    }
}

/// The output opened at `path` by [`open_output`] is closed.
pub fn closed_output(path: &Path) {
    if let Ok(mut open) = OPEN_OUTPUTS.lock() {
        open.retain(|(_, p)| p != path);
    }
}

fn output_open(id: &Identity) -> Option<PathBuf> {
    OPEN_OUTPUTS
        .lock()
        .ok()
        .and_then(|open| open.iter().find(|(i, _)| i == id).map(|(_, p)| p.clone()))
}

/// The path an input with this identity was read by, if it is one.
fn input_named(id: &Identity) -> Option<PathBuf> {
    INPUTS
        .lock()
        .ok()
        .and_then(|inputs| inputs.iter().find(|(i, _)| i == id).map(|(_, p)| p.clone()))
}

/// Read a whole file of kind `kind`: a regular file only, at most its cap. The size is
/// checked on the open file before reading, and the read stops one byte past the cap, so
/// a file that grows meanwhile cannot exhaust memory.
pub fn read(path: &Path, kind: Input) -> Result<Vec<u8>, FileError> {
    read_capped(path, kind.cap())
}

/// [`read`] with an explicit cap in bytes.
pub fn read_capped(path: &Path, cap: usize) -> Result<Vec<u8>, FileError> {
    // Opened without blocking (a FIFO would wait for a writer) and checked on the open file
    // itself, so a path swapped for a device or a FIFO after a check cannot slip through.
    let mut open = OpenOptions::new();
    open.read(true);
    #[cfg(unix)]
    std::os::unix::fs::OpenOptionsExt::custom_flags(&mut open, libc::O_NONBLOCK);
    let file = open.open(path).map_err(|e| FileError::io(&e))?;
    let meta = file.metadata().map_err(|e| FileError::io(&e))?;
    if meta.is_dir() {
        return Err(FileError::new("it is a directory, not a file"));
    }
    if !meta.is_file() {
        return Err(FileError::new("it is not a regular file (a device, FIFO or socket)"));
    }
    let too_large = |n: u64| FileError {
        reason: format!("it is {n} bytes or more; the limit is {cap} bytes"),
        kind: FileErrorKind::TooLarge(n),
    };
    if meta.len() > cap as u64 {
        return Err(too_large(meta.len()));
    }
    remember_input(identity(&meta, path), path);
    let mut bytes = Vec::with_capacity(meta.len() as usize);
    file.take(cap as u64 + 1)
        .read_to_end(&mut bytes)
        .map_err(|e| FileError::io(&e))?;
    if bytes.len() > cap {
        return Err(too_large(bytes.len() as u64));
    }
    Ok(bytes)
}

/// [`read`], as UTF-8 text.
pub fn read_text(path: &Path, kind: Input) -> Result<String, FileError> {
    String::from_utf8(read(path, kind)?)
        .map_err(|e| FileError::new(format!("it is not valid UTF-8 (byte {})", e.utf8_error().valid_up_to())))
}

/// Whether an output may replace a file that is already there.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Overwrite {
    /// Refuse; the hint says how to ask for it (`pass --force to replace it`).
    Refuse { hint: &'static str },
    /// Replace it (`--force`, `save! FILE`, the bench's own output folder).
    Replace,
}

/// The `--force` hint of the command-line outputs.
pub const FORCE_HINT: &str = "pass --force to replace it";

/// Whether `path` may be written: not an input of this invocation (whatever `overwrite`
/// says), not a directory or device, and not an existing file unless `overwrite` allows.
/// Checked before the work that produces the output, and again when it is written.
pub fn check_output(path: &Path, overwrite: Overwrite) -> Result<(), FileError> {
    let meta = match std::fs::metadata(path) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return check_folder(path),
        Err(e) => return Err(FileError::io(&e)),
    };
    let id = identity(&meta, path);
    if let Some(input) = input_named(&id) {
        return Err(FileError::new(format!(
            "it is `{}`, an input of this command; an output never replaces an input",
            input.display()
        )));
    }
    if let Some(open) = output_open(&id) {
        return Err(FileError::new(format!(
            "it is `{}`, which this command is still writing (the log); close that first",
            open.display()
        )));
    }
    if meta.is_dir() {
        return Err(FileError::new("it is a directory"));
    }
    if !meta.is_file() {
        return Err(FileError::new("it is not a regular file (a device, FIFO or socket)"));
    }
    match overwrite {
        Overwrite::Replace => Ok(()),
        Overwrite::Refuse { hint } => Err(FileError {
            reason: format!("it exists; {hint}"),
            kind: FileErrorKind::Exists,
        }),
    }
}

/// Two outputs of one command named by the same path (`--log X --summary X`): refused
/// before either is made, since the second would replace the first (a tester's log was
/// lost under its summary) or fail after the whole run. `outputs` are each output's flag
/// and path; the first pair found is named.
pub fn distinct_outputs(outputs: &[(&str, &Path)]) -> Result<(), String> {
    // The folder resolved where it exists (links, `..`), the name as given.
    let key = |p: &Path| {
        let name = p.file_name().map(std::ffi::OsStr::to_os_string);
        match (std::fs::canonicalize(folder_of(p)), name) {
            (Ok(dir), Some(name)) => dir.join(name),
            _ => std::path::absolute(p).unwrap_or_else(|_| p.to_path_buf()),
        }
    };
    let keys: Vec<PathBuf> = outputs.iter().map(|(_, p)| key(p)).collect();
    for (i, a) in keys.iter().enumerate() {
        if let Some(j) = keys[..i].iter().position(|b| b == a) {
            return Err(format!(
                "{} and {} name the same file `{}`; give each output its own path",
                outputs[j].0,
                outputs[i].0,
                outputs[i].1.display()
            ));
        }
    }
    Ok(())
}

/// A missing output's folder must be a folder.
fn check_folder(path: &Path) -> Result<(), FileError> {
    let dir = folder_of(path);
    match std::fs::metadata(&dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(FileError::new(format!("`{}` is not a folder", dir.display()))),
        Err(e) => Err(FileError::new(format!("its folder `{}`: {e}", dir.display()))),
    }
}

fn folder_of(path: &Path) -> PathBuf {
    path.parent()
        .filter(|p| !p.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf)
}

/// Write `bytes` to `path` whole or not at all (see [`Staged`]).
pub fn write(path: &Path, bytes: &[u8], overwrite: Overwrite) -> Result<(), FileError> {
    let mut staged = Staged::new(path, overwrite)?;
    staged.file().write_all(bytes).map_err(|e| FileError::io(&e))?;
    staged.commit()
}

/// An output being written: a temporary file beside `dest` that [`Staged::commit`] puts in
/// place (renamed over it when replacing is allowed, else linked, which fails if a file
/// appeared meanwhile). Dropped uncommitted, the temporary file is removed and `dest` is
/// as it was.
#[derive(Debug)]
pub struct Staged {
    file: File,
    temp: PathBuf,
    dest: PathBuf,
    overwrite: Overwrite,
    committed: bool,
}

static STAGED: AtomicU64 = AtomicU64::new(0);

/// The flag a signal handler sets (`cli::signals`), read by the long output phases (every
/// figure drawn, [`cancelled`]) so that SIGTERM or Ctrl-C while pictures are drawn stops the
/// drawing, leaves no staged file behind and ends the command with 128 + the signal.
static CANCEL: std::sync::OnceLock<&'static std::sync::atomic::AtomicBool> = std::sync::OnceLock::new();

/// Have [`cancelled`] read `flag` (the signal handlers' flag; set once per process).
pub fn cancel_on(flag: &'static std::sync::atomic::AtomicBool) {
    let _ = CANCEL.set(flag);
}

/// Whether a signal asked the command to stop.
pub fn cancelled() -> bool {
    CANCEL.get().is_some_and(|f| f.load(Ordering::SeqCst))
}

impl Staged {
    pub fn new(dest: &Path, overwrite: Overwrite) -> Result<Staged, FileError> {
        check_output(dest, overwrite)?;
        let name = dest.file_name().map_or_else(|| "out".into(), |n| n.to_string_lossy());
        // Hidden, and ending in the file's own name: writers that pick a format by the
        // extension (the PNG backend) see the right one.
        let temp = folder_of(dest).join(format!(
            ".tactus-{}-{}-{name}",
            std::process::id(),
            STAGED.fetch_add(1, Ordering::Relaxed)
        ));
        let file = OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&temp)
            .map_err(|e| FileError::io(&e))?;
        Ok(Staged {
            file,
            temp,
            dest: dest.to_path_buf(),
            overwrite,
            committed: false,
        })
    }

    /// The temporary file's path (for writers that open by path, such as the plot backends).
    pub fn temp_path(&self) -> &Path {
        &self.temp
    }

    /// The open temporary file.
    pub fn file(&mut self) -> &mut File {
        &mut self.file
    }

    /// A second handle on the temporary file, for a writer that owns its file (the MCAP
    /// writer); commit after that writer has finished.
    pub fn share_file(&self) -> Result<File, FileError> {
        self.file.try_clone().map_err(|e| FileError::io(&e))
    }

    /// Flush to disk and put the file in place.
    pub fn commit(mut self) -> Result<(), FileError> {
        self.file.sync_all().map_err(|e| FileError::io(&e))?;
        // Checked again: an input or a file may have appeared at `dest` during the work.
        check_output(&self.dest, self.overwrite)?;
        let placed = match self.overwrite {
            Overwrite::Replace => std::fs::rename(&self.temp, &self.dest),
            Overwrite::Refuse { .. } => std::fs::hard_link(&self.temp, &self.dest).or_else(|e| {
                if e.kind() == std::io::ErrorKind::AlreadyExists {
                    Err(e)
                } else {
                    // A file system without hard links: rename after the check above.
                    std::fs::rename(&self.temp, &self.dest)
                }
            }),
        };
        placed.map_err(|e| match e.kind() {
            std::io::ErrorKind::AlreadyExists => FileError {
                reason: "it exists (it appeared while the output was written)".into(),
                kind: FileErrorKind::Exists,
            },
            _ => FileError::io(&e),
        })?;
        self.committed = true;
        // After a rename the temporary name is gone; after a link it is a second name.
        let _ = std::fs::remove_file(&self.temp);
        Ok(())
    }
}

impl Drop for Staged {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_file(&self.temp);
        }
    }
}

/// Create `dir` (and its parents) for outputs, refusing a path that is a file.
pub fn output_folder(dir: &Path) -> Result<(), FileError> {
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => Ok(()),
        Ok(_) => Err(FileError::new("it is not a folder")),
        Err(_) => std::fs::create_dir_all(dir).map_err(|e| FileError::io(&e)),
    }
}

/// [`output_folder`], then [`takes_files`]: checked before work whose outputs go there (a
/// plot's, a benchmark's).
pub fn writable_folder(dir: &Path) -> Result<(), FileError> {
    output_folder(dir)?;
    takes_files(dir)
}

/// Whether files can be written into the folder `dir`: one is staged there and dropped
/// (written, then removed).
pub fn takes_files(dir: &Path) -> Result<(), FileError> {
    Staged::new(&dir.join(".tactus-probe"), Overwrite::Replace).map(drop)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("tactus-io-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    #[test]
    fn an_output_never_replaces_an_input_even_forced() {
        let d = temp_dir("input");
        let script = d.join("x.tact");
        std::fs::write(&script, "task t\n").unwrap();
        read(&script, Input::Script).unwrap();
        let e = write(&script, b"{}", Overwrite::Replace).unwrap_err();
        assert!(e.reason.contains("an input"), "{e}");
        // A symlink to it is the same file.
        #[cfg(unix)]
        {
            let link = d.join("link.json");
            std::os::unix::fs::symlink(&script, &link).unwrap();
            assert!(check_output(&link, Overwrite::Replace).is_err());
        }
        assert_eq!(std::fs::read_to_string(&script).unwrap(), "task t\n");
    }

    #[test]
    fn refuse_keeps_the_old_file_and_replace_is_whole() {
        let d = temp_dir("replace");
        let out = d.join("out.json");
        std::fs::write(&out, "old").unwrap();
        let hint = Overwrite::Refuse { hint: FORCE_HINT };
        let e = write(&out, b"new", hint).unwrap_err();
        assert!(e.kind == FileErrorKind::Exists && e.reason.contains("--force"), "{e}");
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "old");
        write(&out, b"new", Overwrite::Replace).unwrap();
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "new");
        // An abandoned write leaves neither a temporary file nor a changed output.
        let mut staged = Staged::new(&out, Overwrite::Replace).unwrap();
        staged.file().write_all(b"half").unwrap();
        drop(staged);
        assert_eq!(std::fs::read_to_string(&out).unwrap(), "new");
        assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
    }

    #[test]
    fn reads_refuse_what_is_not_a_regular_file() {
        let d = temp_dir("read");
        assert!(read(&d, Input::Log).unwrap_err().reason.contains("directory"));
        #[cfg(unix)]
        {
            let zero = read(Path::new("/dev/zero"), Input::Log).unwrap_err();
            assert!(zero.reason.contains("not a regular file"), "{zero}");
        }
        let big = d.join("big");
        std::fs::write(&big, vec![b'a'; 100]).unwrap();
        assert!(read_capped(&big, 99).unwrap_err().reason.contains("limit is 99"));
        assert!(check_output(&d, Overwrite::Replace).is_err());
    }
}
