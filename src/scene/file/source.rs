//! The scene text: reading it from a file, line numbers and toml's messages for errors, the
//! folder asset paths are relative to, and how far a parse goes.

use std::ops::Range;
use std::path::Path;

/// How far a parse goes.
#[derive(Clone, Copy, PartialEq, Eq)]
pub(super) enum Depth {
    /// Everything: maps generated or loaded, meshes built.
    Build,
    /// Checks only: glint materials over a 1×1 stand-in map, OBJ files not read, spheres
    /// coarse (see [`super::validate`]).
    Validate,
}

/// The scene text being parsed and what every section's parser needs from it.
pub(super) struct Source<'a> {
    /// The whole file, for line numbers.
    pub text: &'a str,
    /// The folder relative asset paths resolve against.
    pub base: &'a Path,
    pub depth: Depth,
}

impl Source<'_> {
    /// `msg` prefixed with the line `span` starts on: `"12: msg"`.
    pub fn at(&self, span: Range<usize>, msg: String) -> String {
        format!("{}: {msg}", line_of(self.text, span.start))
    }
}

/// The 1-based line of byte offset `pos` in `text`.
pub(super) fn line_of(text: &str, pos: usize) -> usize {
    text[..pos.min(text.len())].matches('\n').count() + 1
}

/// Reads a file of at most `max` bytes as UTF-8, refusing anything but a regular file (a
/// FIFO or device would block or never end). `what` names it in errors.
pub(crate) fn read_regular_file(path: &Path, max: u64, what: &str) -> Result<String, String> {
    use std::io::Read;
    let fail = |m: String| format!("cannot read {what} '{}': {m}", path.display());
    let meta = std::fs::metadata(path).map_err(|e| fail(e.to_string()))?;
    if !meta.is_file() {
        return Err(fail("it is not a regular file".into()));
    }
    if meta.len() > max {
        return Err(fail(format!(
            "it is {} bytes, more than the {max} allowed",
            meta.len()
        )));
    }
    let mut text = String::new();
    std::fs::File::open(path)
        .and_then(|f| f.take(max + 1).read_to_string(&mut text))
        .map_err(|e| fail(e.to_string()))?;
    if text.len() as u64 > max {
        return Err(fail(format!("it grew past the {max} bytes allowed")));
    }
    Ok(text)
}

/// What a toml error says about `text`: its message or, where toml gives none (as for a
/// stray carriage return or a missing value), the column and what stands there.
pub(super) fn toml_message(e: &toml::de::Error, text: &str) -> String {
    let msg = e.message().trim();
    if !msg.is_empty() {
        return msg.to_string();
    }
    let Some(at) = e.span().map(|s| s.start.min(text.len())) else {
        return "invalid TOML syntax".to_string();
    };
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    let column = text[line_start..at].chars().count() + 1;
    let found = match text[at..].chars().next() {
        None => "the file ends where a value or key is expected".to_string(),
        Some('\r') => "a carriage return (\\r) not followed by a newline".to_string(),
        Some(c) => format!("unexpected {c:?}"),
    };
    format!("invalid TOML syntax at column {column}: {found}")
}
