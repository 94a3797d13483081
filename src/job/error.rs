//! Why a job file was refused: [`JobError`], every variant naming the file, and the
//! TOML reader's errors placed at their line and field.

use std::fmt;
use std::path::{Path, PathBuf};

use super::location;

/// Why a job file was refused. Every variant names the file; the display is the
/// whole message a user needs (`splash run` exits 2 on any of them).
#[derive(Debug, thiserror::Error)]
pub enum JobError {
    /// The file could not be read.
    #[error("{}: cannot read the job file: {source}", file.display())]
    Read {
        file: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// TOML syntax, an unknown field, a wrong type or a missing field.
    #[error("{0}")]
    Toml(Box<TomlError>),
    /// A value outside its allowed range.
    #[error("{}: field `{field}` = {value} is outside the allowed range {allowed}", file.display())]
    OutOfRange {
        file: PathBuf,
        field: String,
        value: String,
        allowed: String,
    },
    /// A value that is in range but inconsistent (a field the bed kind does not use, a
    /// repeated speed, a missing bed file).
    #[error("{}: field `{field}`: {message}", file.display())]
    Invalid {
        file: PathBuf,
        field: String,
        message: String,
    },
}

/// An error from the TOML reader (syntax, unknown field, wrong type, missing field),
/// placed in the file: ``FILE:LINE:COL: field `bed[0].grain`: MESSAGE`` and the line.
#[derive(Debug)]
pub struct TomlError {
    pub file: PathBuf,
    /// 1-based line and column; `None` for a field missing from the top level.
    pub line: Option<usize>,
    pub column: Option<usize>,
    /// Dotted path of the field or table, where the text shows it.
    pub field: Option<String>,
    /// toml's message (it names unknown and missing keys and the expected type).
    pub message: String,
    /// The offending line, as `    7 | foo = 1`.
    pub snippet: Option<String>,
}

impl fmt::Display for TomlError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let (Some(l), Some(c)) = (self.line, self.column) {
            write!(f, ":{l}:{c}")?;
        }
        write!(f, ": ")?;
        if let Some(field) = &self.field {
            if self.message.starts_with("missing field") {
                write!(f, "in `{field}`: ")?;
            } else {
                write!(f, "field `{field}`: ")?;
            }
        }
        write!(f, "{}", self.message)?;
        if let Some(snip) = &self.snippet {
            write!(f, "\n{snip}")?;
        }
        Ok(())
    }
}

impl JobError {
    /// The job file the error is about.
    pub fn file(&self) -> &Path {
        match self {
            JobError::Toml(t) => &t.file,
            JobError::Read { file, .. }
            | JobError::OutOfRange { file, .. }
            | JobError::Invalid { file, .. } => file,
        }
    }

    /// The dotted field path, where known.
    pub fn field(&self) -> Option<&str> {
        match self {
            JobError::Read { .. } => None,
            JobError::Toml(t) => t.field.as_deref(),
            JobError::OutOfRange { field, .. } | JobError::Invalid { field, .. } => Some(field),
        }
    }
}

pub(super) fn toml_error(file: &Path, text: &str, e: &toml::de::Error) -> JobError {
    let mut message = e.message().trim_end().to_string();
    let (mut line, mut column, mut field, mut snippet) = (None, None, None, None);
    if let Some(span) = e.span() {
        let ctx = location::context(text, span.clone());
        let root_missing = message.starts_with("missing field") && ctx.table.is_empty();
        if !root_missing {
            let (l, c, t) = location::line_col(text, span.start);
            line = Some(l);
            column = Some(c);
            snippet = Some(format!("{l:>5} | {t}"));
            field = if ctx.on_header {
                Some(ctx.table.clone()).filter(|t| !t.is_empty())
            } else {
                ctx.field
            };
        }
        if message.starts_with("unknown field `box_side`") && ctx.table == "params" {
            message += " (the box is set per bed: `box_cm` in each [[bed]])";
        }
    }
    JobError::Toml(Box::new(TomlError {
        file: file.to_path_buf(),
        line,
        column,
        field,
        message,
        snippet,
    }))
}
