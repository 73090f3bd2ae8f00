//! The OpenFOAM case templates shipped in `templates/openfoam/` and the `{{name}}` renderer that
//! fills them. A placeholder without a value is an error, never left in a case.

use std::collections::BTreeMap;

/// Case files rendered from templates: (path inside the case, template text).
pub const CASE_TEMPLATES: &[(&str, &str)] = &[
    (
        "system/controlDict",
        include_str!("../../templates/openfoam/system/controlDict"),
    ),
    (
        "system/fvSchemes",
        include_str!("../../templates/openfoam/system/fvSchemes"),
    ),
    (
        "system/fvSolution",
        include_str!("../../templates/openfoam/system/fvSolution"),
    ),
    (
        "system/decomposeParDict",
        include_str!("../../templates/openfoam/system/decomposeParDict"),
    ),
    (
        "constant/transportProperties",
        include_str!("../../templates/openfoam/constant/transportProperties"),
    ),
    (
        "constant/turbulenceProperties",
        include_str!("../../templates/openfoam/constant/turbulenceProperties"),
    ),
    (
        "0.orig/U",
        include_str!("../../templates/openfoam/0.orig/U"),
    ),
    (
        "0.orig/p",
        include_str!("../../templates/openfoam/0.orig/p"),
    ),
    ("Allrun", include_str!("../../templates/openfoam/Allrun")),
    (
        "Allclean",
        include_str!("../../templates/openfoam/Allclean"),
    ),
];

#[derive(Debug, thiserror::Error, PartialEq, Eq)]
pub enum TemplateError {
    #[error("template {template}: no value for placeholder {{{{{name}}}}} (line {line})")]
    Unfilled {
        template: String,
        name: String,
        line: usize,
    },
    #[error("template {template}: unclosed {{{{ on line {line}")]
    Unclosed { template: String, line: usize },
}

/// Values for the placeholders of one case.
#[derive(Clone, Debug, Default)]
pub struct Vars(BTreeMap<String, String>);

impl Vars {
    pub fn new() -> Self {
        Self::default()
    }

    pub fn set(&mut self, name: &str, value: impl Into<String>) -> &mut Self {
        self.0.insert(name.to_string(), value.into());
        self
    }

    pub fn get(&self, name: &str) -> Option<&str> {
        self.0.get(name).map(String::as_str)
    }
}

/// Replace every `{{name}}` in `text` (named `template` in errors) by its value in `vars`.
pub fn render(template: &str, text: &str, vars: &Vars) -> Result<String, TemplateError> {
    let mut out = String::with_capacity(text.len() + 256);
    let mut rest = text;
    while let Some(open) = rest.find("{{") {
        out.push_str(&rest[..open]);
        let line = text[..text.len() - rest.len() + open]
            .lines()
            .count()
            .max(1);
        let after = &rest[open + 2..];
        let close = after.find("}}").ok_or_else(|| TemplateError::Unclosed {
            template: template.to_string(),
            line,
        })?;
        let name = after[..close].trim();
        let value = vars.get(name).ok_or_else(|| TemplateError::Unfilled {
            template: template.to_string(),
            name: name.to_string(),
            line,
        })?;
        out.push_str(value);
        rest = &after[close + 2..];
    }
    out.push_str(rest);
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn placeholders_are_filled_or_reported() {
        let mut v = Vars::new();
        v.set("nu", "1e-06");
        assert_eq!(render("t", "nu {{nu}};", &v).unwrap(), "nu 1e-06;");
        let e = render("t", "a\nnu {{ mu }};", &v).unwrap_err();
        assert_eq!(
            e,
            TemplateError::Unfilled {
                template: "t".into(),
                name: "mu".into(),
                line: 2
            }
        );
        assert!(e.to_string().contains("{{mu}}"), "{e}");
        assert!(matches!(
            render("t", "x {{nu", &v),
            Err(TemplateError::Unclosed { .. })
        ));
    }
}
