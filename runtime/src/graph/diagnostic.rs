//! Compiler-style diagnostics that point into graph files.

use std::fmt::Write as _;
use std::ops::Range;
use std::path::{Path, PathBuf};

/// A byte range in the [`SourceMap`]'s global address space: every loaded file (and every
/// `--set` argument) occupies its own range, so one offset names both the file and the place.
pub type Span = Range<usize>;

/// One loaded text: a graph file, an included fragment or a command-line override.
#[derive(Debug)]
pub struct SourceFile {
    /// As shown in diagnostics (the path the user gave, or `<--set 1>`).
    pub name: String,
    pub path: Option<PathBuf>,
    pub text: &'static str,
    pub base: usize,
}

/// All texts a graph was loaded from.
///
/// File contents are kept for the life of the process (`&'static str`), so parsed values can
/// borrow from them; graph files are small and loaded once per run.
#[derive(Debug, Default)]
pub struct SourceMap {
    files: Vec<SourceFile>,
    next_base: usize,
}

impl SourceMap {
    pub fn new() -> Self {
        SourceMap::default()
    }

    /// Adds a text and returns its base offset.
    pub fn add(&mut self, name: String, path: Option<PathBuf>, text: String) -> usize {
        let text: &'static str = Box::leak(text.into_boxed_str());
        let base = self.next_base;
        // One byte of gap so that an end-of-file span never touches the next file.
        self.next_base += text.len() + 1;
        self.files.push(SourceFile {
            name,
            path,
            text,
            base,
        });
        base
    }

    pub fn text_at(&self, base: usize) -> &'static str {
        self.file_at(base).map(|f| f.text).unwrap_or("")
    }

    pub fn file_at(&self, offset: usize) -> Option<&SourceFile> {
        self.files
            .iter()
            .rev()
            .find(|f| f.base <= offset && offset <= f.base + f.text.len())
    }

    /// Every text loaded, in the order loaded.
    pub fn files(&self) -> &[SourceFile] {
        &self.files
    }

    pub fn file_by_path(&self, path: &Path) -> Option<&SourceFile> {
        self.files.iter().find(|f| f.path.as_deref() == Some(path))
    }

    /// (file name, 1-based line, 1-based column in characters, the line's text).
    pub fn locate(&self, offset: usize) -> Option<(&str, usize, usize, &str)> {
        let f = self.file_at(offset)?;
        let local = (offset - f.base).min(f.text.len());
        let before = &f.text[..floor_char_boundary(f.text, local)];
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map(|i| i + 1).unwrap_or(0);
        let col = f.text[line_start..floor_char_boundary(f.text, local)]
            .chars()
            .count()
            + 1;
        let line_end = f.text[line_start..]
            .find('\n')
            .map(|i| line_start + i)
            .unwrap_or(f.text.len());
        let line_text = f.text[line_start..line_end].trim_end_matches('\r');
        Some((&f.name, line, col, line_text))
    }
}

fn floor_char_boundary(s: &str, mut i: usize) -> usize {
    while i > 0 && !s.is_char_boundary(i) {
        i -= 1;
    }
    i
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Severity {
    Error,
    Warning,
}

/// A place in a file with a short remark.
#[derive(Clone, Debug)]
pub struct Label {
    pub span: Span,
    pub text: String,
}

/// One problem found in a graph.
#[derive(Clone, Debug)]
pub struct Diagnostic {
    pub severity: Severity,
    /// A short stable kind, `unknown-operator`, `type-mismatch`, ...
    pub code: &'static str,
    pub message: String,
    /// The main place (first) and related places.
    pub labels: Vec<Label>,
    pub help: Vec<String>,
}

impl Diagnostic {
    pub fn error(code: &'static str, message: impl Into<String>) -> Self {
        Diagnostic {
            severity: Severity::Error,
            code,
            message: message.into(),
            labels: Vec::new(),
            help: Vec::new(),
        }
    }

    /// A warning: the graph runs, but the user should know.
    pub fn warning(code: &'static str, message: impl Into<String>) -> Self {
        Diagnostic {
            severity: Severity::Warning,
            ..Diagnostic::error(code, message)
        }
    }

    pub fn label(mut self, span: Span, text: impl Into<String>) -> Self {
        self.labels.push(Label {
            span,
            text: text.into(),
        });
        self
    }

    pub fn help(mut self, text: impl Into<String>) -> Self {
        self.help.push(text.into());
        self
    }

    pub fn help_opt(self, text: Option<String>) -> Self {
        match text {
            Some(t) => self.help(t),
            None => self,
        }
    }

    /// `file:line:col` of the main label, if any.
    pub fn location(&self, sources: &SourceMap) -> Option<String> {
        let l = self.labels.first()?;
        let (name, line, col, _) = sources.locate(l.span.start)?;
        Some(format!("{name}:{line}:{col}"))
    }

    /// Renders like a compiler: message, `--> file:line:col`, the line with a caret underline.
    pub fn render(&self, sources: &SourceMap) -> String {
        let mut s = String::new();
        let sev = match self.severity {
            Severity::Error => "error",
            Severity::Warning => "warning",
        };
        let _ = writeln!(s, "{sev}[{}]: {}", self.code, self.message);
        let located: Vec<_> = self
            .labels
            .iter()
            .filter_map(|l| sources.locate(l.span.start).map(|loc| (l, loc)))
            .collect();
        let width = located
            .iter()
            .map(|(_, (_, line, _, _))| line.to_string().len())
            .max()
            .unwrap_or(1);
        let pad = " ".repeat(width);
        for (i, (label, (name, line, col, text))) in located.iter().enumerate() {
            let arrow = if i == 0 { "-->" } else { ":::" };
            let _ = writeln!(s, "{pad}{arrow} {name}:{line}:{col}");
            let _ = writeln!(s, "{pad} |");
            let _ = writeln!(s, "{line:>width$} | {text}");
            let line_chars = text.chars().count();
            let len = span_len_on_line(sources, &label.span, *col, line_chars);
            let marker = if i == 0 { "^" } else { "-" };
            let _ = writeln!(
                s,
                "{pad} | {}{} {}",
                " ".repeat(col - 1),
                marker.repeat(len),
                label.text
            );
        }
        if !located.is_empty() && !self.help.is_empty() {
            let _ = writeln!(s, "{pad} |");
        }
        for h in &self.help {
            let _ = writeln!(s, "{pad} = help: {h}");
        }
        s
    }
}

fn span_len_on_line(sources: &SourceMap, span: &Span, col: usize, line_chars: usize) -> usize {
    let Some(f) = sources.file_at(span.start) else {
        return 1;
    };
    let start = (span.start - f.base).min(f.text.len());
    let end = (span.end.max(span.start) - f.base).min(f.text.len());
    let text = &f.text[floor_char_boundary(f.text, start)..floor_char_boundary(f.text, end)];
    let first_line = text.split('\n').next().unwrap_or("");
    let n = first_line.trim_end_matches('\r').chars().count();
    n.clamp(1, (line_chars + 1).saturating_sub(col - 1).max(1))
}

/// The closest candidate to `name` by edit distance, if it is close enough to be a likely typo.
pub fn nearest<'a>(name: &str, candidates: impl IntoIterator<Item = &'a str>) -> Option<&'a str> {
    candidates
        .into_iter()
        .map(|c| (strsim::damerau_levenshtein(name, c), c))
        .filter(|(d, c)| *d <= (name.len().max(c.len()) / 3).max(2))
        .min_by_key(|(d, _)| *d)
        .map(|(_, c)| c)
}

/// A help line `did you mean `x`?` when something close exists.
pub fn did_you_mean<'a>(
    name: &str,
    candidates: impl IntoIterator<Item = &'a str>,
) -> Option<String> {
    nearest(name, candidates).map(|c| format!("did you mean `{c}`?"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn locate_counts_lines_and_characters() {
        let mut sm = SourceMap::new();
        sm.add("a.toml".into(), None, "x = 1\n# é\ny = \"ü\"\n".into());
        let b = sm.add("b.toml".into(), None, "z = 2\n".into());
        let (name, line, col, text) = sm.locate(11).unwrap();
        assert_eq!((name, line, col, text), ("a.toml", 3, 1, "y = \"ü\""));
        let (name, line, col, _) = sm.locate(b + 4).unwrap();
        assert_eq!((name, line, col), ("b.toml", 1, 5));
    }

    #[test]
    fn nearest_suggests_close_names_only() {
        assert_eq!(
            nearest("util.tik", ["util.tick", "util.null"]),
            Some("util.tick")
        );
        assert_eq!(nearest("completely", ["util.tick"]), None);
    }
}
