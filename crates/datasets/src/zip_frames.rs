//! Frames stored as image files inside a zip archive (TUM mono VO's `images.zip`), read one
//! entry at a time: the archive is never unpacked, on disk or in memory.

use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use image::GrayImage;
use zip::ZipArchive;

use crate::frame_names::{natural_cmp, FRAME_EXTENSIONS};
use monocle_io::image_io::decode_gray;
use monocle_io::IoError;

/// An open archive and the names of its image entries, in natural order.
pub(crate) struct ZipFrames {
    path: PathBuf,
    archive: Mutex<ZipArchive<BufReader<File>>>,
    entries: Vec<String>,
}

impl std::fmt::Debug for ZipFrames {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ZipFrames")
            .field("path", &self.path)
            .field("entries", &self.entries.len())
            .finish()
    }
}

impl ZipFrames {
    /// Opens `path` and lists its image entries (hidden ones and folders left out).
    pub(crate) fn open(path: &Path) -> Result<Self, IoError> {
        let file = File::open(path).map_err(|e| IoError::file(path, e))?;
        let archive = ZipArchive::new(BufReader::new(file))
            .map_err(|e| IoError::layout(path, format!("not a readable zip archive: {e}")))?;
        let mut entries: Vec<String> = archive
            .file_names()
            .filter(|n| {
                let base = n.rsplit('/').next().unwrap_or(n);
                let ext = base.rsplit_once('.').map(|(_, e)| e.to_ascii_lowercase());
                !base.is_empty()
                    && !base.starts_with('.')
                    && !n.starts_with("__MACOSX/")
                    && ext.is_some_and(|e| FRAME_EXTENSIONS.contains(&e.as_str()))
            })
            .map(str::to_string)
            .collect();
        if entries.is_empty() {
            return Err(IoError::layout(path, "the archive holds no images"));
        }
        entries.sort_by(|a, b| natural_cmp(a, b));
        Ok(Self {
            path: path.to_path_buf(),
            archive: Mutex::new(archive),
            entries,
        })
    }

    /// The image entries, in natural order.
    pub(crate) fn entries(&self) -> &[String] {
        &self.entries
    }

    /// A path naming `entry` in messages: `images.zip/00042.jpg`.
    pub(crate) fn name(&self, entry: &str) -> PathBuf {
        self.path.join(entry)
    }

    /// The bytes of `entry`.
    pub(crate) fn read(&self, entry: &str) -> Result<Vec<u8>, IoError> {
        let name = self.name(entry);
        let mut archive = self
            .archive
            .lock()
            .map_err(|_| IoError::layout(&self.path, "the archive's reader failed earlier"))?;
        let mut file = archive
            .by_name(entry)
            .map_err(|e| IoError::layout(&name, format!("cannot read the entry: {e}")))?;
        let mut bytes = Vec::with_capacity(file.size() as usize);
        file.read_to_end(&mut bytes)
            .map_err(|e| IoError::file(&name, e))?;
        Ok(bytes)
    }

    /// Decodes `entry` into 8-bit grayscale.
    pub(crate) fn decode(&self, entry: &str) -> Result<GrayImage, IoError> {
        decode_gray(&self.name(entry), &self.read(entry)?)
    }
}
