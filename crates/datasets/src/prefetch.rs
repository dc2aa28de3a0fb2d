use std::ops::Range;
use std::sync::mpsc::{sync_channel, Receiver};
use std::sync::Arc;
use std::thread::JoinHandle;

use crate::{Dataset, Frame};
use monocle_io::IoError;

/// Frames of a dataset decoded in order on the calling thread.
pub struct Frames<'a> {
    dataset: &'a dyn Dataset,
    range: Range<usize>,
}

impl std::fmt::Debug for Frames<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Frames")
            .field("range", &self.range)
            .finish()
    }
}

/// Iterates over the frames in `range` (clamped to the dataset), decoding each when asked.
pub fn frames(dataset: &dyn Dataset, range: Range<usize>) -> Frames<'_> {
    let end = range.end.min(dataset.len());
    Frames {
        dataset,
        range: range.start.min(end)..end,
    }
}

impl Iterator for Frames<'_> {
    type Item = Result<Frame, IoError>;
    fn next(&mut self) -> Option<Self::Item> {
        let i = self.range.next()?;
        Some(self.dataset.frame(i))
    }
}

/// Frames decoded ahead on a background thread, so that the consumer never waits on IO while
/// the decoder keeps up. Dropping it stops the thread.
#[derive(Debug)]
pub struct Prefetch {
    rx: Option<Receiver<Result<Frame, IoError>>>,
    worker: Option<JoinHandle<()>>,
}

/// Starts decoding the frames in `range` on another thread, at most `depth` frames ahead.
pub fn prefetch(dataset: Arc<dyn Dataset>, range: Range<usize>, depth: usize) -> Prefetch {
    let (tx, rx) = sync_channel(depth.max(1));
    let end = range.end.min(dataset.len());
    let range = range.start.min(end)..end;
    let worker = std::thread::spawn(move || {
        for i in range {
            let frame = dataset.frame(i);
            let failed = frame.is_err();
            if tx.send(frame).is_err() || failed {
                break;
            }
        }
    });
    Prefetch {
        rx: Some(rx),
        worker: Some(worker),
    }
}

impl Iterator for Prefetch {
    type Item = Result<Frame, IoError>;
    fn next(&mut self) -> Option<Self::Item> {
        self.rx.as_ref()?.recv().ok()
    }
}

impl Drop for Prefetch {
    fn drop(&mut self) {
        // Closing the channel first unblocks a worker waiting to send.
        self.rx.take();
        if let Some(w) = self.worker.take() {
            let _ = w.join();
        }
    }
}
