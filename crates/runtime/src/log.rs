//! The JSON-lines event log of `exograsp run` (`--log FILE`).
//!
//! One JSON object per line, each a [`Record`] (`crate::record`: the types, the format's
//! version and the schema, `docs/run-log.md`); [`crate::record::read_log`] reads a log back.
//!
//! The file is created new (an existing file is refused unless overwriting is asked for),
//! flushed after every frame and on every exit path.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::Context;

use crate::record::Record;

/// Where the run's records go: the JSON-lines file ([`EventLog`]) or memory ([`Records`]).
pub trait RecordSink {
    /// Appends one record.
    fn write(&mut self, r: &Record) -> anyhow::Result<()>;
    /// Makes what was written durable (a file: flushed).
    fn flush(&mut self) -> anyhow::Result<()>;
}

/// Records kept in memory (evaluations, tests).
#[derive(Debug, Clone, Default)]
pub struct Records(pub Vec<Record>);

impl RecordSink for Records {
    fn write(&mut self, r: &Record) -> anyhow::Result<()> {
        self.0.push(r.clone());
        Ok(())
    }
    fn flush(&mut self) -> anyhow::Result<()> {
        Ok(())
    }
}

/// An open event log.
pub struct EventLog {
    path: PathBuf,
    out: BufWriter<File>,
}

impl EventLog {
    /// Creates `path`; refuses an existing file unless `overwrite`.
    pub fn create(path: &Path, overwrite: bool) -> anyhow::Result<Self> {
        let mut o = OpenOptions::new();
        o.write(true);
        if overwrite {
            o.create(true).truncate(true);
        } else {
            o.create_new(true);
        }
        let file = o.open(path).map_err(|e| {
            if e.kind() == std::io::ErrorKind::AlreadyExists {
                anyhow::anyhow!(
                    "--log {}: the file exists; pass --overwrite to replace it",
                    path.display()
                )
            } else {
                anyhow::anyhow!("--log {}: {e}", path.display())
            }
        })?;
        Ok(Self {
            path: path.to_path_buf(),
            out: BufWriter::new(file),
        })
    }
}

impl RecordSink for EventLog {
    /// Appends one line.
    fn write(&mut self, r: &Record) -> anyhow::Result<()> {
        serde_json::to_writer(&mut self.out, r)
            .map_err(anyhow::Error::from)
            .and_then(|()| self.out.write_all(b"\n").map_err(anyhow::Error::from))
            .with_context(|| format!("writing the log {}", self.path.display()))
    }

    /// Flushes to the file.
    fn flush(&mut self) -> anyhow::Result<()> {
        self.out
            .flush()
            .with_context(|| format!("writing the log {}", self.path.display()))
    }
}
