//! Where in a job file a TOML or serde error points: line, column and, as well as a
//! heuristic can tell from the text, the dotted field path (`bed[1].grains`,
//! `speeds_m_s[2]`). toml's own messages for a wrong type ("invalid type: string
//! \"x\", expected f64") name no field; this adds it.

/// Line (1-based), column (1-based, in characters) and the text of the line holding
/// byte `offset` of `text`.
pub(crate) fn line_col(text: &str, offset: usize) -> (usize, usize, &str) {
    let offset = offset.min(text.len());
    let start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let end = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let line = text[..start].matches('\n').count() + 1;
    let col = text[start..offset].chars().count() + 1;
    (line, col, text[start..end].trim_end_matches('\r'))
}

/// The table a line opens, if it is a header: `[impact]` gives ("impact", false),
/// `[[bed]]` gives ("bed", true).
fn header(line: &str) -> Option<(&str, bool)> {
    let t = line.trim();
    let t = t.split('#').next().unwrap_or("").trim();
    if let Some(rest) = t.strip_prefix("[[") {
        return rest.strip_suffix("]]").map(|n| (n.trim(), true));
    }
    if let Some(rest) = t.strip_prefix('[') {
        return rest.strip_suffix(']').map(|n| (n.trim(), false));
    }
    None
}

fn is_bare_key(s: &str) -> bool {
    !s.is_empty()
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-' || c == '.')
}

/// What an error at `span` of `text` is about.
#[derive(Debug, PartialEq, Eq)]
pub(crate) struct Context {
    /// The table the line is in: "" for the root, "impact", "bed[1]".
    pub table: String,
    /// The line is the table's header (errors about the table as a whole).
    pub on_header: bool,
    /// The dotted field path, when the line is `key = value` and the span is the key
    /// or lies in the value; with an element index for one-line arrays.
    pub field: Option<String>,
}

pub(crate) fn context(text: &str, span: std::ops::Range<usize>) -> Context {
    let offset = span.start.min(text.len());
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    // Headers up to and including the error's line.
    let upto = text[offset..].find('\n').map_or(text.len(), |i| offset + i);
    let table = table_of(&text[..upto]);
    let (_, _, line) = line_col(text, offset);
    let on_header = header(line).is_some();
    let field = if on_header {
        None
    } else {
        field_at(line, offset - line_start, &table)
    };
    Context {
        table,
        on_header,
        field,
    }
}

/// The table the last line of `text` is in: its last header, with the element index
/// for an array of tables (`bed[1]`); "" before any header.
fn table_of(text: &str) -> String {
    let mut table = String::new();
    let mut counts: Vec<(String, usize)> = Vec::new();
    for line in text.split('\n') {
        let Some((name, array)) = header(line) else {
            continue;
        };
        table = if array {
            let n = match counts.iter_mut().find(|(k, _)| k == name) {
                Some((_, n)) => {
                    *n += 1;
                    *n
                }
                None => {
                    counts.push((name.to_string(), 0));
                    0
                }
            };
            format!("{name}[{n}]")
        } else {
            name.to_string()
        };
    }
    table
}

/// The dotted path of the field at column `col` of the `key = value` line `line` in
/// `table`, with the element index when `col` lies in a one-line array; `None` for
/// another kind of line.
fn field_at(line: &str, col: usize, table: &str) -> Option<String> {
    let eq = line.find('=')?;
    let key = line[..eq].trim();
    if !is_bare_key(key) {
        return None;
    }
    let path = if table.is_empty() {
        key.to_string()
    } else {
        format!("{table}.{key}")
    };
    let value = &line[eq + 1..];
    let value_start = eq + 1 + (value.len() - value.trim_start().len());
    if col >= value_start && value.trim_start().starts_with('[') {
        if let Some(index) = array_index(line, value_start, col) {
            return Some(format!("{path}[{index}]"));
        }
    }
    Some(path)
}

/// The index of the one-line array element (starting at `value_start`) that column
/// `col` lies in: the commas at depth 1 before it; `None` outside the elements.
fn array_index(line: &str, value_start: usize, col: usize) -> Option<usize> {
    let mut depth = 0i32;
    let mut index = 0usize;
    let mut in_string = false;
    for (i, c) in line.char_indices().skip_while(|(i, _)| *i < value_start) {
        if i >= col {
            return (depth == 1).then_some(index);
        }
        match c {
            '"' => in_string = !in_string,
            '[' | '{' if !in_string => depth += 1,
            ']' | '}' if !in_string => depth -= 1,
            ',' if !in_string && depth == 1 => index += 1,
            _ => {}
        }
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;

    const TEXT: &str = "name = \"a\"\nspeeds_m_s = [1, \"x\", 3]\n[[bed]]\nname = \"x\"\n\
                        [[bed]]\nname = \"y\"\ngrains = \"many\"\n[impact]\nmode = 3\n";

    fn at(needle: &str) -> Context {
        let i = TEXT.find(needle).unwrap();
        context(TEXT, i..i + needle.len())
    }

    #[test]
    fn names_fields_tables_and_array_elements() {
        assert_eq!(at("\"x\",").field.as_deref(), Some("speeds_m_s[1]"));
        assert_eq!(at("\"many\"").field.as_deref(), Some("bed[1].grains"));
        assert_eq!(at("3\n").field.as_deref(), Some("impact.mode"));
        let h = at("[[bed]]\nname = \"y\"");
        assert!(h.on_header);
        assert_eq!(h.table, "bed[1]");
        assert_eq!(h.field, None);
        assert_eq!(at("name = \"a\"").table, "");
    }

    #[test]
    fn line_and_column() {
        let i = TEXT.find("\"many\"").unwrap();
        let (line, col, text) = line_col(TEXT, i);
        assert_eq!((line, col, text), (7, 10, "grains = \"many\""));
    }
}
