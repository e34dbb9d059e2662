//! `sonarflow inspect` for MCAP recordings: channels, types, counts, time span.

use super::source::scan;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::Path;

#[derive(Debug, Serialize)]
pub struct ChannelReport {
    pub topic: String,
    #[serde(rename = "type")]
    pub type_name: String,
    pub encoding: String,
    pub messages: u64,
}

/// What `inspect` reports of a recording.
#[derive(Debug, Serialize)]
pub struct McapReport {
    pub file: String,
    pub format: &'static str,
    pub size_bytes: u64,
    pub messages: u64,
    pub channels: Vec<ChannelReport>,
    pub first_time_ns: Option<u64>,
    pub last_time_ns: Option<u64>,
    pub duration_s: Option<f64>,
    /// Whether the file ends with its summary and magic (false: cut short).
    pub complete: bool,
    pub warnings: Vec<String>,
}

/// Whether the file ends with MCAP's closing magic (read from the end, not the whole file).
fn ends_with_magic(path: &Path) -> bool {
    use std::io::{Read, Seek, SeekFrom};
    const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
    let mut tail = [0u8; 8];
    std::fs::File::open(path)
        .and_then(|mut f| {
            f.seek(SeekFrom::End(-8))?;
            f.read_exact(&mut tail)
        })
        .is_ok_and(|_| &tail == MAGIC)
}

pub fn inspect(path: &Path) -> Result<McapReport, String> {
    let data = super::source::open(path)?;
    let s = scan(data).map_err(|e| format!("{}: not a readable MCAP file: {e}", path.display()))?;
    let complete = ends_with_magic(path) && s.fault.is_none();
    let channels: Vec<ChannelReport> = s
        .channels
        .iter()
        .map(|c| ChannelReport {
            topic: c.topic.clone(),
            type_name: c.type_name.clone(),
            encoding: c.encoding.clone(),
            messages: s.counts.get(&c.id).copied().unwrap_or(0),
        })
        .collect();
    let mut warnings = Vec::new();
    if let Some(f) = &s.fault {
        warnings.push(format!(
            "recording cut short: {f}; counts are up to the last complete chunk"
        ));
    } else if !complete {
        warnings.push("no summary at the end: the recording was not closed".into());
    }
    Ok(McapReport {
        file: path.display().to_string(),
        format: "mcap",
        size_bytes: std::fs::metadata(path).map_or(0, |m| m.len()),
        messages: channels.iter().map(|c| c.messages).sum(),
        channels,
        first_time_ns: s.first_time,
        last_time_ns: s.last_time,
        duration_s: s
            .first_time
            .zip(s.last_time)
            .map(|(a, b)| (b - a) as f64 * 1e-9),
        complete,
        warnings,
    })
}

impl McapReport {
    pub fn text(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{}: mcap ({} bytes), {} messages",
            self.file, self.size_bytes, self.messages
        );
        if let Some(d) = self.duration_s {
            let _ = writeln!(s, "time span: {d:.3} s");
        }
        for c in &self.channels {
            let _ = writeln!(
                s,
                "channel {}: {} ({}), {} messages",
                c.topic, c.type_name, c.encoding, c.messages
            );
        }
        for w in &self.warnings {
            let _ = writeln!(s, "warning: {w}");
        }
        s
    }
}
