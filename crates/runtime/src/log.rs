//! The JSON-lines event log of `exograsp run` (`--log FILE`).
//!
//! One object per line, each with a `"type"`:
//!
//! | type | when | fields |
//! |---|---|---|
//! | `start` | first line | `source`, `actuator`, `mode`, `time` (`virtual`/`real`), `tick_hz`, `control` (the controller configuration), `detect` (the detector configuration) |
//! | `frame` | every processed frame | `time_s`, `frame`, `status`, `target_track_id`, `target_cluster_id`, `target_centroid_mm` (camera frame, mm; the controller's target — eq. 14's or the intent rule's lock — else the detector's eq. 14 target), `target_locked`, `target_distance_mm`, `tau_mm`, `phase`, `supervisor`, `command`, `closure`, `force_n`, `latency_ms`, `truth` (simulator only) |
//! | `event` | every controller event | `time_s`, `frame`, `phase`, `supervisor`, `command`, `target_distance_mm`, `event` (the event with its reason) |
//! | `inject` | an injected fault starts (`--inject`) | `time_s`, `until_s`, `kind` |
//! | `source_error` | a frame the source could not deliver | `time_s`, `message` |
//! | `shutdown` | the loop ends | `time_s`, `reason` (`end_of_stream`, `script_end`, `duration`, `stopped`, `signal`, `source_failed`, `error`), `detail` |
//! | `released` | the glove is open after the shutdown | `time_s`, `open`, `closure`, `took_s` |
//! | `alarm` | the release at the end was not confirmed | `time_s`, `alarm` (`release_not_confirmed`), `detail` |
//! | `end` | last line | the run summary (frames, drops, a live camera's counters, latency percentiles, stage medians) |
//!
//! The file is created new (an existing file is refused unless overwriting is asked for),
//! flushed after every frame and on every exit path.

use std::fs::{File, OpenOptions};
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::Context;
use serde_json::Value;

/// Where the run's records go: the JSON-lines file ([`EventLog`]) or memory ([`Records`]).
pub trait RecordSink {
    /// Appends one record.
    fn write(&mut self, v: &Value) -> anyhow::Result<()>;
    /// Makes what was written durable (a file: flushed).
    fn flush(&mut self) -> anyhow::Result<()>;
}

/// Records kept in memory (evaluations, tests).
#[derive(Debug, Clone, Default)]
pub struct Records(pub Vec<Value>);

impl RecordSink for Records {
    fn write(&mut self, v: &Value) -> anyhow::Result<()> {
        self.0.push(v.clone());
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
    fn write(&mut self, v: &Value) -> anyhow::Result<()> {
        serde_json::to_writer(&mut self.out, v)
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
