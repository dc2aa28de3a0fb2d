//! Output folders a command owns: built beside the old results, put in place whole.
//!
//! A command that writes a folder (`run`, `demo`, `render`, `calibrate`, `--viz`) claims it
//! first ([`OutputDir::claim`]), before any work:
//! - it locks the folder (`.NAME.monocle-lock` beside it), so a second command writing the same
//!   folder is refused at once with who holds it;
//! - it refuses a folder holding files monocle did not write, or edited since (the folder's
//!   manifest lists what it wrote, with checksums; `manifest`), unless `--force`;
//! - it writes everything into a staging folder beside the target
//!   (`.NAME.monocle-staging-PID/NAME`), and [`OutputDir::commit`] swaps the two in one rename
//!   when the command succeeds (an interrupted run commits what it wrote, marked as such).
//!
//! So the folder holds either the previous complete results or the new ones, whatever happens
//! in between: an error, an abort, a second Ctrl-C or SIGKILL leave the previous ones as they
//! were (the next claim removes the orphaned staging folder). What the user keeps in the folder
//! (subfolders such as a `--viz` folder, hidden files) is moved into the new one.

mod lock;
mod manifest;
mod single_file;

use std::path::{Path, PathBuf};

pub use manifest::{Manifest, MANIFEST};
pub use single_file::{check_single_file, SingleFile, EVAL_WRITTEN_BY, SIMULATED_ODOMETRY_HEADER};

use lock::FolderLock;

pub(crate) type Res<T> = Result<T, Box<dyn std::error::Error>>;

/// What a command may find in the folder it claims, besides monocle's earlier results.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Keep {
    /// The user's subfolders stay (a run's `--viz` folder inside `--out`): moved into the new
    /// folder when it is put in place.
    Subfolders,
    /// Nothing but monocle's results (a rendered dataset, whose subfolders are its own).
    Nothing,
}

/// A claimed output folder. Write into [`OutputDir::path`]; [`OutputDir::commit`] puts it in
/// place. Dropped without a commit, it leaves the target as it was.
#[derive(Debug)]
pub struct OutputDir {
    target: PathBuf,
    /// The hidden folder beside the target that holds `staging`.
    container: PathBuf,
    staging: PathBuf,
    command: String,
    force: bool,
    _lock: FolderLock,
    committed: bool,
}

impl OutputDir {
    /// Claims `dir` as the output folder of `flag` (`--out`, `--viz`) for `command`
    /// (`monocle run`); `force` lets it replace files monocle did not write (never an input:
    /// the callers check those).
    pub fn claim(dir: &Path, flag: &str, command: &str, keep: Keep, force: bool) -> Res<Self> {
        let named = |what: String| format!("{flag} {}: {what}", dir.display());
        if dir.exists() && !dir.is_dir() {
            return Err(named("exists and is not a folder".into()).into());
        }
        let (parent, name) = split_target(dir).map_err(named)?;
        std::fs::create_dir_all(&parent).map_err(|e| {
            named(format!(
                "cannot create the folder {}: {e}",
                parent.display()
            ))
        })?;
        let parent = parent.canonicalize().map_err(|e| named(e.to_string()))?;
        let target = parent.join(&name);
        if std::env::current_dir().is_ok_and(|cwd| cwd.starts_with(&target)) {
            return Err(named(
                "is the current folder or holds it: give a folder below it, or another one".into(),
            )
            .into());
        }
        let lock = FolderLock::take(&parent.join(format!(".{name}.monocle-lock")), &named)?;
        tracing::debug!("locked {}", lock.path().display());
        // What an earlier command left beside the folder when it was killed.
        for leftover in leftovers(&parent, &name) {
            recover(&leftover, &target)
                .map_err(|e| named(format!("cannot clear {}: {e}", leftover.display())))?;
        }
        if target.is_dir() {
            check_ownership(&target, keep, force).map_err(named)?;
        }
        // The new folder is written under its own name, inside a hidden folder beside the
        // target (so that what a writer names after its folder, a ROS 2 bag's file, is right).
        let container = parent.join(format!(".{name}.monocle-staging-{}", std::process::id()));
        let staging = container.join(&name);
        std::fs::create_dir_all(&staging)
            .and_then(|()| Manifest::staging(command).write(&staging).map_err(io_error))
            .map_err(|e| named(format!("cannot write beside it: {e}")))?;
        Ok(Self {
            target,
            container,
            staging,
            command: command.to_owned(),
            force,
            _lock: lock,
            committed: false,
        })
    }

    /// Where the command writes its outputs until they are committed.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// The folder the outputs go to.
    pub fn target(&self) -> &Path {
        &self.target
    }

    /// Records what was written (the manifest) and puts the new folder in place of the old
    /// one in one step; the user's own entries of the old folder are moved into the new one.
    pub fn commit(mut self) -> Res<()> {
        let mut manifest = Manifest::staging(&self.command);
        manifest.record(&self.staging)?;
        manifest.write(&self.staging)?;
        if !self.force {
            self.check_nothing_in_the_way(&manifest)?;
        }
        if !self.target.exists() {
            std::fs::rename(&self.staging, &self.target)
                .map_err(|e| format!("{}: {e}", self.target.display()))?;
        } else {
            swap(&self.staging, &self.target)
                .map_err(|e| format!("{}: {e}", self.target.display()))?;
        }
        // The staging path now holds the old folder, if there was one.
        self.committed = true;
        recover(&self.container, &self.target)
            .map_err(|e| format!("{}: {e}", self.container.display()).into())
    }
}

impl OutputDir {
    /// Refuses to replace what the user keeps in the target (a folder of theirs) under a name
    /// the new outputs take.
    fn check_nothing_in_the_way(&self, new: &Manifest) -> Res<()> {
        let old = Manifest::read(&self.target).filter(|m| m.complete);
        let owned = old.as_ref().map(Manifest::top_level).unwrap_or_default();
        let taken: Vec<&str> = new
            .top_level()
            .into_iter()
            .filter(|n| {
                !owned.contains(n) && std::fs::symlink_metadata(self.target.join(n)).is_ok()
            })
            .collect();
        if taken.is_empty() {
            return Ok(());
        }
        Err(format!(
            "{}: {} would replace what monocle did not write there; move it away, or --force (the previous results are left as they were)",
            self.target.display(),
            taken.join(", ")
        )
        .into())
    }
}

#[cfg(test)]
impl OutputDir {
    /// What a killed command leaves: the staging folder stays, the lock goes (with the
    /// process). Returns the staging folder's container.
    fn abandon(mut self) -> PathBuf {
        self.committed = true;
        self.container.clone()
    }
}

impl Drop for OutputDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.container);
        }
    }
}

fn io_error(e: Box<dyn std::error::Error>) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

/// The folder's parent (made absolute) and its name.
fn split_target(dir: &Path) -> Result<(PathBuf, String), String> {
    let absolute = std::path::absolute(dir).map_err(|e| e.to_string())?;
    let mut parts = PathBuf::new();
    for c in absolute.components() {
        match c {
            std::path::Component::CurDir => {}
            std::path::Component::ParentDir => {
                parts.pop();
            }
            other => parts.push(other),
        }
    }
    match (parts.parent(), parts.file_name()) {
        (Some(p), Some(n)) => Ok((p.to_path_buf(), n.to_string_lossy().into_owned())),
        _ => Err("is not a folder monocle can write into (give a named folder)".into()),
    }
}

/// Clears a staging container beside `target` (see `recover_folder`) and removes it.
fn recover(container: &Path, target: &Path) -> std::io::Result<()> {
    let mut folders: Vec<PathBuf> = std::fs::read_dir(container)?
        .flatten()
        .filter(|e| e.file_type().is_ok_and(|t| t.is_dir()))
        .map(|e| e.path())
        .collect();
    // `NAME` (the new folder) before `NAME-old` (what a two-rename swap set aside).
    folders.sort();
    for folder in folders {
        recover_folder(&folder, target)?;
    }
    std::fs::remove_dir_all(container)
}

/// The staging containers of `name` that a killed command left in `parent`.
fn leftovers(parent: &Path, name: &str) -> Vec<PathBuf> {
    let prefix = format!(".{name}.monocle-staging-");
    let Ok(entries) = std::fs::read_dir(parent) else {
        return Vec::new();
    };
    let mut found: Vec<PathBuf> = entries
        .flatten()
        .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
        .map(|e| e.path())
        .collect();
    found.sort();
    found
}

/// Clears a folder beside `target`: a staging folder that was never finished is monocle's
/// alone and goes; a finished one where no `target` is (a swap cut between its two renames)
/// is put in place; an old folder swapped out of `target` gives back the entries its manifest
/// does not list (the user's) to `target`, where their names are free, and goes.
fn recover_folder(leftover: &Path, target: &Path) -> std::io::Result<()> {
    let manifest = Manifest::read(leftover);
    let staging_only = manifest.as_ref().is_some_and(|m| !m.complete);
    if !staging_only && !target.exists() {
        return std::fs::rename(leftover, target);
    }
    if !staging_only && target.is_dir() {
        let owned: std::collections::BTreeSet<String> = manifest
            .as_ref()
            .map(|m| m.top_level().into_iter().map(str::to_owned).collect())
            .unwrap_or_default();
        for entry in std::fs::read_dir(leftover)?.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            let ours = owned.contains(&name) || name == MANIFEST || manifest::is_temporary(&name);
            let destination = target.join(&name);
            if !ours && std::fs::symlink_metadata(&destination).is_err() {
                std::fs::rename(entry.path(), destination)?;
            }
        }
    }
    std::fs::remove_dir_all(leftover)
}

/// Refuses a folder holding files monocle did not write (or that changed since), unless
/// `force`.
fn check_ownership(target: &Path, keep: Keep, force: bool) -> Result<(), String> {
    let manifest = Manifest::read(target).filter(|m| m.complete);
    let owned = manifest
        .as_ref()
        .map(Manifest::top_level)
        .unwrap_or_default();
    let mut foreign = Vec::new();
    let entries = std::fs::read_dir(target).map_err(|e| format!("cannot list it: {e}"))?;
    for entry in entries {
        let entry = entry.map_err(|e| format!("cannot list it: {e}"))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        let is_dir = entry.file_type().is_ok_and(|t| t.is_dir());
        if name.starts_with('.') {
            continue;
        }
        if !owned.contains(name.as_str()) {
            if !is_dir || keep == Keep::Nothing {
                foreign.push(name);
            }
            continue;
        }
        // Owned entries come from a manifest: this never skips one.
        let Some(m) = manifest.as_ref() else {
            continue;
        };
        let files = if is_dir {
            manifest::files_below(&entry.path())
                .map_err(|e| e.to_string())?
                .into_iter()
                .map(|(r, p)| (format!("{name}/{r}"), p))
                .collect()
        } else {
            vec![(name.clone(), entry.path())]
        };
        for (relative, path) in files {
            if !manifest::is_temporary(&relative) && !m.lists_unchanged(&relative, &path) {
                foreign.push(relative);
            }
        }
    }
    if foreign.is_empty() || force {
        return Ok(());
    }
    foreign.sort();
    let shown: Vec<_> = foreign.iter().take(3).map(String::as_str).collect();
    let more = if foreign.len() > 3 {
        format!(" and {} more", foreign.len() - 3)
    } else {
        String::new()
    };
    Err(format!(
        "holds files monocle did not write or that changed since ({}{more}); give a new or empty folder, or one monocle wrote, or --force to replace them",
        shown.join(", ")
    ))
}

/// Exchanges two folders' places in one step (Linux `renameat2(RENAME_EXCHANGE)`); elsewhere
/// in two renames, with the old folder under a name `recover` clears.
fn swap(a: &Path, b: &Path) -> std::io::Result<()> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{renameat_with, RenameFlags, CWD};
        match renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE) {
            Ok(()) => return Ok(()),
            // A file system without the exchange (some network ones): two renames.
            Err(e) if e == rustix::io::Errno::INVAL || e == rustix::io::Errno::NOSYS => {}
            Err(e) => return Err(e.into()),
        }
    }
    let aside = PathBuf::from(format!("{}-old", a.display()));
    std::fs::rename(b, &aside)?;
    std::fs::rename(a, b)?;
    std::fs::rename(&aside, a)
}

#[cfg(test)]
mod tests;
