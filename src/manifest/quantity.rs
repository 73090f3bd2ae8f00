//! Manifest values with units: deserialised from strings like "5.345 um", kept with their text.

use crate::units::{parse_quantity, Kind};
use serde::{de, Deserialize, Deserializer, Serialize, Serializer};
use std::fmt;

macro_rules! quantity {
    ($(#[$doc:meta])* $name:ident, $kind:expr) => {
        $(#[$doc])*
        #[derive(Clone, Debug, PartialEq)]
        pub struct $name {
            /// As written in the manifest (kept for plan.yaml and reports).
            pub text: String,
            /// Value in SI units.
            pub si: f64,
        }

        impl $name {
            pub const KIND: Kind = $kind;

            /// Parse a default or a test value; panics only on a literal the code itself wrote wrong.
            pub fn parse(text: &str) -> Result<Self, crate::units::UnitError> {
                Ok($name { text: text.to_string(), si: parse_quantity(text, $kind)? })
            }

            pub fn default_of(text: &'static str) -> Self {
                Self::parse(text).expect("built-in default quantity parses")
            }
        }

        impl Serialize for $name {
            fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                s.serialize_str(&self.text)
            }
        }

        impl<'de> Deserialize<'de> for $name {
            fn deserialize<D: Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
                d.deserialize_any(QuantityVisitor($kind)).map(|(text, si)| $name { text, si })
            }
        }

        impl schemars::JsonSchema for $name {
            fn schema_name() -> String {
                stringify!($name).to_string()
            }
            fn json_schema(_: &mut schemars::gen::SchemaGenerator) -> schemars::schema::Schema {
                let mut schema = schemars::schema::SchemaObject {
                    instance_type: Some(schemars::schema::InstanceType::String.into()),
                    ..Default::default()
                };
                schema.metadata().description = Some(format!(
                    "{} with units, e.g. '{}' (stored in {})",
                    $kind.noun(),
                    $kind.example(),
                    $kind.si_unit()
                ));
                schema.string().pattern =
                    Some(r"^\s*[-+]?[0-9]*\.?[0-9]+([eE][-+]?[0-9]+)?\s*\S.*$".to_string());
                schema.into()
            }
        }
    };
}

quantity!(
    /// A length, m.
    Length, Kind::Length);
quantity!(
    /// A pressure, Pa.
    Pressure, Kind::Pressure);
quantity!(
    /// A pressure gradient or body force density, Pa/m.
    PressureGradient, Kind::PressureGradient);
quantity!(
    /// A dynamic viscosity, Pa s.
    Viscosity, Kind::Viscosity);
quantity!(
    /// A mass density, kg/m³.
    Density, Kind::Density);
quantity!(
    /// A time, s.
    Time, Kind::Time);
quantity!(
    /// A velocity, m/s.
    Velocity, Kind::Velocity);
quantity!(
    /// An elastic modulus, Pa.
    Modulus, Kind::Modulus);
quantity!(
    /// A pure number or a percentage ("0.5 %").
    Fraction, Kind::Dimensionless);

/// Accepts a string with units; turns bare numbers into the "expected ... got" message.
struct QuantityVisitor(Kind);

impl<'de> de::Visitor<'de> for QuantityVisitor {
    type Value = (String, f64);

    fn expecting(&self, f: &mut fmt::Formatter) -> fmt::Result {
        write!(f, "{} such as '{}'", self.0.noun(), self.0.example())
    }

    fn visit_str<E: de::Error>(self, v: &str) -> Result<Self::Value, E> {
        parse_quantity(v, self.0)
            .map(|si| (v.to_string(), si))
            .map_err(E::custom)
    }

    fn visit_f64<E: de::Error>(self, v: f64) -> Result<Self::Value, E> {
        self.visit_str(&format_number(v))
    }

    fn visit_u64<E: de::Error>(self, v: u64) -> Result<Self::Value, E> {
        self.visit_str(&v.to_string())
    }

    fn visit_i64<E: de::Error>(self, v: i64) -> Result<Self::Value, E> {
        self.visit_str(&v.to_string())
    }
}

fn format_number(v: f64) -> String {
    let s = format!("{v}");
    s
}
