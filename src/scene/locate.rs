//! Source locations for scene errors: byte spans from the TOML parser turned into 1-based line and
//! column, and paths of keys (`objects[2].radius`) looked up in the parsed document.

use crate::error::SceneError;
use std::ops::Range;
use std::path::Path;
use toml_edit::{ImDocument, Item, Table, Value};

/// One step of a key path.
#[derive(Clone, Copy, Debug)]
pub enum Seg<'a> {
    Key(&'a str),
    Index(usize),
}

/// The text of a scene file with its parsed document, for locating keys.
pub struct Locator {
    pub file: String,
    text: String,
    doc: Option<ImDocument<String>>,
}

impl Locator {
    pub fn new(path: &Path, text: &str) -> Self {
        Self {
            file: path.display().to_string(),
            text: text.to_string(),
            doc: ImDocument::parse(text.to_string()).ok(),
        }
    }

    /// 1-based (line, column) of a byte offset (columns count characters).
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let before = &self.text[..offset];
        let line = before.matches('\n').count() + 1;
        let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        (line, col)
    }

    /// The byte offset of the deepest part of `path` that exists in the document (the key itself
    /// when present, else the enclosing key or table).
    fn offset_of(&self, path: &[Seg]) -> usize {
        let Some(doc) = &self.doc else {
            return 0;
        };
        let mut node = Node::Table(doc.as_table());
        let mut best = 0;
        for &seg in path {
            match child(node, seg) {
                Some((next, span)) => {
                    best = span.map_or(best, |r| r.start);
                    node = next;
                }
                None => break,
            }
        }
        best
    }

    /// The dotted path of the innermost key whose text (key through value) contains the byte
    /// `offset`, or of the table whose header does; empty when none does.
    pub fn key_at(&self, offset: usize) -> String {
        let Some(doc) = &self.doc else {
            return String::new();
        };
        let mut best = String::new();
        walk_table(doc.as_table(), "", offset, &mut best);
        best
    }

    /// An error located at `path` (at its key, or at the enclosing table when the key is missing).
    pub fn err(&self, path: &[Seg], message: impl Into<String>) -> SceneError {
        let off = self.offset_of(path);
        let (line, column) = self.line_col(off);
        SceneError::At {
            file: self.file.clone(),
            line,
            column,
            key: path_string(path),
            message: message.into(),
        }
    }
}

/// `objects[2].radius` from a path.
pub fn path_string(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// A place in the parsed document.
#[derive(Clone, Copy)]
enum Node<'a> {
    Item(&'a Item),
    Value(&'a Value),
    Table(&'a Table),
}

/// The child of `node` at `seg`, with the span of its key (or of the element).
fn child<'a>(node: Node<'a>, seg: Seg) -> Option<(Node<'a>, Option<Range<usize>>)> {
    let in_table = |t: &'a Table, k: &str| {
        t.get_key_value(k)
            .map(|(key, it)| (Node::Item(it), key.span()))
    };
    match (node, seg) {
        (Node::Table(t), Seg::Key(k)) | (Node::Item(Item::Table(t)), Seg::Key(k)) => in_table(t, k),
        (Node::Item(Item::ArrayOfTables(a)), Seg::Index(n)) => {
            a.get(n).map(|t| (Node::Table(t), t.span()))
        }
        (Node::Item(Item::Value(v)), s) | (Node::Value(v), s) => match s {
            Seg::Key(k) => v
                .as_inline_table()?
                .get_key_value(k)
                .map(|(key, c)| (Node::Item(c), key.span())),
            Seg::Index(n) => v.as_array()?.get(n).map(|c| (Node::Value(c), c.span())),
        },
        _ => None,
    }
}

fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

fn walk_table(t: &Table, prefix: &str, offset: usize, best: &mut String) {
    if t.span().is_some_and(|r| r.contains(&offset)) {
        *best = prefix.to_string();
    }
    for (key, item) in t.iter() {
        let Some((k, _)) = t.get_key_value(key) else {
            continue;
        };
        let path = join(prefix, key);
        match item {
            Item::Table(sub) => walk_table(sub, &path, offset, best),
            Item::ArrayOfTables(arr) => {
                for (i, sub) in arr.iter().enumerate() {
                    walk_table(sub, &format!("{path}[{i}]"), offset, best);
                }
            }
            Item::Value(v) => {
                let start = k.span().map_or(usize::MAX, |r| r.start);
                let end = v.span().map_or(0, |r| r.end);
                if (start..end).contains(&offset) {
                    *best = path.clone();
                    walk_value(v, &path, offset, best);
                }
            }
            Item::None => {}
        }
    }
}

fn walk_value(v: &Value, prefix: &str, offset: usize, best: &mut String) {
    match v {
        Value::Array(a) => {
            for (i, e) in a.iter().enumerate() {
                if e.span().is_some_and(|r| r.contains(&offset)) {
                    let path = format!("{prefix}[{i}]");
                    *best = path.clone();
                    walk_value(e, &path, offset, best);
                }
            }
        }
        Value::InlineTable(t) => {
            for (key, e) in t.iter() {
                if e.span().is_some_and(|r| r.contains(&offset)) {
                    let path = join(prefix, key);
                    *best = path.clone();
                    walk_value(e, &path, offset, best);
                }
            }
        }
        _ => {}
    }
}
