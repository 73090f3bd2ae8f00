//! A 1D deep-bed filtration solver for any λ(σ) and damage β: the pore-scale result upscaled to
//! a core flood (PHYSICS.md §1, dispersion neglected).
//!
//!     φ ∂c/∂t + u ∂c/∂x = −∂σ/∂t,   ∂σ/∂t = λ(σ) u c,   k = k0 / (1 + β σ)
//!
//! Method: characteristics on a uniform grid with the Courant number exactly 1 (Δt = φΔx/u), so
//! advection is exact. In each step the slug of suspension that fills one cell's pores crosses
//! the next cell and decays there as dc/dx = −λ(σ) c, i.e. by exp(−λ Δx), with λ taken at the
//! cell's mid-step σ (predictor–corrector, second order in Δx for varying λ, exact for constant
//! λ). What the slug loses is added to the cell's σ, so particle volume is conserved to
//! round-off: injected = exited + suspended + retained at every step. The state at step n
//! represents time (n + ½)Δt, where the cell-mean retention equals the exact solution's.
//!
//! **Particles faster than the fluid.** Particles in a rock do not move at the pore velocity
//! u/φ: the ones that cross travel the fast paths, and in the pore-scale runs their mean axial
//! speed is α u/φ with α ≈ 2–3 (`travel::TravelSummary::speed_over_pore_velocity`). With c the
//! flux concentration (particle flux over u) and λ captures per axial distance travelled (what
//! the effluent and path-length estimators measure), the balance becomes
//!
//!     (φ/α) ∂c/∂t + u ∂c/∂x = −∂σ/∂t,   ∂σ/∂t = λ(σ) u c
//!
//! i.e. the same equations with the transport porosity φ/α in the accumulation term:
//! breakthrough at T = 1/α pore volumes, the same plateau e^(−λL). [`CoreFlood::particle_speed_ratio`]
//! is α (1: the classical model).
//!
//! **Dispersion.** Particles that cross a sample do so in a spread of times (fast and slow
//! paths), so the effluent rises over a range of injected volumes, not as a step. With
//! [`CoreFlood::peclet`] finite the suspension also disperses along the flow, D ∂²c/∂x² with
//! D = v L / Pe (v = α u/φ, the particles' speed): after each advection step the suspended
//! slugs diffuse by one implicit (backward Euler) step, r = D Δt/Δx² = n/Pe, with no dispersive
//! flux through the ends (Danckwerts' inlet and outlet conditions). The implicit step sums to
//! one by columns, so the volume balance stays exact; advection at Courant 1 adds no numerical
//! dispersion of its own. For a 1D advection–dispersion first passage the crossing time has mean
//! L/v and variance 2 D L/v³, so Pe = 2 τ̄²/var(τ) from the particles' own crossing times.

/// The filtration coefficient as a function of retention, λ(σ), 1/m.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(tag = "model", rename_all = "snake_case")]
pub enum LambdaModel {
    /// λ = λ0.
    Constant { lambda0: f64 },
    /// λ = λ0 (1 + ε σ) (filling: ε > 0).
    Linear { lambda0: f64, epsilon: f64 },
    /// λ = λ0 (1 − σ/σ_max), zero once σ ≥ σ_max (Langmuir blocking).
    Langmuir { lambda0: f64, sigma_max: f64 },
}

impl LambdaModel {
    /// λ at retention σ, never negative.
    pub fn at(&self, sigma: f64) -> f64 {
        match *self {
            LambdaModel::Constant { lambda0 } => lambda0,
            LambdaModel::Linear { lambda0, epsilon } => {
                (lambda0 * (1.0 + epsilon * sigma)).max(0.0)
            }
            LambdaModel::Langmuir { lambda0, sigma_max } => {
                (lambda0 * (1.0 - sigma / sigma_max)).max(0.0)
            }
        }
    }
}

/// A core flood at constant injection rate.
#[derive(Clone, Debug, PartialEq)]
pub struct CoreFlood {
    /// Core length L, m.
    pub length: f64,
    /// Darcy velocity u, m/s.
    pub darcy_velocity: f64,
    /// Porosity φ.
    pub porosity: f64,
    /// Injected volume concentration c0.
    pub c0: f64,
    /// Pore volumes of suspension injected; clean fluid follows until `total_pore_volumes`.
    pub injection_pore_volumes: f64,
    /// Pore volumes simulated in all.
    pub total_pore_volumes: f64,
    pub lambda: LambdaModel,
    /// Formation damage coefficient β in k = k0/(1 + βσ).
    pub beta: f64,
    /// Grid cells along the core.
    pub cells: usize,
    /// α: the particles' mean axial speed over the pore velocity u/φ (module doc; 1: they move
    /// with the fluid).
    pub particle_speed_ratio: f64,
    /// Pe = v L / D of the suspension's dispersion (module doc; ∞: none).
    pub peclet: f64,
}

/// Histories and final profiles of a core flood.
#[derive(Clone, Debug, Default, serde::Serialize)]
pub struct CoreFloodResult {
    /// Pore volumes injected T = u t/(φL) at each recorded step.
    pub pore_volumes: Vec<f64>,
    /// Effluent concentration ratio c(L)/c0.
    pub effluent_ratio: Vec<f64>,
    /// Impedance J = ΔP(t)/ΔP(0).
    pub impedance: Vec<f64>,
    /// Retained particle volume per unit cross-section, m, at each recorded step.
    pub retained_history: Vec<f64>,
    /// Cell centres, m.
    pub x: Vec<f64>,
    /// Final retention σ per cell.
    pub sigma: Vec<f64>,
    /// Particle volume per unit cross-section, m: injected, exited, suspended, retained (final).
    pub injected: f64,
    pub exited: f64,
    pub suspended: f64,
    pub retained: f64,
}

impl CoreFloodResult {
    /// (pore volumes, `series`) at each recorded step, `series` one of the histories.
    pub fn history(&self, series: &[f64]) -> Vec<(f64, f64)> {
        self.pore_volumes
            .iter()
            .copied()
            .zip(series.iter().copied())
            .collect()
    }

    /// (pore volumes, c(L)/c0).
    pub fn effluent_history(&self) -> Vec<(f64, f64)> {
        self.history(&self.effluent_ratio)
    }
}

impl CoreFlood {
    /// Time step of the characteristic grid, s.
    pub fn time_step(&self) -> f64 {
        self.transport_porosity() * self.length / self.cells as f64 / self.darcy_velocity
    }

    /// φ/α, the porosity of the accumulation term (module doc).
    fn transport_porosity(&self) -> f64 {
        let alpha = self.particle_speed_ratio;
        if alpha > 0.0 && alpha.is_finite() {
            self.porosity / alpha
        } else {
            self.porosity
        }
    }

    /// Run the flood; `record_every` steps between history samples (≥ 1).
    pub fn solve(&self, record_every: usize) -> CoreFloodResult {
        let n = self.cells.max(1);
        let dx = self.length / n as f64;
        let phi = self.transport_porosity();
        // Steps: one pore volume (of φ) is n φ/(φ/α) = n α steps.
        let steps_per_pv = n as f64 * self.porosity / phi;
        let steps = (self.total_pore_volumes * steps_per_pv).round() as usize;
        let injection_steps = (self.injection_pore_volumes * steps_per_pv).round() as usize;
        let mut sigma = vec![0.0f64; n];
        // waiting[i]: concentration of the slug that has crossed cell i and will cross i + 1.
        let mut waiting = vec![0.0f64; n];
        let mut out = CoreFloodResult {
            x: (0..n).map(|i| (i as f64 + 0.5) * dx).collect(),
            ..Default::default()
        };
        let slug = phi * dx; // suspension volume per unit area moved per step
        let mut scratch = Vec::new();
        let record_every = record_every.max(1);
        for step in 0..steps {
            let c_in = if step < injection_steps { self.c0 } else { 0.0 };
            // Sweep from the outlet back so each slug moves one cell.
            let mut c_out = 0.0;
            for i in (0..n).rev() {
                let c_enter = if i == 0 { c_in } else { waiting[i - 1] };
                let c_leave = self.cross_cell(c_enter, sigma[i], dx);
                sigma[i] += phi * (c_enter - c_leave);
                if i == n - 1 {
                    c_out = c_leave;
                } else {
                    waiting[i] = c_leave;
                }
            }
            if n >= 1 {
                waiting[n - 1] = 0.0;
            }
            if self.peclet.is_finite() && self.peclet > 0.0 && n > 2 {
                disperse(&mut waiting[..n - 1], n as f64 / self.peclet, &mut scratch);
            }
            out.injected += slug * c_in;
            out.exited += slug * c_out;
            if step % record_every == 0 || step + 1 == steps {
                // After k = step + 1 steps the state is the solution at (k + ½)Δt.
                out.pore_volumes.push((step as f64 + 1.5) / steps_per_pv);
                out.retained_history.push(sigma.iter().sum::<f64>() * dx);
                out.effluent_ratio
                    .push(if self.c0 > 0.0 { c_out / self.c0 } else { 0.0 });
                let mean_resistance: f64 =
                    sigma.iter().map(|s| 1.0 + self.beta * s).sum::<f64>() / n as f64;
                out.impedance.push(mean_resistance);
            }
        }
        out.suspended = waiting[..n.saturating_sub(1)]
            .iter()
            .map(|c| slug * c)
            .sum();
        out.retained = sigma.iter().map(|s| s * dx).sum();
        out.sigma = sigma;
        out
    }

    /// Concentration after a slug at `c` crosses a cell of retention `sigma` (predictor–corrector
    /// on λ(σ); exact for constant λ).
    fn cross_cell(&self, c: f64, sigma: f64, dx: f64) -> f64 {
        if c == 0.0 {
            return 0.0;
        }
        let predictor = c * (-self.lambda.at(sigma) * dx).exp();
        let sigma_mid = sigma + 0.5 * self.transport_porosity() * (c - predictor);
        c * (-self.lambda.at(sigma_mid) * dx).exp()
    }
}

/// One backward-Euler diffusion step of `c` (uniform cells, r = D Δt/Δx²) with no flux through
/// either end, by the Thomas algorithm; Σ c is kept.
fn disperse(c: &mut [f64], r: f64, scratch: &mut Vec<f64>) {
    let m = c.len();
    if m < 2 || r <= 0.0 {
        return;
    }
    // rows: −r c[i−1] + (1 + r·neighbours) c[i] − r c[i+1] = old c[i]
    let diag = |i: usize| 1.0 + r * if i == 0 || i == m - 1 { 1.0 } else { 2.0 };
    scratch.clear();
    scratch.resize(m, 0.0); // modified super-diagonal
    let mut b = diag(0);
    scratch[0] = -r / b;
    c[0] /= b;
    for i in 1..m {
        b = diag(i) + r * scratch[i - 1];
        scratch[i] = -r / b;
        c[i] = (c[i] + r * c[i - 1]) / b;
    }
    for i in (0..m - 1).rev() {
        c[i] -= scratch[i] * c[i + 1];
    }
}

#[cfg(test)]
mod tests {
    use super::super::dbf_analytic::CleanBed;
    use super::*;

    fn flood(lambda: LambdaModel, cells: usize) -> CoreFlood {
        CoreFlood {
            length: 0.1,
            darcy_velocity: 1e-4,
            porosity: 0.2,
            c0: 1e-3,
            injection_pore_volumes: 3.0,
            total_pore_volumes: 2.0,
            lambda,
            beta: 200.0,
            cells,
            particle_speed_ratio: 1.0,
            peclet: f64::INFINITY,
        }
    }

    #[test]
    fn constant_lambda_matches_the_clean_bed_solution() {
        let f = flood(LambdaModel::Constant { lambda0: 20.0 }, 400);
        let r = f.solve(1);
        let bed = CleanBed {
            lambda: 20.0,
            darcy_velocity: f.darcy_velocity,
            porosity: f.porosity,
            c0: f.c0,
        };
        // Effluent plateau after breakthrough: c/c0 = e^(−λL).
        let plateau = (-20.0f64 * 0.1).exp();
        let last = *r.effluent_ratio.last().unwrap();
        assert!((last / plateau - 1.0).abs() < 1e-12, "{last} vs {plateau}");
        // Before breakthrough nothing leaves.
        assert_eq!(r.effluent_ratio[0], 0.0);
        // Retention profile at T = 2 (all cells behind the front) against the exact cell means.
        let t = r.pore_volumes.last().unwrap() * f.porosity * f.length / f.darcy_velocity;
        let dx = f.length / f.cells as f64;
        let mut worst: f64 = 0.0;
        for (i, s) in r.sigma.iter().enumerate() {
            let exact = bed.retention_cell_mean(i as f64 * dx, (i + 1) as f64 * dx, t);
            worst = worst.max((s / exact - 1.0).abs());
        }
        assert!(worst < 1e-3, "worst relative σ error {worst}");
        // Impedance against PHYSICS.md's J(T).
        let j = *r.impedance.last().unwrap();
        let j_exact = bed.impedance(f.beta, f.length, *r.pore_volumes.last().unwrap());
        assert!(
            ((j - 1.0) / (j_exact - 1.0) - 1.0).abs() < 1e-3,
            "{j} vs {j_exact}"
        );
    }

    #[test]
    fn particle_volume_is_conserved_to_round_off() {
        for lambda in [
            LambdaModel::Constant { lambda0: 20.0 },
            LambdaModel::Linear {
                lambda0: 20.0,
                epsilon: 300.0,
            },
            LambdaModel::Langmuir {
                lambda0: 20.0,
                sigma_max: 2e-4,
            },
        ] {
            let mut f = flood(lambda, 200);
            f.injection_pore_volumes = 1.5;
            f.total_pore_volumes = 2.5;
            let r = f.solve(10);
            let balance = r.injected - r.exited - r.suspended - r.retained;
            assert!(
                balance.abs() <= 1e-13 * r.injected,
                "{lambda:?}: imbalance {balance} of {}",
                r.injected
            );
        }
    }

    #[test]
    fn varying_lambda_converges_at_second_order() {
        let model = LambdaModel::Linear {
            lambda0: 20.0,
            epsilon: 2000.0,
        };
        // Retained volume at T = 1.5, interpolated in the recorded history.
        let retained_at = |cells: usize| {
            let r = flood(model, cells).solve(1);
            let k = r.pore_volumes.partition_point(|&t| t < 1.5);
            let (t0, t1) = (r.pore_volumes[k - 1], r.pore_volumes[k]);
            let w = (1.5 - t0) / (t1 - t0);
            r.retained_history[k - 1] * (1.0 - w) + r.retained_history[k] * w
        };
        let reference = retained_at(3200);
        let err = |cells: usize| (retained_at(cells) - reference).abs() / reference;
        let (e1, e2) = (err(100), err(200));
        assert!(e2 < e1 / 3.0, "errors {e1} {e2}: not second order");
    }

    #[test]
    fn faster_particles_break_through_earlier_to_the_same_plateau() {
        let mut f = flood(LambdaModel::Constant { lambda0: 20.0 }, 200);
        f.particle_speed_ratio = 2.5;
        f.injection_pore_volumes = 2.0;
        let r = f.solve(1);
        // breakthrough at T = 1/α = 0.4: nothing before, the plateau e^(−λL) after
        let plateau = (-20.0f64 * 0.1).exp();
        for (t, c) in r.pore_volumes.iter().zip(&r.effluent_ratio) {
            if *t < 0.39 {
                assert_eq!(*c, 0.0, "T = {t}");
            } else if *t > 0.41 {
                assert!((c / plateau - 1.0).abs() < 1e-12, "T = {t}: {c}");
            }
        }
        assert!((r.pore_volumes.last().unwrap() - 2.0).abs() < 0.01);
        // the flux formulation keeps the particle volume balance exact
        let balance = r.injected - r.exited - r.suspended - r.retained;
        assert!(balance.abs() <= 1e-13 * r.injected, "{balance}");
        // injected volume is u c0 t per unit area, whatever α
        let t = 2.0 * f.porosity * f.length / f.darcy_velocity;
        assert!((r.injected / (f.darcy_velocity * f.c0 * t) - 1.0).abs() < 0.01);
    }

    #[test]
    fn dispersion_spreads_the_breakthrough_by_the_first_passage_variance() {
        // no capture: the effluent's rise is the crossing-time distribution
        let mut f = flood(LambdaModel::Constant { lambda0: 0.0 }, 400);
        f.particle_speed_ratio = 2.0;
        f.peclet = 100.0;
        f.injection_pore_volumes = 2.0;
        let r = f.solve(1);
        let balance = r.injected - r.exited - r.suspended - r.retained;
        assert!(balance.abs() <= 1e-13 * r.injected, "{balance}");
        assert_eq!(r.retained, 0.0);
        // moments of dc/dT: mean 1/α, variance 2/(Pe α²) in pore volumes
        let (mut m0, mut m1, mut m2) = (0.0, 0.0, 0.0);
        for w in r.pore_volumes.windows(2).zip(r.effluent_ratio.windows(2)) {
            let (t, c) = w;
            let (tm, dc) = (0.5 * (t[0] + t[1]), c[1] - c[0]);
            m0 += dc;
            m1 += tm * dc;
            m2 += tm * tm * dc;
        }
        let mean = m1 / m0;
        let var = m2 / m0 - mean * mean;
        assert!((m0 - 1.0).abs() < 1e-6, "plateau {m0}");
        assert!((mean / 0.5 - 1.0).abs() < 0.02, "mean {mean}");
        let want = 2.0 / (100.0 * 4.0);
        assert!(
            (var / want - 1.0).abs() < 0.1,
            "variance {var} against {want}"
        );
        // and the step without it
        f.peclet = f64::INFINITY;
        let step = f.solve(1);
        let rising = step
            .effluent_ratio
            .iter()
            .filter(|&&c| c > 0.01 && c < 0.99)
            .count();
        assert_eq!(rising, 0);
    }
}
