//! From YAML text to a [`Manifest`]: version first, then typed fields with key paths in errors.

use super::error::ManifestError;
use super::raw::{Manifest, MANIFEST_VERSION};
use std::path::Path;

/// Deepest nesting of YAML collections a manifest may have. A manifest nests four or five
/// levels; the YAML parser takes time quadratic in the depth (128 KB of `[` took 26 s), so
/// deeper text is refused before it is parsed.
pub const MAX_YAML_DEPTH: usize = 64;

/// Parse manifest text. `file` names the source in messages.
pub fn parse_manifest(text: &str, file: &Path) -> Result<Manifest, ManifestError> {
    if let Some((line, column)) = first_too_deep(text, MAX_YAML_DEPTH) {
        return Err(ManifestError::invalid(
            file,
            format!(
                "not valid YAML: nested deeper than {MAX_YAML_DEPTH} levels at line {line}, \
                 column {column} (a manifest nests a few levels)"
            ),
        ));
    }
    let value: serde_yaml::Value = serde_yaml::from_str(text)
        .map_err(|e| ManifestError::invalid(file, format!("not valid YAML: {e}")))?;
    check_version(&value, file)?;
    let deserializer = serde_yaml::Deserializer::from_str(text);
    serde_path_to_error::deserialize(deserializer).map_err(|e| {
        let path = e.path().to_string();
        let inner = strip_yaml_path(&strip_location(&e.inner().to_string()), &path);
        let location = e
            .inner()
            .location()
            .map(|l| format!(" (line {}, column {})", l.line(), l.column()))
            .unwrap_or_default();
        let message = if path == "." || path.is_empty() {
            format!("{inner}{location}")
        } else {
            format!("{path}: {inner}{location}")
        };
        ManifestError::invalid(file, message)
    })
}

/// The version key is checked before anything else, so that a future format gets a clear
/// message rather than a list of unknown keys.
fn check_version(value: &serde_yaml::Value, file: &Path) -> Result<(), ManifestError> {
    let mapping = value.as_mapping().ok_or_else(|| {
        ManifestError::invalid(
            file,
            "expected a mapping of keys (version, name, image, ...) at the top level",
        )
    })?;
    match mapping.get("version") {
        None => Err(ManifestError::invalid(
            file,
            format!("version: missing; this poretrap reads manifests with `version: {MANIFEST_VERSION}`"),
        )),
        Some(v) if v.as_u64() == Some(MANIFEST_VERSION as u64) => Ok(()),
        Some(v) => Err(ManifestError::invalid(
            file,
            format!(
                "version: expected {MANIFEST_VERSION}, got {}; this poretrap reads manifest version {MANIFEST_VERSION}",
                serde_yaml::to_string(v).unwrap_or_default().trim()
            ),
        )),
    }
}

/// The line and column (1-based) where the nesting of `text` first goes past `limit` levels, or
/// `None`. One pass over the text, without parsing: a level is an indentation step of block
/// collections, a `- ` or `? ` entry opening on the line, or an open `[` or `{`. Quoted scalars
/// and comments are skipped; a quote opens a scalar only where a token may start, as in YAML.
/// The count may exceed the parser's (an unbalanced bracket in a plain scalar counts), never
/// fall short of it, which is all a limit far above real manifests needs.
fn first_too_deep(text: &str, limit: usize) -> Option<(usize, usize)> {
    #[derive(PartialEq)]
    enum Quote {
        None,
        Single,
        Double,
    }
    let mut quote = Quote::None;
    let mut flow = 0usize;
    let mut block: Vec<usize> = Vec::new();
    for (lineno, line) in text.split('\n').enumerate() {
        let bytes = line.as_bytes();
        let mut i = 0;
        if quote == Quote::None && flow == 0 {
            let indent = bytes.iter().take_while(|&&b| b == b' ').count();
            let rest = &bytes[indent..];
            if rest.is_empty() || rest[0] == b'#' || rest == b"\r" {
                continue;
            }
            while block.last().is_some_and(|&top| top >= indent) {
                block.pop();
            }
            block.push(indent);
            i = indent;
            // "- - x": each entry indicator opens one more level on the same line
            while i < bytes.len()
                && matches!(bytes[i], b'-' | b'?')
                && bytes.get(i + 1).is_none_or(|b| b.is_ascii_whitespace())
            {
                i += 1;
                while i < bytes.len() && (bytes[i] == b' ' || bytes[i] == b'\t') {
                    i += 1;
                }
                block.push(i);
                if block.len() > limit {
                    return Some((lineno + 1, i + 1));
                }
            }
            if block.len() > limit {
                return Some((lineno + 1, i + 1));
            }
        }
        while i < bytes.len() {
            let b = bytes[i];
            match quote {
                Quote::Single => {
                    if b == b'\'' {
                        if bytes.get(i + 1) == Some(&b'\'') {
                            i += 1;
                        } else {
                            quote = Quote::None;
                        }
                    }
                }
                Quote::Double => match b {
                    b'\\' => i += 1,
                    b'"' => quote = Quote::None,
                    _ => {}
                },
                Quote::None => {
                    let token_start =
                        i == 0 || matches!(bytes[i - 1], b' ' | b'\t' | b'[' | b'{' | b',');
                    match b {
                        b'#' if i == 0 || matches!(bytes[i - 1], b' ' | b'\t') => break,
                        b'\'' if token_start => quote = Quote::Single,
                        b'"' if token_start => quote = Quote::Double,
                        b'[' | b'{' => {
                            flow += 1;
                            if block.len() + flow > limit {
                                return Some((lineno + 1, i + 1));
                            }
                        }
                        b']' | b'}' => flow = flow.saturating_sub(1),
                        _ => {}
                    }
                }
            }
            i += 1;
        }
    }
    None
}

/// serde_yaml appends " at line L column C" to messages; we print the location our own way.
fn strip_location(message: &str) -> String {
    match message.rfind(" at line ") {
        Some(i) => message[..i].to_string(),
        None => message.to_string(),
    }
}

/// serde_yaml starts some messages with its own (sometimes shorter) key path; ours is exact.
fn strip_yaml_path(message: &str, path: &str) -> String {
    let mut prefix = path;
    loop {
        if let Some(rest) = message.strip_prefix(&format!("{prefix}: ")) {
            return rest.to_string();
        }
        match prefix.rfind('.') {
            Some(i) => prefix = &prefix[..i],
            None => return message.to_string(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn deep_nesting_is_refused_before_the_yaml_parser_sees_it() {
        let text = format!("version: 1\nname: {}", "[".repeat(128 * 1024));
        let start = std::time::Instant::now();
        let e = parse_manifest(&text, Path::new("deep.yaml")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "deep.yaml: not valid YAML: nested deeper than 64 levels at line 2, column 70 (a \
             manifest nests a few levels)"
        );
        // reported, not asserted: a test never passes because a timer was generous
        eprintln!("refused in {:?}", start.elapsed());
        let mut blocks = String::from("version: 1\n");
        for level in 0..70 {
            blocks.push_str(&format!("{}k{level}:\n", "  ".repeat(level)));
        }
        let e = parse_manifest(&blocks, Path::new("b.yaml")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "b.yaml: not valid YAML: nested deeper than 64 levels at line 66, column 129 (a \
             manifest nests a few levels)"
        );
        let dashes = format!("version: 1\nx: {}\n", "- ".repeat(100));
        assert!(
            first_too_deep(&dashes, 64).is_none(),
            "a plain scalar of dashes"
        );
        let dashes = format!("{}1\n", "- ".repeat(100));
        assert_eq!(first_too_deep(&dashes, 64), Some((1, 129)));
    }

    #[test]
    fn brackets_in_quotes_and_comments_are_not_nesting() {
        let deep = "[".repeat(100);
        for text in [
            format!("version: 1\nname: '{deep}'\n"),
            format!("version: 1\nname: \"{deep}\\\" {deep}\"\n"),
            format!("version: 1 # {deep}\n"),
            format!("# {deep}\nversion: 1\n"),
            format!("version: 1\nname: 'it''s {deep}\n  still quoted'\n"),
            format!("version: 1\nname: [[[a, b], c], \"{deep}\"]\n"),
        ] {
            assert_eq!(first_too_deep(&text, 64), None, "{text}");
        }
        // a quote in the middle of a plain scalar opens nothing
        let text = format!("version: 1\nname: it's\nx: {deep}\n");
        assert_eq!(first_too_deep(&text, 64), Some((3, 67)));
    }
}
