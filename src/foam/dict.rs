//! OpenFOAM dictionary text: the FoamFile banner and header, and a small ordered dictionary
//! writer (keyword column padded to 16 characters as OpenFOAM itself writes, `//` comments).

use std::fmt::Write as _;

/// The banner every OpenFOAM file starts with, naming the version the case was written for.
pub const BANNER: &str = r"/*--------------------------------*- C++ -*----------------------------------*\
  =========                 |
  \\      /  F ield         | OpenFOAM: The Open Source CFD Toolbox
   \\    /   O peration     | Version:  v1912
    \\  /    A nd           | Website:  www.openfoam.com
     \\/     M anipulation  |
\*---------------------------------------------------------------------------*/";

/// Closing line OpenFOAM writes at the end of a file.
pub const FOOTER: &str =
    "// ************************************************************************* //";

/// Banner plus `FoamFile { version 2.0; format ascii; class ...; location ...; object ...; }`.
pub fn header(class: &str, location: Option<&str>, object: &str) -> String {
    let mut s = String::new();
    s.push_str(BANNER);
    s.push('\n');
    s.push_str("FoamFile\n{\n");
    s.push_str("    version     2.0;\n");
    s.push_str("    format      ascii;\n");
    let _ = writeln!(s, "    class       {class};");
    if let Some(loc) = location {
        let _ = writeln!(s, "    location    \"{loc}\";");
    }
    let _ = writeln!(s, "    object      {object};");
    s.push_str("}\n");
    s.push_str("// * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * * //\n");
    s
}

/// One entry of a [`Dict`].
#[derive(Clone, Debug, PartialEq)]
pub enum Entry {
    /// `keyword value;` with an optional trailing `// comment`.
    Value {
        key: String,
        value: String,
        comment: Option<String>,
    },
    /// `keyword { ... }`.
    Dict { key: String, dict: Dict },
    /// A `// comment` line of its own.
    Comment(String),
    /// An empty line.
    Blank,
    /// Text written as it is (lists of vertices, `#include` lines), one or more lines.
    Raw(String),
}

/// An ordered OpenFOAM dictionary.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Dict {
    pub entries: Vec<Entry>,
}

impl Dict {
    pub fn new() -> Self {
        Self::default()
    }

    /// `key value;`
    pub fn set(mut self, key: &str, value: impl ToString) -> Self {
        self.entries.push(Entry::Value {
            key: key.to_string(),
            value: value.to_string(),
            comment: None,
        });
        self
    }

    /// `key value; // comment`
    pub fn set_c(mut self, key: &str, value: impl ToString, comment: &str) -> Self {
        self.entries.push(Entry::Value {
            key: key.to_string(),
            value: value.to_string(),
            comment: Some(comment.to_string()),
        });
        self
    }

    pub fn sub(mut self, key: &str, dict: Dict) -> Self {
        self.entries.push(Entry::Dict {
            key: key.to_string(),
            dict,
        });
        self
    }

    pub fn comment(mut self, text: &str) -> Self {
        self.entries.push(Entry::Comment(text.to_string()));
        self
    }

    pub fn blank(mut self) -> Self {
        self.entries.push(Entry::Blank);
        self
    }

    pub fn raw(mut self, text: impl Into<String>) -> Self {
        self.entries.push(Entry::Raw(text.into()));
        self
    }

    /// The entries as they appear inside a file (no header), indented by `indent` levels.
    pub fn to_text(&self, indent: usize) -> String {
        let mut s = String::new();
        self.write_into(&mut s, indent);
        s
    }

    fn write_into(&self, s: &mut String, indent: usize) {
        let pad = "    ".repeat(indent);
        for e in &self.entries {
            match e {
                Entry::Value {
                    key,
                    value,
                    comment,
                } => {
                    let _ = write!(s, "{pad}{key:<15} {value};");
                    if let Some(c) = comment {
                        let _ = write!(s, " // {c}");
                    }
                    s.push('\n');
                }
                Entry::Dict { key, dict } => {
                    let _ = writeln!(s, "{pad}{key}\n{pad}{{");
                    dict.write_into(s, indent + 1);
                    let _ = writeln!(s, "{pad}}}");
                }
                Entry::Comment(c) => {
                    for line in c.lines() {
                        let _ = writeln!(s, "{pad}// {line}");
                    }
                }
                Entry::Blank => s.push('\n'),
                Entry::Raw(text) => {
                    for line in text.lines() {
                        if line.is_empty() {
                            s.push('\n');
                        } else {
                            let _ = writeln!(s, "{pad}{line}");
                        }
                    }
                }
            }
        }
    }
}

/// A whole file: header, dictionary body, footer.
pub fn file(class: &str, location: Option<&str>, object: &str, body: &Dict) -> String {
    let mut s = header(class, location, object);
    s.push('\n');
    s.push_str(&body.to_text(0));
    s.push('\n');
    s.push_str(FOOTER);
    s.push('\n');
    s
}

/// A number as OpenFOAM reads it, with enough digits to round-trip an f64.
pub fn num(x: f64) -> String {
    if x == 0.0 {
        return "0".to_string();
    }
    let a = x.abs();
    if (1e-3..1e6).contains(&a) {
        let s = format!("{x}");
        if s.len() <= 12 {
            return s;
        }
    }
    let s = format!("{x:e}");
    // Rust writes 1e-6 as "1e-6"; OpenFOAM reads both, but users expect e-06-style exponents.
    match s.split_once('e') {
        Some((m, e)) => {
            let (sign, digits) = match e.strip_prefix('-') {
                Some(d) => ("-", d),
                None => ("", e),
            };
            format!("{m}e{sign}{digits:0>2}")
        }
        None => s,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dictionaries_are_written_in_openfoam_layout() {
        let d = Dict::new()
            .set_c("nu", num(1e-6), "= mu/rho")
            .sub("inlet", Dict::new().set("type", "patch"));
        let t = d.to_text(0);
        assert_eq!(
            t,
            "nu              1e-06; // = mu/rho\ninlet\n{\n    type            patch;\n}\n"
        );
        let f = file("dictionary", Some("system"), "x", &d);
        assert!(f.starts_with("/*----"));
        assert!(f.contains("    location    \"system\";\n"));
        assert!(f.trim_end().ends_with(FOOTER));
    }

    #[test]
    fn numbers_round_trip() {
        for x in [1e-6, 0.001, 1.5, 2.5e-13, -3.2e7, 1.0 / 3.0, 5.345e-6] {
            let s = num(x);
            assert_eq!(s.parse::<f64>().unwrap(), x, "{s}");
        }
        assert_eq!(num(1e-6), "1e-06");
        assert_eq!(num(12.0), "12");
    }
}
