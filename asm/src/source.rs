//! Where sources come from, and the files a run has loaded.
//!
//! The assembler does no file I/O of its own: it asks a [`SourceProvider`] for bytes.
//! [`FileSystem`] reads the disk (the CLI uses it); [`MemorySources`] holds files in memory (the
//! tests use it). [`Sources`] is the database of the files one run loaded: names, text and line
//! starts, which diagnostics, listings and symbol maps point into through [`Span`]s.

use std::collections::HashMap;
use std::fmt::Write;
use std::ops::Range;
use std::path::{Component, Path, PathBuf};
use std::sync::{Arc, OnceLock};

/// Supplies the bytes of source files.
pub trait SourceProvider {
    /// The contents of the file at `path` (a path as the assembler formed it: the main file's
    /// path as given, an include path joined to the including file's directory and normalized).
    fn read(&self, path: &Path) -> std::io::Result<Vec<u8>>;
}

/// Reads sources from the file system.
#[derive(Clone, Copy, Debug, Default)]
pub struct FileSystem;

impl SourceProvider for FileSystem {
    fn read(&self, path: &Path) -> std::io::Result<Vec<u8>> {
        std::fs::read(path)
    }
}

/// Sources held in memory, keyed by normalized path: tests run without the disk.
#[derive(Clone, Debug, Default)]
pub struct MemorySources {
    files: HashMap<PathBuf, Vec<u8>>,
}

impl MemorySources {
    /// No files.
    pub fn new() -> MemorySources {
        MemorySources::default()
    }

    /// Adds (or replaces) a file.
    pub fn insert(&mut self, path: impl AsRef<Path>, contents: impl Into<Vec<u8>>) {
        self.files.insert(normalize(path.as_ref()), contents.into());
    }

    /// The same set with one more file.
    pub fn with(mut self, path: impl AsRef<Path>, contents: impl Into<Vec<u8>>) -> MemorySources {
        self.insert(path, contents);
        self
    }
}

impl SourceProvider for MemorySources {
    fn read(&self, path: &Path) -> std::io::Result<Vec<u8>> {
        self.files.get(&normalize(path)).cloned().ok_or_else(|| {
            std::io::Error::new(std::io::ErrorKind::NotFound, "No such file or directory")
        })
    }
}

/// `path` with `.` components dropped and `..` applied to the component before it, without
/// touching the disk (so the result is the same for every provider).
pub fn normalize(path: &Path) -> PathBuf {
    let mut out: Vec<Component<'_>> = Vec::new();
    for c in path.components() {
        match c {
            Component::CurDir => {}
            Component::ParentDir => match out.last() {
                Some(Component::Normal(_)) => {
                    out.pop();
                }
                Some(Component::RootDir | Component::Prefix(_)) => {}
                _ => out.push(c),
            },
            _ => out.push(c),
        }
    }
    out.iter().collect()
}

/// Names a file loaded by a run.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct FileId(pub(crate) u32);

/// A byte range in one loaded file.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct Span {
    /// The file.
    pub file: FileId,
    /// First byte.
    pub start: u32,
    /// One past the last byte.
    pub end: u32,
}

impl Span {
    /// The span from the start of `self` to the end of `other` (same file).
    pub fn to(self, other: Span) -> Span {
        if self.file != other.file {
            return self;
        }
        Span {
            file: self.file,
            start: self.start.min(other.start),
            end: self.end.max(other.end),
        }
    }

    /// The byte range.
    pub fn range(self) -> Range<usize> {
        self.start as usize..self.end as usize
    }
}

/// One loaded file.
#[derive(Debug)]
struct SourceFile {
    /// The name diagnostics show: the path with `/` separators.
    name: String,
    path: PathBuf,
    text: Arc<String>,
    line_starts: OnceLock<Vec<u32>>,
}

/// The files one run loaded.
#[derive(Debug, Default)]
pub struct Sources {
    files: Vec<SourceFile>,
}

impl Sources {
    /// No files.
    pub fn new() -> Sources {
        Sources::default()
    }

    /// Adds a file (its text already decoded) and returns its id.
    pub fn add(&mut self, path: &Path, text: String) -> FileId {
        let id = FileId(self.files.len() as u32);
        let name = path.to_string_lossy().replace('\\', "/");
        self.files.push(SourceFile {
            name,
            path: path.to_path_buf(),
            text: Arc::new(text),
            line_starts: OnceLock::new(),
        });
        id
    }

    /// The file already loaded from `path`.
    pub fn find(&self, path: &Path) -> Option<FileId> {
        self.files
            .iter()
            .position(|f| f.path == path)
            .map(|i| FileId(i as u32))
    }

    /// Every loaded file, in load order.
    pub fn ids(&self) -> impl Iterator<Item = FileId> + '_ {
        (0..self.files.len() as u32).map(FileId)
    }

    /// The name diagnostics show.
    pub fn name(&self, id: FileId) -> &str {
        &self.files[id.0 as usize].name
    }

    /// The path the file was read from.
    pub fn path(&self, id: FileId) -> &Path {
        &self.files[id.0 as usize].path
    }

    /// The text.
    pub fn text(&self, id: FileId) -> &str {
        &self.files[id.0 as usize].text
    }

    /// The text, shared.
    pub(crate) fn shared_text(&self, id: FileId) -> Arc<String> {
        Arc::clone(&self.files[id.0 as usize].text)
    }

    /// The text a span covers.
    pub fn slice(&self, span: Span) -> &str {
        &self.text(span.file)[span.range()]
    }

    /// The bytes a span covers (no character-boundary checks: for name lookups).
    #[inline]
    pub(crate) fn bytes(&self, span: Span) -> &[u8] {
        &self.files[span.file.0 as usize].text.as_bytes()[span.range()]
    }

    /// Gives a file its line starts (0, and one past every `\n`) found elsewhere: the lexer
    /// records them as it reads the file. (A file that has them already keeps them.)
    pub(crate) fn set_line_starts(&self, id: FileId, starts: Vec<u32>) {
        let _ = self.files[id.0 as usize].line_starts.set(starts);
    }

    fn line_starts(&self, id: FileId) -> &[u32] {
        let f = &self.files[id.0 as usize];
        f.line_starts.get_or_init(|| {
            std::iter::once(0)
                .chain(f.text.match_indices('\n').map(|(i, _)| i as u32 + 1))
                .collect()
        })
    }

    /// The 0-based line holding byte `offset`.
    fn line_index_of(&self, id: FileId, offset: u32) -> usize {
        let starts = self.line_starts(id);
        match starts.binary_search(&offset) {
            Ok(i) => i,
            Err(i) => i - 1,
        }
    }

    /// The byte range of a 0-based line, without its line end.
    fn line_range_of(&self, id: FileId, line: usize) -> Range<usize> {
        let starts = self.line_starts(id);
        let text = self.text(id);
        let start = starts.get(line).map_or(text.len(), |&s| s as usize);
        let mut end = starts.get(line + 1).map_or(text.len(), |&s| s as usize);
        let bytes = text.as_bytes();
        while end > start && matches!(bytes[end - 1], b'\n' | b'\r') {
            end -= 1;
        }
        start..end
    }

    /// The 1-based line and column (in characters) of byte `offset`.
    pub fn line_col(&self, id: FileId, offset: u32) -> (usize, usize) {
        let line = self.line_index_of(id, offset);
        let range = self.line_range_of(id, line);
        let text = self.text(id);
        let end = (offset as usize).clamp(range.start, range.end.max(range.start));
        let col = text.get(range.start..end).map_or(0, |s| s.chars().count());
        (line + 1, col + 1)
    }

    /// The text of a 1-based line, without its line end.
    pub fn line_text(&self, id: FileId, line: usize) -> &str {
        let range = self.line_range_of(id, line.saturating_sub(1));
        &self.text(id)[range]
    }

    /// `file:line:col` of a span's start.
    pub fn location(&self, span: Span) -> String {
        let (line, col) = self.line_col(span.file, span.start);
        let name = self.name(span.file);
        // Sized once: a symbol map formats one of these for every symbol.
        let mut at = String::with_capacity(name.len() + 22);
        let _ = write!(at, "{name}:{line}:{col}");
        at
    }
}

impl<'a> codespan_reporting::files::Files<'a> for Sources {
    type FileId = FileId;
    type Name = &'a str;
    type Source = &'a str;

    fn name(&'a self, id: FileId) -> Result<&'a str, codespan_reporting::files::Error> {
        self.files
            .get(id.0 as usize)
            .map(|f| f.name.as_str())
            .ok_or(codespan_reporting::files::Error::FileMissing)
    }

    fn source(&'a self, id: FileId) -> Result<&'a str, codespan_reporting::files::Error> {
        self.files
            .get(id.0 as usize)
            .map(|f| f.text.as_str())
            .ok_or(codespan_reporting::files::Error::FileMissing)
    }

    fn line_index(
        &'a self,
        id: FileId,
        byte_index: usize,
    ) -> Result<usize, codespan_reporting::files::Error> {
        if id.0 as usize >= self.files.len() {
            return Err(codespan_reporting::files::Error::FileMissing);
        }
        Ok(self.line_index_of(id, byte_index.min(u32::MAX as usize) as u32))
    }

    fn line_range(
        &'a self,
        id: FileId,
        line_index: usize,
    ) -> Result<Range<usize>, codespan_reporting::files::Error> {
        if id.0 as usize >= self.files.len() {
            return Err(codespan_reporting::files::Error::FileMissing);
        }
        let starts = self.line_starts(id);
        let text_len = self.text(id).len();
        let start = starts.get(line_index).map_or(text_len, |&s| s as usize);
        let end = starts.get(line_index + 1).map_or(text_len, |&s| s as usize);
        Ok(start..end)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalize_applies_dot_dot_lexically() {
        assert_eq!(
            normalize(Path::new("a/b/../c/./d.uasm")),
            PathBuf::from("a/c/d.uasm")
        );
        assert_eq!(
            normalize(Path::new("../x.uasm")),
            PathBuf::from("../x.uasm")
        );
        assert_eq!(normalize(Path::new("/../x")), PathBuf::from("/x"));
    }

    #[test]
    fn line_and_column_count_characters() {
        let mut s = Sources::new();
        let id = s.add(Path::new("t.uasm"), "ab\n\u{e9}x y\r\nlast".into());
        assert_eq!(s.line_col(id, 0), (1, 1));
        assert_eq!(s.line_col(id, 6), (2, 3));
        assert_eq!(s.line_text(id, 2), "\u{e9}x y");
        assert_eq!(s.line_text(id, 3), "last");
        assert_eq!(
            s.location(Span {
                file: id,
                start: 11,
                end: 12
            }),
            "t.uasm:3:2"
        );
    }

    #[test]
    fn memory_sources_find_normalized_paths() {
        let m = MemorySources::new().with("dir/a.uasm", "nop");
        assert_eq!(m.read(Path::new("dir/./x/../a.uasm")).unwrap(), b"nop");
        assert!(m.read(Path::new("a.uasm")).is_err());
    }
}
