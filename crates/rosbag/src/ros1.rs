//! ROS 1 bags (format 2.0, the one `rosbag record` writes since ROS Groovy), read as a stream:
//! one record, and at most one decompressed chunk, in memory at a time.
//!
//! A bag is `#ROSBAG V2.0\n` and then records, each `u32 header length, header, u32 data
//! length, data`; a header is a list of `u32 length, name=value` fields, one of which, `op`,
//! says what the record is (<http://wiki.ros.org/Bags/Format/2.0>). Messages and their
//! connections sit inside chunks, compressed with `none`, `bz2` or `lz4` (LZ4 frames).

use std::collections::HashMap;
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use crate::messages::Wire;
use crate::RawMessage;
use monocle_io::IoError;

/// The first bytes of every ROS 1 bag.
pub const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

const OP_MESSAGE: u8 = 0x02;
const OP_BAG_HEADER: u8 = 0x03;
const OP_INDEX: u8 = 0x04;
const OP_CHUNK: u8 = 0x05;
const OP_CHUNK_INFO: u8 = 0x06;
const OP_CONNECTION: u8 = 0x07;

/// Longest record header or data accepted (a corrupt length must not allocate gigabytes).
const MAX_RECORD: usize = 1 << 30;

/// One record: its header fields and its data.
struct Record {
    fields: Vec<(String, Vec<u8>)>,
    data: Vec<u8>,
}

impl Record {
    fn field(&self, name: &str) -> Option<&[u8]> {
        self.fields
            .iter()
            .find(|(n, _)| n == name)
            .map(|(_, v)| v.as_slice())
    }
    fn op(&self) -> Option<u8> {
        self.field("op").and_then(|v| v.first().copied())
    }
    fn u32_field(&self, name: &str) -> Option<u32> {
        Some(u32::from_le_bytes(
            self.field(name)?.get(..4)?.try_into().ok()?,
        ))
    }
}

/// Splits a header into its `name=value` fields.
fn parse_fields(mut header: &[u8]) -> Result<Vec<(String, Vec<u8>)>, String> {
    let mut fields = Vec::new();
    while !header.is_empty() {
        let len = header
            .get(..4)
            .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")) as usize)
            .ok_or("a header field is cut short")?;
        let field = header
            .get(4..4 + len)
            .ok_or("a header field runs past its header")?;
        let eq = field
            .iter()
            .position(|&b| b == b'=')
            .ok_or("a header field has no `=`")?;
        let name = String::from_utf8_lossy(&field[..eq]).into_owned();
        fields.push((name, field[eq + 1..].to_vec()));
        header = &header[4 + len..];
    }
    Ok(fields)
}

/// Reads one record from `r`; `None` at a clean end of the file.
fn read_record(r: &mut impl Read) -> Result<Option<Record>, String> {
    let mut len = [0u8; 4];
    match r.read(&mut len[..1]) {
        Ok(0) => return Ok(None),
        Ok(_) => {}
        Err(e) => return Err(e.to_string()),
    }
    r.read_exact(&mut len[1..])
        .map_err(|_| "truncated: the file ends inside a record".to_string())?;
    let header = read_block(r, len, "header")?;
    let mut data_len = [0u8; 4];
    r.read_exact(&mut data_len)
        .map_err(|_| "truncated: the file ends inside a record".to_string())?;
    let data = read_block(r, data_len, "data")?;
    Ok(Some(Record {
        fields: parse_fields(&header)?,
        data,
    }))
}

/// Reads the `len` bytes of a record's header or data.
fn read_block(r: &mut impl Read, len: [u8; 4], what: &str) -> Result<Vec<u8>, String> {
    let n = u32::from_le_bytes(len) as usize;
    if n > MAX_RECORD {
        return Err(format!("a record {what} of {n} bytes: the bag is corrupt"));
    }
    let mut buf = Vec::new();
    r.take(n as u64)
        .read_to_end(&mut buf)
        .map_err(|e| e.to_string())?;
    if buf.len() != n {
        return Err("truncated: the file ends inside a record".into());
    }
    Ok(buf)
}

/// A connection: the topic and message type that message records refer to by number.
#[derive(Clone)]
struct Connection {
    topic: Arc<str>,
    msg_type: Arc<str>,
}

/// The messages of a ROS 1 bag, in file order.
pub struct Ros1Messages {
    path: PathBuf,
    file: BufReader<File>,
    connections: HashMap<u32, Connection>,
    /// The decompressed chunk being read, and where in it the next record starts.
    chunk: Option<(Vec<u8>, usize)>,
    failed: bool,
}

impl Ros1Messages {
    /// Opens `path`, checking that it is a ROS 1 bag of format 2.0.
    pub fn open(path: &Path) -> Result<Ros1Messages, IoError> {
        let file = File::open(path).map_err(|e| IoError::file(path, e))?;
        let mut file = BufReader::with_capacity(1 << 20, file);
        let mut magic = [0u8; 13];
        let n = file.read(&mut magic).map_err(|e| IoError::file(path, e))?;
        if n < MAGIC.len() || magic != MAGIC {
            let what = if magic.starts_with(b"#ROSBAG V") {
                "a ROS bag of an old format (only format 2.0 is read: run `rosbag fix` on it)"
            } else {
                "not a ROS 1 bag (it does not start with `#ROSBAG V2.0`)"
            };
            return Err(IoError::layout(path, what));
        }
        Ok(Ros1Messages {
            path: path.to_path_buf(),
            file,
            connections: HashMap::new(),
            chunk: None,
            failed: false,
        })
    }

    fn error(&mut self, message: impl Into<String>) -> IoError {
        self.failed = true;
        IoError::layout(&self.path, message.into())
    }

    /// The next record, from the current chunk first.
    fn next_record(&mut self) -> Result<Option<Record>, String> {
        if let Some((buf, at)) = &mut self.chunk {
            if *at < buf.len() {
                let mut slice = &buf[*at..];
                let before = slice.len();
                let record = read_record(&mut slice)?;
                *at += before - slice.len();
                return Ok(record);
            }
            self.chunk = None;
        }
        read_record(&mut self.file)
    }

    /// Handles a record; a message comes out.
    fn take(&mut self, record: Record) -> Result<Option<RawMessage>, String> {
        match record.op() {
            Some(OP_CHUNK) => {
                let size = record.u32_field("size").ok_or("a chunk has no size")? as usize;
                let compression = record
                    .field("compression")
                    .map(|c| String::from_utf8_lossy(c).into_owned())
                    .unwrap_or_else(|| "none".into());
                let data = decompress(&compression, record.data, size)?;
                self.chunk = Some((data, 0));
                Ok(None)
            }
            Some(OP_CONNECTION) => {
                let conn = record.u32_field("conn").ok_or("a connection has no id")?;
                let topic = record.field("topic").ok_or("a connection has no topic")?;
                let inner = parse_fields(&record.data)?;
                let msg_type = inner
                    .iter()
                    .find(|(n, _)| n == "type")
                    .map(|(_, v)| String::from_utf8_lossy(v).into_owned())
                    .ok_or("a connection has no message type")?;
                self.connections.insert(
                    conn,
                    Connection {
                        topic: String::from_utf8_lossy(topic).into(),
                        msg_type: msg_type.into(),
                    },
                );
                Ok(None)
            }
            Some(OP_MESSAGE) => {
                let conn = record
                    .u32_field("conn")
                    .ok_or("a message has no connection")?;
                let time = record.field("time").filter(|t| t.len() == 8);
                let time = time.ok_or("a message has no time")?;
                let sec = u32::from_le_bytes(time[..4].try_into().expect("4 bytes"));
                let nsec = u32::from_le_bytes(time[4..].try_into().expect("4 bytes"));
                let c = self.connections.get(&conn).ok_or_else(|| {
                    format!("a message refers to connection {conn}, never defined")
                })?;
                Ok(Some(RawMessage {
                    topic: c.topic.clone(),
                    msg_type: c.msg_type.clone(),
                    log_time: u64::from(sec) * 1_000_000_000 + u64::from(nsec),
                    data: record.data,
                    wire: Wire::Ros1,
                }))
            }
            Some(OP_BAG_HEADER | OP_INDEX | OP_CHUNK_INFO) => Ok(None),
            // Unknown ops are skipped, as rosbag does.
            _ => Ok(None),
        }
    }
}

/// Decompresses a chunk into its `size` bytes.
fn decompress(compression: &str, data: Vec<u8>, size: usize) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(size.min(MAX_RECORD));
    match compression {
        "none" => return Ok(data),
        "bz2" => {
            bzip2::read::BzDecoder::new(data.as_slice())
                .read_to_end(&mut out)
                .map_err(|e| format!("a bz2 chunk does not decompress: {e}"))?;
        }
        "lz4" => {
            lz4_flex::frame::FrameDecoder::new(data.as_slice())
                .read_to_end(&mut out)
                .map_err(|e| format!("an lz4 chunk does not decompress: {e}"))?;
        }
        other => {
            return Err(format!(
                "chunk compression `{other}` is not none, bz2 or lz4"
            ))
        }
    }
    if out.len() != size {
        return Err(format!(
            "a chunk decompresses to {} bytes, but its header says {size}",
            out.len()
        ));
    }
    Ok(out)
}

impl Iterator for Ros1Messages {
    type Item = Result<RawMessage, IoError>;
    fn next(&mut self) -> Option<Self::Item> {
        if self.failed {
            return None;
        }
        loop {
            let record = match self.next_record() {
                Ok(Some(r)) => r,
                Ok(None) => return None,
                Err(e) => return Some(Err(self.error(e))),
            };
            match self.take(record) {
                Ok(Some(m)) => return Some(Ok(m)),
                Ok(None) => continue,
                Err(e) => return Some(Err(self.error(e))),
            }
        }
    }
}

/// Writes a ROS 1 bag of format 2.0: one uncompressed chunk per message batch, each followed by
/// its index records, then the connections and chunk infos the bag header points to, so that
/// `rosbag` and other tools read it through its index.
pub struct Ros1Writer {
    path: PathBuf,
    out: BufWriter<File>,
    /// Topic, type, md5sum, definition, per connection id.
    connections: Vec<(String, String, String, String)>,
    chunk: Vec<u8>,
    /// Per connection, (time, offset in the chunk) of the chunk's messages.
    chunk_index: HashMap<u32, Vec<(u64, u32)>>,
    chunk_times: Option<(u64, u64)>,
    chunk_infos: Vec<ChunkInfo>,
}

/// A written chunk: its position, start and end time, and message count per connection.
struct ChunkInfo {
    position: u64,
    start: u64,
    end: u64,
    counts: Vec<(u32, u32)>,
}

fn put_field(header: &mut Vec<u8>, name: &str, value: &[u8]) {
    header.extend_from_slice(&((name.len() + 1 + value.len()) as u32).to_le_bytes());
    header.extend_from_slice(name.as_bytes());
    header.push(b'=');
    header.extend_from_slice(value);
}

fn put_record(out: &mut Vec<u8>, fields: &[(&str, &[u8])], data: &[u8]) {
    let mut header = Vec::new();
    for (n, v) in fields {
        put_field(&mut header, n, v);
    }
    out.extend_from_slice(&(header.len() as u32).to_le_bytes());
    out.extend_from_slice(&header);
    out.extend_from_slice(&(data.len() as u32).to_le_bytes());
    out.extend_from_slice(data);
}

fn time_bytes(nanos: u64) -> [u8; 8] {
    let mut t = [0u8; 8];
    t[..4].copy_from_slice(&((nanos / 1_000_000_000) as u32).to_le_bytes());
    t[4..].copy_from_slice(&((nanos % 1_000_000_000) as u32).to_le_bytes());
    t
}

/// Chunks are closed past this size, as rosbag's default.
const CHUNK_SIZE: usize = 768 * 1024;

impl Ros1Writer {
    /// Creates `path`, writing a placeholder bag header that [`Ros1Writer::finish`] fills in.
    pub fn create(path: &Path) -> Result<Ros1Writer, IoError> {
        let file = File::create(path).map_err(|e| IoError::file(path, e))?;
        let mut w = Ros1Writer {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
            connections: Vec::new(),
            chunk: Vec::new(),
            chunk_index: HashMap::new(),
            chunk_times: None,
            chunk_infos: Vec::new(),
        };
        let header = w.bag_header(0, 0, 0);
        w.write(&[MAGIC, &header].concat())?;
        Ok(w)
    }

    fn write(&mut self, bytes: &[u8]) -> Result<(), IoError> {
        self.out
            .write_all(bytes)
            .map_err(|e| IoError::file(&self.path, e))
    }

    fn position(&mut self) -> Result<u64, IoError> {
        self.out
            .stream_position()
            .map_err(|e| IoError::file(&self.path, e))
    }

    /// The bag header record, padded to 4096 bytes as rosbag writes it.
    fn bag_header(&self, index_pos: u64, conn_count: u32, chunk_count: u32) -> Vec<u8> {
        let mut fields = Vec::new();
        put_field(&mut fields, "op", &[OP_BAG_HEADER]);
        put_field(&mut fields, "index_pos", &index_pos.to_le_bytes());
        put_field(&mut fields, "conn_count", &conn_count.to_le_bytes());
        put_field(&mut fields, "chunk_count", &chunk_count.to_le_bytes());
        let mut out = Vec::new();
        out.extend_from_slice(&(fields.len() as u32).to_le_bytes());
        out.extend_from_slice(&fields);
        let pad = 4096 - out.len() - 4;
        out.extend_from_slice(&(pad as u32).to_le_bytes());
        out.resize(4096, b' ');
        out
    }

    /// Registers a topic; returns its connection id.
    pub fn add_connection(
        &mut self,
        topic: &str,
        msg_type: &str,
        md5sum: &str,
        definition: &str,
    ) -> u32 {
        self.connections.push((
            topic.into(),
            msg_type.into(),
            md5sum.into(),
            definition.into(),
        ));
        (self.connections.len() - 1) as u32
    }

    fn connection_record(&self, conn: u32) -> Vec<u8> {
        let (topic, msg_type, md5, def) = &self.connections[conn as usize];
        let mut data = Vec::new();
        put_field(&mut data, "topic", topic.as_bytes());
        put_field(&mut data, "type", msg_type.as_bytes());
        put_field(&mut data, "md5sum", md5.as_bytes());
        put_field(&mut data, "message_definition", def.as_bytes());
        let mut out = Vec::new();
        put_record(
            &mut out,
            &[
                ("op", &[OP_CONNECTION]),
                ("conn", &conn.to_le_bytes()),
                ("topic", topic.as_bytes()),
            ],
            &data,
        );
        out
    }

    /// Appends one message of connection `conn` logged at `nanos`.
    pub fn write_message(&mut self, conn: u32, nanos: u64, payload: &[u8]) -> Result<(), IoError> {
        if !self.chunk_index.contains_key(&conn) {
            let record = self.connection_record(conn);
            self.chunk.extend_from_slice(&record);
        }
        let offset = self.chunk.len() as u32;
        self.chunk_index
            .entry(conn)
            .or_default()
            .push((nanos, offset));
        let (lo, hi) = self.chunk_times.unwrap_or((nanos, nanos));
        self.chunk_times = Some((lo.min(nanos), hi.max(nanos)));
        put_record(
            &mut self.chunk,
            &[
                ("op", &[OP_MESSAGE]),
                ("conn", &conn.to_le_bytes()),
                ("time", &time_bytes(nanos)),
            ],
            payload,
        );
        if self.chunk.len() > CHUNK_SIZE {
            self.close_chunk()?;
        }
        Ok(())
    }

    fn close_chunk(&mut self) -> Result<(), IoError> {
        let Some((start, end)) = self.chunk_times.take() else {
            return Ok(());
        };
        let position = self.position()?;
        let chunk = std::mem::take(&mut self.chunk);
        let mut out = Vec::with_capacity(chunk.len() + 64);
        put_record(
            &mut out,
            &[
                ("op", &[OP_CHUNK]),
                ("compression", b"none"),
                ("size", &(chunk.len() as u32).to_le_bytes()),
            ],
            &chunk,
        );
        let mut index: Vec<_> = std::mem::take(&mut self.chunk_index).into_iter().collect();
        index.sort_by_key(|(c, _)| *c);
        let mut counts = Vec::new();
        for (conn, entries) in &index {
            let mut data = Vec::with_capacity(entries.len() * 12);
            for (t, off) in entries {
                data.extend_from_slice(&time_bytes(*t));
                data.extend_from_slice(&off.to_le_bytes());
            }
            put_record(
                &mut out,
                &[
                    ("op", &[OP_INDEX]),
                    ("ver", &1u32.to_le_bytes()),
                    ("conn", &conn.to_le_bytes()),
                    ("count", &(entries.len() as u32).to_le_bytes()),
                ],
                &data,
            );
            counts.push((*conn, entries.len() as u32));
        }
        self.write(&out)?;
        self.chunk_infos.push(ChunkInfo {
            position,
            start,
            end,
            counts,
        });
        Ok(())
    }

    /// Closes the last chunk, writes the index section and fills in the bag header.
    pub fn finish(mut self) -> Result<(), IoError> {
        self.close_chunk()?;
        let index_pos = self.position()?;
        let mut out = Vec::new();
        for conn in 0..self.connections.len() as u32 {
            out.extend_from_slice(&self.connection_record(conn));
        }
        for ChunkInfo {
            position,
            start,
            end,
            counts,
        } in &self.chunk_infos
        {
            let mut data = Vec::new();
            for (conn, n) in counts {
                data.extend_from_slice(&conn.to_le_bytes());
                data.extend_from_slice(&n.to_le_bytes());
            }
            put_record(
                &mut out,
                &[
                    ("op", &[OP_CHUNK_INFO]),
                    ("ver", &1u32.to_le_bytes()),
                    ("chunk_pos", &position.to_le_bytes()),
                    ("start_time", &time_bytes(*start)),
                    ("end_time", &time_bytes(*end)),
                    ("count", &(counts.len() as u32).to_le_bytes()),
                ],
                &data,
            );
        }
        self.write(&out)?;
        let header = self.bag_header(
            index_pos,
            self.connections.len() as u32,
            self.chunk_infos.len() as u32,
        );
        let path = self.path.clone();
        let mut file = self
            .out
            .into_inner()
            .map_err(|e| IoError::file(&path, e.into_error()))?;
        file.seek(SeekFrom::Start(MAGIC.len() as u64))
            .and_then(|_| file.write_all(&header))
            .and_then(|_| file.sync_all())
            .map_err(|e| IoError::file(&path, e))
    }
}

impl std::fmt::Debug for Ros1Messages {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ros1Messages")
            .field("path", &self.path)
            .finish()
    }
}

impl std::fmt::Debug for Ros1Writer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Ros1Writer")
            .field("path", &self.path)
            .finish()
    }
}
