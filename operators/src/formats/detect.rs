//! Recognising a log's format from its content (the extension is only a tie-breaker).

use std::path::Path;

/// Formats sonarflow recognises.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Format {
    Xtf,
    Humminbird,
    Sl2,
    Imagenex852,
    Mcap,
    /// Recognised, not read yet.
    Gsf,
    /// Oculus M-series network messages (a capture).
    Oculus,
}

impl Format {
    pub fn name(self) -> &'static str {
        match self {
            Format::Xtf => "xtf",
            Format::Humminbird => "humminbird",
            Format::Sl2 => "sl2",
            Format::Imagenex852 => "imagenex852",
            Format::Mcap => "mcap",
            Format::Gsf => "gsf",
            Format::Oculus => "oculus",
        }
    }
}

/// Detects the format of `head` (the first bytes of a file; 1100 are enough).
pub fn detect_bytes(head: &[u8]) -> Option<Format> {
    if head.starts_with(b"\x89MCAP") {
        return Some(Format::Mcap);
    }
    if head.starts_with(b"852")
        && head
            .get(100..103)
            .is_some_and(|r| r[0] == b'I' && r[2] == b'X')
    {
        return Some(Format::Imagenex852);
    }
    if head.len() >= 1026 && head[0] == 0x7B && head[1024..1026] == [0xCE, 0xFA] {
        return Some(Format::Xtf);
    }
    if head.len() >= 12
        && head[..2] == [2, 0]
        && head[6..8] == [0, 0]
        && head[8..12] == [8, 0, 0, 0]
    {
        return Some(Format::Sl2);
    }
    if head.starts_with(&super::humminbird::PING_MAGIC) || (head.len() == 64 && head[0] == 0xC1) {
        return Some(Format::Humminbird);
    }
    if head.len() >= 16 && head[..2] == [0x53, 0x4F] {
        return Some(Format::Oculus);
    }
    if head.len() >= 16 && head[4..8] == [0, 0, 0, 1] && head[8..13] == *b"GSF-v" {
        return Some(Format::Gsf);
    }
    None
}

/// Detects the format of a file or a Humminbird recording folder.
pub fn detect_path(path: &Path) -> std::io::Result<Option<Format>> {
    if path.is_dir() {
        let dat = path.with_extension("DAT");
        return Ok(dat.is_file().then_some(Format::Humminbird));
    }
    use std::io::Read;
    let mut head = Vec::with_capacity(1100);
    std::fs::File::open(path)?
        .take(1100)
        .read_to_end(&mut head)?;
    Ok(detect_bytes(&head))
}
