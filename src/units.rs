//! Physical quantities written with units ("5.345 um", "1 mPa s", "2650 kg/m3") converted to SI.
//!
//! A unit expression is a product of unit tokens separated by spaces, `*` or `·`, with at most
//! one `/` (everything after it is in the denominator). A token is an optional SI prefix and a
//! base unit, with an optional integer power written `m3`, `m^3` or `m³`. The result is a factor
//! to SI and the exponents of metre, kilogram, second; each [`Kind`] checks the exponents so that
//! "1 mPa s" is accepted as a viscosity and rejected as a length.

use std::fmt;

/// Exponents of (m, kg, s).
type Dimension = [i32; 3];

/// What a quantity measures; fixes the dimension it must have.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    Length,
    Time,
    Velocity,
    Acceleration,
    Pressure,
    /// Pressure gradient or body force per volume, Pa/m.
    PressureGradient,
    /// Dynamic viscosity, Pa s.
    Viscosity,
    /// Mass density, kg/m³.
    Density,
    /// Elastic modulus, Pa (same dimension as pressure).
    Modulus,
    /// Permeability, m² (also written in darcy, "mD").
    Permeability,
    /// A pure number; accepts "%" and "ppm".
    Dimensionless,
}

impl Kind {
    fn dimension(self) -> Dimension {
        match self {
            Kind::Length => [1, 0, 0],
            Kind::Time => [0, 0, 1],
            Kind::Velocity => [1, 0, -1],
            Kind::Acceleration => [1, 0, -2],
            Kind::Pressure | Kind::Modulus => [-1, 1, -2],
            Kind::PressureGradient => [-2, 1, -2],
            Kind::Viscosity => [-1, 1, -1],
            Kind::Density => [-3, 1, 0],
            Kind::Permeability => [2, 0, 0],
            Kind::Dimensionless => [0, 0, 0],
        }
    }

    /// The noun used in error messages ("expected a length such as '5.345 um'").
    pub fn noun(self) -> &'static str {
        match self {
            Kind::Length => "a length",
            Kind::Time => "a time",
            Kind::Velocity => "a velocity",
            Kind::Acceleration => "an acceleration",
            Kind::Pressure => "a pressure",
            Kind::PressureGradient => "a pressure gradient",
            Kind::Viscosity => "a viscosity",
            Kind::Density => "a density",
            Kind::Modulus => "a modulus",
            Kind::Permeability => "a permeability",
            Kind::Dimensionless => "a number",
        }
    }

    /// A typical value, shown in error messages.
    pub fn example(self) -> &'static str {
        match self {
            Kind::Length => "5.345 um",
            Kind::Time => "0.5 s",
            Kind::Velocity => "0.1 mm/s",
            Kind::Acceleration => "9.81 m/s2",
            Kind::Pressure => "1 Pa",
            Kind::PressureGradient => "1000 Pa/m",
            Kind::Viscosity => "1 mPa s",
            Kind::Density => "2650 kg/m3",
            Kind::Modulus => "5 MPa",
            Kind::Permeability => "100 mD",
            Kind::Dimensionless => "0.01",
        }
    }

    /// The SI unit the value is stored in.
    pub fn si_unit(self) -> &'static str {
        match self {
            Kind::Length => "m",
            Kind::Time => "s",
            Kind::Velocity => "m/s",
            Kind::Acceleration => "m/s2",
            Kind::Pressure | Kind::Modulus => "Pa",
            Kind::PressureGradient => "Pa/m",
            Kind::Viscosity => "Pa s",
            Kind::Density => "kg/m3",
            Kind::Permeability => "m2",
            Kind::Dimensionless => "",
        }
    }
}

/// Why a quantity string was not accepted.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum UnitError {
    #[error("expected {noun} such as '{example}', got '{got}'")]
    MissingUnit {
        noun: &'static str,
        example: &'static str,
        got: String,
    },
    #[error("expected {noun} such as '{example}', got '{got}' ({why})")]
    Malformed {
        noun: &'static str,
        example: &'static str,
        got: String,
        why: String,
    },
    #[error("expected {noun} such as '{example}', got '{got}', which is {found}")]
    WrongDimension {
        noun: &'static str,
        example: &'static str,
        got: String,
        found: String,
    },
}

/// Base units: symbol, factor to SI, dimension.
const BASE_UNITS: &[(&str, f64, Dimension)] = &[
    ("m", 1.0, [1, 0, 0]),
    ("g", 1e-3, [0, 1, 0]),
    ("s", 1.0, [0, 0, 1]),
    ("min", 60.0, [0, 0, 1]),
    ("h", 3600.0, [0, 0, 1]),
    ("Pa", 1.0, [-1, 1, -2]),
    ("N", 1.0, [1, 1, -2]),
    ("bar", 1e5, [-1, 1, -2]),
    ("psi", 6894.757293168, [-1, 1, -2]),
    ("P", 0.1, [-1, 1, -1]),
    ("L", 1e-3, [3, 0, 0]),
    ("l", 1e-3, [3, 0, 0]),
    ("D", 9.869233e-13, [2, 0, 0]),
    ("darcy", 9.869233e-13, [2, 0, 0]),
];

/// Whole tokens that are not prefix + base (checked first).
const SPECIAL_TOKENS: &[(&str, f64, Dimension)] = &[
    ("%", 0.01, [0, 0, 0]),
    ("ppm", 1e-6, [0, 0, 0]),
    ("um", 1e-6, [1, 0, 0]),
    ("µm", 1e-6, [1, 0, 0]),
    ("μm", 1e-6, [1, 0, 0]),
    ("micron", 1e-6, [1, 0, 0]),
    ("microns", 1e-6, [1, 0, 0]),
    ("ms", 1e-3, [0, 0, 1]),
    ("min", 60.0, [0, 0, 1]),
];

const PREFIXES: &[(&str, f64)] = &[
    ("p", 1e-12),
    ("n", 1e-9),
    ("u", 1e-6),
    ("µ", 1e-6),
    ("μ", 1e-6),
    ("m", 1e-3),
    ("c", 1e-2),
    ("d", 1e-1),
    ("k", 1e3),
    ("M", 1e6),
    ("G", 1e9),
];

/// Parse `text` as a quantity of `kind` and return its value in SI units.
pub fn parse_quantity(text: &str, kind: Kind) -> Result<f64, UnitError> {
    let trimmed = text.trim();
    let (number, unit) = split_number(trimmed);
    let malformed = |why: String| UnitError::Malformed {
        noun: kind.noun(),
        example: kind.example(),
        got: trimmed.to_string(),
        why,
    };
    let value: f64 = number
        .parse()
        .map_err(|_| malformed("it does not start with a number".into()))?;
    if !value.is_finite() {
        return Err(malformed("the number is not finite".into()));
    }
    let unit = unit.trim();
    if unit.is_empty() {
        if kind == Kind::Dimensionless {
            return Ok(value);
        }
        return Err(UnitError::MissingUnit {
            noun: kind.noun(),
            example: kind.example(),
            got: trimmed.to_string(),
        });
    }
    let (factor, dim) = parse_unit(unit).map_err(malformed)?;
    if dim != kind.dimension() {
        return Err(UnitError::WrongDimension {
            noun: kind.noun(),
            example: kind.example(),
            got: trimmed.to_string(),
            found: describe_dimension(dim),
        });
    }
    let si = value * factor;
    if !si.is_finite() {
        return Err(malformed(format!(
            "it overflows in {} ({value:e} x {factor:e})",
            kind.si_unit()
        )));
    }
    Ok(si)
}

/// Split "5.345 um" into ("5.345", " um"); also "5.345um".
fn split_number(text: &str) -> (&str, &str) {
    let bytes = text.as_bytes();
    let mut end = 0;
    while end < bytes.len() {
        let c = bytes[end] as char;
        let exponent_sign =
            (c == '+' || c == '-') && end > 0 && matches!(bytes[end - 1] as char, 'e' | 'E');
        let exponent_mark = (c == 'e' || c == 'E')
            && end > 0
            && bytes[end - 1].is_ascii_digit()
            && bytes
                .get(end + 1)
                .is_some_and(|&b| b.is_ascii_digit() || b == b'-' || b == b'+');
        if c.is_ascii_digit()
            || c == '.'
            || ((c == '+' || c == '-') && end == 0)
            || exponent_sign
            || exponent_mark
        {
            end += 1;
        } else {
            break;
        }
    }
    (&text[..end], &text[end..])
}

/// Parse a unit expression into (factor to SI, dimension).
fn parse_unit(unit: &str) -> Result<(f64, Dimension), String> {
    let mut parts = unit.splitn(2, '/');
    let numerator = parts.next().unwrap_or("");
    let denominator = parts.next();
    if denominator.is_some_and(|d| d.contains('/')) {
        return Err(format!("unit '{unit}' has more than one '/'"));
    }
    let mut factor = 1.0;
    let mut dim = [0; 3];
    for (text, sign) in [(numerator, 1), (denominator.unwrap_or(""), -1)] {
        if sign == -1 && denominator.is_some() && text.trim().is_empty() {
            return Err(format!("unit '{unit}' has nothing after '/'"));
        }
        for token in text
            .split(|c: char| c.is_whitespace() || c == '*' || c == '·')
            .filter(|t| !t.is_empty())
        {
            let (f, d) = parse_token(token)?;
            factor *= f.powi(sign);
            for a in 0..3 {
                dim[a] += sign * d[a];
            }
        }
    }
    Ok((factor, dim))
}

/// One token: prefix + base unit + optional power.
fn parse_token(token: &str) -> Result<(f64, Dimension), String> {
    let (symbol, power) = split_power(token)?;
    let (factor, dim) = lookup_symbol(symbol).ok_or_else(|| format!("unknown unit '{symbol}'"))?;
    Ok((
        factor.powi(power),
        [dim[0] * power, dim[1] * power, dim[2] * power],
    ))
}

fn split_power(token: &str) -> Result<(&str, i32), String> {
    let superscripts = [('²', 2), ('³', 3)];
    for (c, p) in superscripts {
        if let Some(stripped) = token.strip_suffix(c) {
            return Ok((stripped, p));
        }
    }
    let body = token.trim_end_matches(|c: char| c.is_ascii_digit() || c == '-');
    let digits = &token[body.len()..];
    let body = body.strip_suffix('^').unwrap_or(body);
    if digits.is_empty() {
        return Ok((body, 1));
    }
    let power: i32 = digits
        .parse()
        .map_err(|_| format!("bad power '{digits}' in unit '{token}'"))?;
    if body.is_empty() {
        return Err(format!("unit token '{token}' has a power but no unit"));
    }
    Ok((body, power))
}

fn lookup_symbol(symbol: &str) -> Option<(f64, Dimension)> {
    if let Some(&(_, f, d)) = SPECIAL_TOKENS.iter().find(|(s, _, _)| *s == symbol) {
        return Some((f, d));
    }
    if let Some(&(_, f, d)) = BASE_UNITS.iter().find(|(s, _, _)| *s == symbol) {
        return Some((f, d));
    }
    for &(prefix, pf) in PREFIXES {
        if let Some(rest) = symbol.strip_prefix(prefix) {
            if let Some(&(_, f, d)) = BASE_UNITS.iter().find(|(s, _, _)| *s == rest) {
                return Some((pf * f, d));
            }
        }
    }
    None
}

fn describe_dimension(dim: Dimension) -> String {
    for kind in [
        Kind::Length,
        Kind::Time,
        Kind::Velocity,
        Kind::Acceleration,
        Kind::Pressure,
        Kind::PressureGradient,
        Kind::Viscosity,
        Kind::Density,
        Kind::Permeability,
        Kind::Dimensionless,
    ] {
        if kind.dimension() == dim {
            return kind.noun().to_string();
        }
    }
    let mut parts = Vec::new();
    for (sym, e) in ["m", "kg", "s"].iter().zip(dim) {
        match e {
            0 => {}
            1 => parts.push(sym.to_string()),
            e => parts.push(format!("{sym}^{e}")),
        }
    }
    format!("a quantity in {}", parts.join(" "))
}

/// Format an SI value with a readable unit for reports (lengths in µm, etc.).
pub struct Pretty(pub f64, pub Kind);

impl fmt::Display for Pretty {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Pretty(v, kind) = *self;
        match kind {
            Kind::Length if v.abs() < 1e-3 => write!(f, "{:.4} um", v * 1e6),
            Kind::Length => write!(f, "{:.4} mm", v * 1e3),
            Kind::Permeability => write!(f, "{:.4} mD", v / 9.869233e-16),
            Kind::Viscosity => write!(f, "{:.4} mPa s", v * 1e3),
            _ => write!(f, "{v:.6e} {}", kind.si_unit()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.abs().max(1e-300)
    }

    #[test]
    fn common_quantities() {
        assert!(close(
            parse_quantity("5.345 um", Kind::Length).unwrap(),
            5.345e-6
        ));
        assert!(close(
            parse_quantity("5.345um", Kind::Length).unwrap(),
            5.345e-6
        ));
        assert!(close(
            parse_quantity("5.345 µm", Kind::Length).unwrap(),
            5.345e-6
        ));
        assert!(close(
            parse_quantity("1 mPa s", Kind::Viscosity).unwrap(),
            1e-3
        ));
        assert!(close(
            parse_quantity("1 cP", Kind::Viscosity).unwrap(),
            1e-3
        ));
        assert!(close(
            parse_quantity("2650 kg/m3", Kind::Density).unwrap(),
            2650.0
        ));
        assert!(close(
            parse_quantity("2.65 g/cm3", Kind::Density).unwrap(),
            2650.0
        ));
        assert!(close(
            parse_quantity("0.1 mm/s", Kind::Velocity).unwrap(),
            1e-4
        ));
        assert!(close(parse_quantity("1 Pa", Kind::Pressure).unwrap(), 1.0));
        assert!(close(
            parse_quantity("9.81 m/s^2", Kind::Acceleration).unwrap(),
            9.81
        ));
        assert!(close(
            parse_quantity("9.81 m/s²", Kind::Acceleration).unwrap(),
            9.81
        ));
        assert!(close(parse_quantity("5 MPa", Kind::Modulus).unwrap(), 5e6));
        assert!(close(
            parse_quantity("100 mD", Kind::Permeability).unwrap(),
            9.869233e-14
        ));
        assert!(close(
            parse_quantity("1e3 Pa/m", Kind::PressureGradient).unwrap(),
            1e3
        ));
        assert!(close(parse_quantity("2 min", Kind::Time).unwrap(), 120.0));
        assert!(close(parse_quantity("5e-8 s", Kind::Time).unwrap(), 5e-8));
        assert!(close(
            parse_quantity("10 %", Kind::Dimensionless).unwrap(),
            0.1
        ));
        assert!(close(
            parse_quantity("0.01", Kind::Dimensionless).unwrap(),
            0.01
        ));
        assert!(close(
            parse_quantity("-1.5e-3 m", Kind::Length).unwrap(),
            -1.5e-3
        ));
    }

    #[test]
    fn errors_say_what_was_expected() {
        assert_eq!(
            parse_quantity("5.345", Kind::Length)
                .unwrap_err()
                .to_string(),
            "expected a length such as '5.345 um', got '5.345'"
        );
        assert_eq!(
            parse_quantity("1 mPa s", Kind::Length)
                .unwrap_err()
                .to_string(),
            "expected a length such as '5.345 um', got '1 mPa s', which is a viscosity"
        );
        assert_eq!(
            parse_quantity("1 furlong", Kind::Length)
                .unwrap_err()
                .to_string(),
            "expected a length such as '5.345 um', got '1 furlong' (unknown unit 'furlong')"
        );
        assert_eq!(
            parse_quantity("um", Kind::Length).unwrap_err().to_string(),
            "expected a length such as '5.345 um', got 'um' (it does not start with a number)"
        );
    }
}
