//! The physical range of every manifest quantity, in SI units after unit conversion: values
//! outside it are refused with the key, the value as written, its SI value and the range, so
//! that nothing overflows later inside a solver (a 1e300 Gm voxel, a 1e308 GPa drive). The
//! ranges are wide (they bound what the tool's physics covers, not what is typical) and are
//! stated in the schema's descriptions of the keys.

/// A key's inclusive range, SI.
#[derive(Clone, Copy, Debug)]
pub struct Bound {
    pub key: &'static str,
    pub low: f64,
    pub high: f64,
    pub unit: &'static str,
}

pub const VOXEL_SIZE: Bound = Bound {
    key: "image.voxel_size",
    low: 1e-9,
    high: 1e-2,
    unit: "m",
};
pub const PRESSURE_DROP: Bound = Bound {
    key: "flow.pressure_drop",
    low: 1e-12,
    high: 1e9,
    unit: "Pa",
};
pub const BODY_FORCE: Bound = Bound {
    key: "flow.body_force",
    low: 1e-12,
    high: 1e15,
    unit: "Pa/m",
};
pub const VISCOSITY: Bound = Bound {
    key: "flow.fluid.viscosity",
    low: 1e-6,
    high: 1e4,
    unit: "Pa s",
};
pub const FLUID_DENSITY: Bound = Bound {
    key: "flow.fluid.density",
    low: 1e-2,
    high: 1e5,
    unit: "kg/m3",
};
pub const PARTICLE_DIAMETER: Bound = Bound {
    key: "particles.diameter",
    low: 1e-9,
    high: 1e-2,
    unit: "m",
};
pub const PARTICLE_DENSITY: Bound = Bound {
    key: "particles.density",
    low: 1.0,
    high: 1e5,
    unit: "kg/m3",
};
pub const YOUNGS_MODULUS: Bound = Bound {
    key: "particles.youngs_modulus",
    low: 1e3,
    high: 1e12,
    unit: "Pa",
};
pub const DARCY_VELOCITY: Bound = Bound {
    key: "coupling.darcy_velocity",
    low: 1e-12,
    high: 10.0,
    unit: "m/s",
};
pub const INTERVAL: Bound = Bound {
    key: "coupling.interval",
    low: 1e-9,
    high: 1e6,
    unit: "s",
};
/// Pore volumes of suspension (dimensionless).
pub const PORE_VOLUMES: Bound = Bound {
    key: "coupling.pore_volumes",
    low: 1e-6,
    high: 1e4,
    unit: "pore volumes",
};
pub const STEP_TIME_LIMIT: Bound = Bound {
    key: "step_time_limit",
    low: 1.0,
    high: 1e7,
    unit: "s",
};
/// flow.refine: flow cells per voxel edge.
pub const MAX_REFINE: usize = 16;

/// Plain decimals between 1e-3 and 1e6, else scientific (1e-9, 1e300).
fn number(v: f64) -> String {
    if (1e-3..1e6).contains(&v.abs()) {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

impl Bound {
    /// `si` (written as `text`) inside the range, or the message; `key` overrides the bound's
    /// key (a size class's diameter).
    pub fn check_as(&self, key: &str, text: &str, si: f64) -> Result<(), String> {
        if si.is_finite() && si >= self.low && si <= self.high {
            return Ok(());
        }
        let written = if text.is_empty() || text == format!("{si}") {
            String::new()
        } else {
            format!("'{text}' = ")
        };
        Err(format!(
            "{key}: {written}{} {}; expected between {} and {} {}",
            number(si),
            self.unit,
            number(self.low),
            number(self.high),
            self.unit
        ))
    }

    pub fn check(&self, text: &str, si: f64) -> Result<(), String> {
        self.check_as(self.key, text, si)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_outside_the_range_name_the_key_the_text_and_the_range() {
        assert_eq!(VOXEL_SIZE.check("5.345 um", 5.345e-6), Ok(()));
        assert_eq!(
            VOXEL_SIZE.check("1e300 Gm", f64::INFINITY).unwrap_err(),
            "image.voxel_size: '1e300 Gm' = inf m; expected between 1e-9 and 0.01 m"
        );
        assert_eq!(
            PORE_VOLUMES.check("", f64::INFINITY).unwrap_err(),
            "coupling.pore_volumes: inf pore volumes; expected between 1e-6 and 10000 pore volumes"
        );
        assert_eq!(
            PARTICLE_DIAMETER
                .check_as("particles.size_classes[1].diameter", "1e-30 m", 1e-30)
                .unwrap_err(),
            "particles.size_classes[1].diameter: '1e-30 m' = 1e-30 m; expected between 1e-9 and 0.01 m"
        );
    }
}
