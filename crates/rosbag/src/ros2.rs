//! ROS 2 bags in MCAP storage (the default since ROS 2 Iron): a folder with `metadata.yaml`
//! and one or more `.mcap` files, or a lone `.mcap` file. Read as a stream through the `mcap`
//! crate (one record or chunk in memory at a time); messages are CDR (`cdr`) or, in MCAP files
//! recorded from ROS 1, ROS 1 serialization (`ros1`).

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufReader, BufWriter};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::messages::Wire;
use crate::RawMessage;
use monocle_io::calibration::yaml::load_yaml;
use monocle_io::IoError;

/// The `.mcap` files of a ROS 2 bag folder, in recording order: those `metadata.yaml` lists,
/// or every `.mcap` file in the folder (sorted) when it has no `metadata.yaml`.
pub fn bag_files(dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    let metadata = dir.join("metadata.yaml");
    if metadata.is_file() {
        let text = std::fs::read_to_string(&metadata).map_err(|e| IoError::file(&metadata, e))?;
        let doc = load_yaml(&metadata, &text)?;
        let info = &doc["rosbag2_bagfile_information"];
        if info.is_badvalue() {
            return Err(IoError::layout(
                &metadata,
                "has no `rosbag2_bagfile_information`: not a ROS 2 bag's metadata",
            ));
        }
        let storage = info["storage_identifier"].as_str().unwrap_or("");
        if storage != "mcap" {
            return Err(IoError::layout(
                &metadata,
                format!(
                    "the bag's storage is `{storage}`: monocle reads MCAP bags (convert with `ros2 bag convert -i BAG -o out.yaml` and `storage_id: mcap`)"
                ),
            ));
        }
        let files: Vec<PathBuf> = info["relative_file_paths"]
            .as_vec()
            .map(|v| {
                v.iter()
                    .filter_map(|f| f.as_str())
                    .map(|f| dir.join(f))
                    .collect()
            })
            .unwrap_or_default();
        if files.is_empty() {
            return Err(IoError::layout(
                &metadata,
                "lists no bag files (`relative_file_paths`)",
            ));
        }
        if let Some(missing) = files.iter().find(|f| !f.is_file()) {
            return Err(IoError::layout(
                &metadata,
                format!("lists {}, which is not there", missing.display()),
            ));
        }
        return Ok(files);
    }
    let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
        .map_err(|e| IoError::file(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_file() && p.extension().is_some_and(|e| e == "mcap"))
        .collect();
    files.sort();
    if files.is_empty() {
        return Err(IoError::layout(
            dir,
            "has neither metadata.yaml nor .mcap files",
        ));
    }
    Ok(files)
}

/// The messages of one or more MCAP files, in file order.
pub struct McapMessages {
    files: std::vec::IntoIter<PathBuf>,
    current: Option<(PathBuf, mcap::io::MessageReader<BufReader<File>>)>,
    failed: bool,
}

impl McapMessages {
    /// Streams the messages of `files`, one after the other.
    pub fn open(files: Vec<PathBuf>) -> Result<McapMessages, IoError> {
        for f in &files {
            check_magic(f)?;
        }
        Ok(McapMessages {
            files: files.into_iter(),
            current: None,
            failed: false,
        })
    }
}

/// The longest record (a chunk decompressed, a message) an MCAP file of `file_len` bytes may
/// hold: 256 times the file (zstd's ratio on camera frames is far below), between 64 MiB and
/// 4 GiB.
fn record_length_limit(file_len: usize) -> usize {
    file_len.saturating_mul(256).clamp(64 << 20, 4 << 30)
}

/// Checks that `path` starts with MCAP's magic, for a clear error on anything else.
fn check_magic(path: &Path) -> Result<(), IoError> {
    use std::io::Read;
    let mut head = [0u8; 8];
    let n = File::open(path)
        .and_then(|mut f| f.read(&mut head))
        .map_err(|e| IoError::file(path, e))?;
    if n < 8 || head != mcap::MAGIC {
        return Err(IoError::layout(
            path,
            "not an MCAP file (it does not start with MCAP's magic)",
        ));
    }
    Ok(())
}

impl Iterator for McapMessages {
    type Item = Result<RawMessage, IoError>;
    fn next(&mut self) -> Option<Self::Item> {
        loop {
            if self.failed {
                return None;
            }
            if self.current.is_none() {
                let path = self.files.next()?;
                let file = match File::open(&path) {
                    Ok(f) => f,
                    Err(e) => {
                        self.failed = true;
                        return Some(Err(IoError::file(&path, e)));
                    }
                };
                // A record's length is only what the file claims: bounded, so that a damaged
                // length is an error instead of an allocation that aborts the process.
                let limit = file.metadata().map_or(0, |m| m.len() as usize);
                let options = mcap::sans_io::linear_reader::LinearReaderOptions::default()
                    .with_record_length_limit(record_length_limit(limit));
                let reader = mcap::io::MessageReader::new_with_options(
                    BufReader::with_capacity(1 << 20, file),
                    options,
                );
                self.current = Some((path, reader));
            }
            let (path, reader) = self.current.as_mut().expect("a file is open");
            match reader.next() {
                None => self.current = None,
                Some(Err(e)) => {
                    self.failed = true;
                    return Some(Err(IoError::layout(
                        path.as_path(),
                        format!("MCAP read failed (a truncated or corrupt file?): {e}"),
                    )));
                }
                Some(Ok(m)) => {
                    let wire = match m.channel.message_encoding.as_str() {
                        "cdr" => Wire::Cdr,
                        "ros1" => Wire::Ros1,
                        // Not a ROS encoding (JSON, protobuf, …): listed, never decoded.
                        _ => Wire::Other,
                    };
                    let msg_type = m
                        .channel
                        .schema
                        .as_ref()
                        .map(|s| s.name.clone())
                        .unwrap_or_default();
                    return Some(Ok(RawMessage {
                        topic: Arc::from(m.channel.topic.as_str()),
                        msg_type: Arc::from(msg_type.as_str()),
                        log_time: m.log_time,
                        data: m.data.into_owned(),
                        wire,
                    }));
                }
            }
        }
    }
}

/// Writes a ROS 2 bag: `dir/metadata.yaml` and `dir/<name>_0.mcap` (zstd chunks), with the
/// `ros2msg` schemas and `cdr` channels that `ros2 bag` writes.
pub struct Ros2Writer {
    dir: PathBuf,
    file_name: String,
    writer: mcap::Writer<BufWriter<File>>,
    /// A single MCAP file ([`Ros2Writer::create_file`]): written beside its path, put there
    /// whole by [`Ros2Writer::finish`].
    single: Option<(tempfile::TempPath, PathBuf)>,
    /// Topic, type, channel id, message count, per topic.
    topics: Vec<(String, String, u16, u64)>,
    times: Option<(u64, u64)>,
}

impl Ros2Writer {
    /// Creates the bag folder `dir`.
    pub fn create(dir: &Path) -> Result<Ros2Writer, IoError> {
        std::fs::create_dir_all(dir).map_err(|e| IoError::file(dir, e))?;
        let name = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "bag".into());
        let file_name = format!("{name}_0.mcap");
        let path = dir.join(&file_name);
        let file = File::create(&path).map_err(|e| IoError::file(&path, e))?;
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .create(BufWriter::new(file))
            .map_err(|e| IoError::layout(&path, e.to_string()))?;
        Ok(Ros2Writer {
            dir: dir.to_path_buf(),
            file_name,
            writer,
            single: None,
            topics: Vec::new(),
            times: None,
        })
    }

    /// A single MCAP file at `path` (no bag folder, no metadata.yaml), written beside it and
    /// put in place whole by [`Ros2Writer::finish`]: a run that dies leaves what was there.
    pub fn create_file(path: &Path) -> Result<Ros2Writer, IoError> {
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let file_name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .ok_or_else(|| IoError::layout(path, "not a file name".to_string()))?;
        let temp = monocle_io::atomic::output_builder()
            .prefix(&format!(".{file_name}."))
            .suffix(".partial")
            .tempfile_in(&dir)
            .map_err(|e| IoError::file(path, e))?;
        let (file, temp) = temp.into_parts();
        let writer = mcap::WriteOptions::new()
            .profile("ros2")
            .library(concat!("monocle ", env!("CARGO_PKG_VERSION")))
            .create(BufWriter::new(file))
            .map_err(|e| IoError::layout(path, e.to_string()))?;
        Ok(Ros2Writer {
            dir,
            file_name,
            writer,
            single: Some((temp, path.to_path_buf())),
            topics: Vec::new(),
            times: None,
        })
    }

    fn mcap_error(&self, e: mcap::McapError) -> IoError {
        IoError::layout(self.dir.join(&self.file_name), e.to_string())
    }

    /// Registers a topic of type `msg_type` (`sensor_msgs/msg/Image`) with its `ros2msg`
    /// definition; returns its index for [`Ros2Writer::write_message`].
    pub fn add_topic(
        &mut self,
        topic: &str,
        msg_type: &str,
        definition: &str,
    ) -> Result<usize, IoError> {
        let schema = self
            .writer
            .add_schema(msg_type, "ros2msg", definition.as_bytes())
            .map_err(|e| self.mcap_error(e))?;
        let channel = self
            .writer
            .add_channel(schema, topic, "cdr", &BTreeMap::new())
            .map_err(|e| self.mcap_error(e))?;
        self.topics
            .push((topic.into(), msg_type.into(), channel, 0));
        Ok(self.topics.len() - 1)
    }

    /// Appends one CDR message on topic `topic` (an index of [`Ros2Writer::add_topic`]).
    pub fn write_message(
        &mut self,
        topic: usize,
        nanos: u64,
        payload: &[u8],
    ) -> Result<(), IoError> {
        let (_, _, channel, count) = &mut self.topics[topic];
        let header = mcap::records::MessageHeader {
            channel_id: *channel,
            sequence: *count as u32,
            log_time: nanos,
            publish_time: nanos,
        };
        *count += 1;
        let (lo, hi) = self.times.unwrap_or((nanos, nanos));
        self.times = Some((lo.min(nanos), hi.max(nanos)));
        self.writer
            .write_to_known_channel(&header, payload)
            .map_err(|e| self.mcap_error(e))
    }

    /// Finishes the MCAP file and writes `metadata.yaml` (a single file: puts it in place).
    pub fn finish(mut self) -> Result<(), IoError> {
        self.writer.finish().map_err(|e| self.mcap_error(e))?;
        if let Some((temp, path)) = self.single.take() {
            drop(self.writer);
            return temp
                .persist(&path)
                .map(|_| ())
                .map_err(|e| IoError::file(&path, e.error));
        }
        let (start, end) = self.times.unwrap_or((0, 0));
        let total: u64 = self.topics.iter().map(|t| t.3).sum();
        let mut yaml = String::from(
            "rosbag2_bagfile_information:\n  version: 5\n  storage_identifier: mcap\n",
        );
        yaml += &format!("  duration:\n    nanoseconds: {}\n", end - start);
        yaml += &format!("  starting_time:\n    nanoseconds_since_epoch: {start}\n");
        yaml += &format!("  message_count: {total}\n  topics_with_message_count:\n");
        for (topic, msg_type, _, count) in &self.topics {
            yaml += &format!(
                "    - topic_metadata:\n        name: {topic}\n        type: {msg_type}\n        serialization_format: cdr\n        offered_qos_profiles: \"\"\n      message_count: {count}\n"
            );
        }
        yaml += "  compression_format: \"\"\n  compression_mode: \"\"\n";
        yaml += &format!("  relative_file_paths:\n    - {}\n", self.file_name);
        yaml += &format!(
            "  files:\n    - path: {}\n      starting_time:\n        nanoseconds_since_epoch: {start}\n      duration:\n        nanoseconds: {}\n      message_count: {total}\n",
            self.file_name,
            end - start
        );
        monocle_io::atomic::write_atomic(&self.dir.join("metadata.yaml"), yaml.as_bytes())
    }
}

impl std::fmt::Debug for McapMessages {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("McapMessages")
            .field("current", &self.current.as_ref().map(|(p, _)| p))
            .finish()
    }
}

impl std::fmt::Debug for Ros2Writer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ros2Writer")
            .field("dir", &self.dir)
            .finish()
    }
}
