//! Clean-bed solution of the 1D deep-bed filtration equations for constant λ (Herzig et al.
//! 1970; PHYSICS.md §1): concentration, retention and impedance.
//!
//!     φ ∂c/∂t + u ∂c/∂x = −∂σ/∂t,   ∂σ/∂t = λ u c,   c(x,0) = σ(x,0) = 0,   c(0,t) = c0
//!
//!     t < φx/u:  c = σ = 0
//!     t ≥ φx/u:  c = c0 e^(−λx),   σ = λ u c0 (t − φx/u) e^(−λx)

/// Parameters of a constant-λ clean-bed filtration problem, SI units.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CleanBed {
    /// Filtration coefficient λ, 1/m.
    pub lambda: f64,
    /// Darcy velocity u, m/s.
    pub darcy_velocity: f64,
    /// Porosity φ.
    pub porosity: f64,
    /// Injected volume concentration c0.
    pub c0: f64,
}

impl CleanBed {
    /// Suspended concentration c(x, t).
    pub fn concentration(&self, x: f64, t: f64) -> f64 {
        if t < self.porosity * x / self.darcy_velocity {
            0.0
        } else {
            self.c0 * (-self.lambda * x).exp()
        }
    }

    /// Retained volume fraction σ(x, t).
    pub fn retention(&self, x: f64, t: f64) -> f64 {
        let delay = self.porosity * x / self.darcy_velocity;
        if t < delay {
            0.0
        } else {
            self.lambda * self.darcy_velocity * self.c0 * (t - delay) * (-self.lambda * x).exp()
        }
    }

    /// Mean of σ over the cell [x0, x1] at time t (exact integral).
    pub fn retention_cell_mean(&self, x0: f64, x1: f64, t: f64) -> f64 {
        let (l, u, phi) = (self.lambda, self.darcy_velocity, self.porosity);
        let front = (u * t / phi).min(x1);
        if front <= x0 {
            return 0.0;
        }
        // ∫ λ u c0 (t − φx/u) e^(−λx) dx = u c0 [ (t − φx/u) (−e^(−λx)) − (φ/(uλ)) e^(−λx) ] ... evaluated exactly.
        let antiderivative = |x: f64| -> f64 {
            if l == 0.0 {
                return 0.0;
            }
            let e = (-l * x).exp();
            // d/dx [ −u c0 (t − φx/u) e^(−λx) + (φ c0 / λ) e^(−λx) ] = λ u c0 (t − φx/u) e^(−λx)
            -u * self.c0 * (t - phi * x / u) * e + phi * self.c0 / l * e
        };
        (antiderivative(front) - antiderivative(x0)) / (x1 - x0)
    }

    /// Impedance J = ΔP(t)/ΔP(0) for a core of length L with k = k0/(1 + βσ), at dimensionless
    /// time T = u t/(φ L) (pore volumes injected). PHYSICS.md §1.
    pub fn impedance(&self, beta: f64, length: f64, pore_volumes: f64) -> f64 {
        let big_l = self.lambda * length;
        let t = pore_volumes;
        let scale = beta * self.porosity * self.c0;
        if big_l == 0.0 {
            return 1.0;
        }
        if t <= 1.0 {
            1.0 + scale * (t - (1.0 - (-big_l * t).exp()) / big_l)
        } else {
            1.0 + scale
                * ((1.0 - (-big_l).exp()) * t - (1.0 - (1.0 + big_l) * (-big_l).exp()) / big_l)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cell_mean_integrates_the_point_values() {
        let bed = CleanBed {
            lambda: 30.0,
            darcy_velocity: 1e-4,
            porosity: 0.2,
            c0: 1e-3,
        };
        let (x0, x1, t) = (0.01, 0.02, 25.0);
        let n = 20000;
        let mut sum = 0.0;
        for i in 0..n {
            let x = x0 + (i as f64 + 0.5) * (x1 - x0) / n as f64;
            sum += bed.retention(x, t);
        }
        let midpoint = sum / n as f64;
        let exact = bed.retention_cell_mean(x0, x1, t);
        assert!(
            (midpoint / exact - 1.0).abs() < 1e-6,
            "{midpoint} vs {exact}"
        );
    }

    #[test]
    fn impedance_is_continuous_at_breakthrough() {
        let bed = CleanBed {
            lambda: 10.0,
            darcy_velocity: 1e-4,
            porosity: 0.25,
            c0: 0.01,
        };
        let a = bed.impedance(100.0, 0.1, 1.0 - 1e-12);
        let b = bed.impedance(100.0, 0.1, 1.0 + 1e-12);
        assert!((a - b).abs() < 1e-9);
    }
}
