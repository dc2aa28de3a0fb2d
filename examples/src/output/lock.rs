//! One writer per output folder: an advisory lock on a file beside it.
//!
//! The lock is the operating system's (`flock` on Unix): it goes with the process that holds
//! it, however that process ends (SIGKILL included), so a stale lock never blocks a later run.
//! The file holds who took it, for the message a second writer gets.

use std::fs::{File, TryLockError};
use std::io::{Read as _, Seek as _, Write as _};
use std::path::{Path, PathBuf};

use super::Res;

/// A held lock; released when dropped (or when the process ends).
#[derive(Debug)]
pub struct FolderLock {
    _file: File,
    path: PathBuf,
}

impl FolderLock {
    /// Takes the lock at `path` for `flag folder`, or says who holds it.
    pub fn take(path: &Path, named: &dyn Fn(String) -> String) -> Res<Self> {
        let mut file = File::options()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(path)
            .map_err(|e| named(format!("cannot create its lock {}: {e}", path.display())))?;
        match file.try_lock() {
            Ok(()) => {}
            Err(TryLockError::WouldBlock) => {
                let mut holder = String::new();
                let _ = file.read_to_string(&mut holder);
                let holder = holder.trim();
                let holder = if holder.is_empty() {
                    "another monocle".to_owned()
                } else {
                    holder.to_owned()
                };
                return Err(named(format!(
                    "in use by {holder}; wait for it to finish or give another folder"
                ))
                .into());
            }
            Err(TryLockError::Error(e)) => {
                return Err(named(format!("cannot lock {}: {e}", path.display())).into())
            }
        }
        let holder = format!(
            "monocle (pid {}, `{}`, since {} UTC)\n",
            std::process::id(),
            command_line(),
            utc_time_of_day()
        );
        let written = file
            .set_len(0)
            .and_then(|()| file.rewind())
            .and_then(|()| file.write_all(holder.as_bytes()));
        written.map_err(|e| named(format!("cannot write its lock {}: {e}", path.display())))?;
        Ok(Self {
            _file: file,
            path: path.to_path_buf(),
        })
    }

    /// The lock file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// This process's command line, as typed (arguments joined by spaces).
fn command_line() -> String {
    let mut args = std::env::args();
    let program = args
        .next()
        .map(|p| {
            Path::new(&p)
                .file_name()
                .map_or(p.clone(), |n| n.to_string_lossy().into_owned())
        })
        .unwrap_or_else(|| "monocle".into());
    std::iter::once(program)
        .chain(args)
        .collect::<Vec<_>>()
        .join(" ")
}

/// The time of day now, `HH:MM:SS` in UTC.
fn utc_time_of_day() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs())
        % 86_400;
    format!("{:02}:{:02}:{:02}", secs / 3600, secs / 60 % 60, secs % 60)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_second_taker_is_told_who_holds_the_lock_until_it_is_released() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(".o.monocle-lock");
        let named = |what: String| format!("--out o: {what}");
        let first = FolderLock::take(&path, &named).unwrap();
        let e = FolderLock::take(&path, &named).unwrap_err().to_string();
        assert!(e.starts_with("--out o: in use by monocle (pid "), "{e}");
        assert!(e.contains(&std::process::id().to_string()), "{e}");
        drop(first);
        FolderLock::take(&path, &named).unwrap();
    }
}
