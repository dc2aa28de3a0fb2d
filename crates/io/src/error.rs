use std::path::PathBuf;

/// Everything that can go wrong reading or writing monocle's inputs and outputs.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The operating system refused an operation on a file.
    #[error("{path}: {source}")]
    File {
        /// The file or folder.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A text file has a malformed line.
    #[error("{path}:{line}: {message}")]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong with it.
        message: String,
    },
    /// A file is not a decodable image.
    #[error("{path}: not a readable image: {message}")]
    Image {
        /// The file.
        path: PathBuf,
        /// The decoder's message.
        message: String,
    },
    /// A frame's size differs from the sequence's.
    #[error("{path}: frame is {found_width}x{found_height}, but the sequence is {width}x{height}")]
    FrameSize {
        /// The frame file.
        path: PathBuf,
        /// Expected width.
        width: u32,
        /// Expected height.
        height: u32,
        /// Found width.
        found_width: u32,
        /// Found height.
        found_height: u32,
    },
    /// A dataset folder whose content does not fit the layout.
    #[error("{path}: {message}")]
    Layout {
        /// The folder or file.
        path: PathBuf,
        /// What is missing or inconsistent.
        message: String,
    },
    /// Camera parameters that define no usable camera.
    #[error(transparent)]
    Camera(#[from] monocle_camera::CameraError),
    /// An operation given cameras or images that do not fit together.
    #[error("{0}")]
    Mismatch(String),
    /// A frame index past the end of the sequence.
    #[error("frame {index} is out of range: the sequence has {len} frames")]
    FrameIndex {
        /// Requested index.
        index: usize,
        /// Number of frames.
        len: usize,
    },
}

impl IoError {
    /// An OS error on `path`.
    pub fn file(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        IoError::File {
            path: path.into(),
            source,
        }
    }

    /// A malformed line `line` (1-based) of `path`.
    pub fn parse(path: impl Into<PathBuf>, line: usize, message: impl Into<String>) -> Self {
        IoError::Parse {
            path: path.into(),
            line,
            message: message.into(),
        }
    }

    /// A file or folder whose content does not fit what it should hold.
    pub fn layout(path: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        IoError::Layout {
            path: path.into(),
            message: message.into(),
        }
    }
}
