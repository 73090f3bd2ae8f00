//! Contact laws: Hertz–Mindlin (default) and linear spring–dashpot, Coulomb friction, damping
//! from the coefficient of restitution (PHYSICS.md §4).
//!
//! Normal force on body i (n points from the partner to i, δ > 0 the overlap, v_n = v_rel·n):
//!   Hertz:  F_n = max(0, K δ^{3/2} − γ √(K m*) δ^{1/4} v_n),  K = 4/3 E* √R*
//!   linear: F_n = max(0, k_n δ − γ √(k_n m*) v_n)
//! The realised restitution of such a collision depends on γ only (not on the impact speed);
//! γ is found by solving the dimensionless collision y'' = −y^p − γ y^q y' (with the same
//! no-attraction clipping) so that it equals the set e exactly. The standard relation
//! γ = 2√(5/6)·√(3/2)·β = √5 β, β = −ln e/√(ln²e + π²) (Tsuji-style, as in LIGGGHTS) is the
//! starting point and is exposed for comparison ([`ContactLaw::standard_gamma`]).
//! Tangential: spring ξ (accumulated slip, projected on the tangent plane), stiffness
//! k_t = 8 G* √(R* δ) (Mindlin; linear: kt_over_kn·k_n), dashpot with the same damping ratio,
//! capped at the Coulomb limit μ_f F_n (ξ then reset to −F_t/k_t).

use super::params::{ContactModel, DemParams};
use std::f64::consts::PI;

/// Contact law with precomputed constants.
#[derive(Clone, Debug)]
pub struct ContactLaw {
    pub model: ContactModel,
    /// E*, Pa
    pub e_star: f64,
    /// G*, Pa
    pub g_star: f64,
    pub friction: f64,
    /// Calibrated dimensionless normal damping γ.
    pub gamma: f64,
    /// 4G*/E* (Hertz) or kt_over_kn (linear).
    pub kt_ratio: f64,
}

impl ContactLaw {
    pub fn new(p: &DemParams) -> ContactLaw {
        let (pe, qe, kt_ratio) = match p.contact {
            ContactModel::HertzMindlin => (
                1.5,
                0.25,
                4.0 * p.effective_shear_modulus() / p.effective_modulus(),
            ),
            ContactModel::Linear { kt_over_kn, .. } => (1.0, 0.0, kt_over_kn),
        };
        ContactLaw {
            model: p.contact,
            e_star: p.effective_modulus(),
            g_star: p.effective_shear_modulus(),
            friction: p.friction,
            gamma: calibrate_gamma(p.restitution, pe, qe),
            kt_ratio,
        }
    }

    /// γ of the standard e → damping relation for this model (before calibration).
    pub fn standard_gamma(&self, e: f64) -> f64 {
        let l = e.ln();
        let beta = -l / (l * l + PI * PI).sqrt();
        match self.model {
            ContactModel::HertzMindlin => 5f64.sqrt() * beta,
            ContactModel::Linear { .. } => 2.0 * beta,
        }
    }

    /// Force on body i and its tangential part, N. `delta` overlap (m, > 0), `r_eff` R* (m),
    /// `m_eff` m* (kg), `n` unit normal toward i, `v_rel` velocity of i's contact point relative
    /// to the partner's (m/s), `xi` the tangential spring (updated), `h` the step (s).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn force(
        &self,
        delta: f64,
        r_eff: f64,
        m_eff: f64,
        n: [f64; 3],
        v_rel: [f64; 3],
        xi: &mut [f64; 3],
        h: f64,
    ) -> ([f64; 3], [f64; 3]) {
        let vn = v_rel[0] * n[0] + v_rel[1] * n[1] + v_rel[2] * n[2];
        // Normal stiffness k (secant F/δ), damping c.
        let (f_el, c_n, k_t) = match self.model {
            ContactModel::HertzMindlin => {
                let sq = (r_eff * delta).sqrt();
                let kk = 4.0 / 3.0 * self.e_star * sq; // F = kk δ
                let c = self.gamma
                    * (4.0 / 3.0 * self.e_star * r_eff.sqrt() * m_eff).sqrt()
                    * delta.sqrt().sqrt();
                (kk * delta, c, 8.0 * self.g_star * sq)
            }
            ContactModel::Linear { kn, .. } => (
                kn * delta,
                self.gamma * (kn * m_eff).sqrt(),
                self.kt_ratio * kn,
            ),
        };
        let fn_mag = (f_el - c_n * vn).max(0.0);
        let mut fnv = [fn_mag * n[0], fn_mag * n[1], fn_mag * n[2]];
        // Tangential.
        let vt = [
            v_rel[0] - vn * n[0],
            v_rel[1] - vn * n[1],
            v_rel[2] - vn * n[2],
        ];
        let xn = xi[0] * n[0] + xi[1] * n[1] + xi[2] * n[2];
        for k in 0..3 {
            xi[k] = xi[k] - xn * n[k] + vt[k] * h;
        }
        let c_t = c_n * self.kt_ratio.sqrt();
        let mut ft = [
            -k_t * xi[0] - c_t * vt[0],
            -k_t * xi[1] - c_t * vt[1],
            -k_t * xi[2] - c_t * vt[2],
        ];
        let ftm = (ft[0] * ft[0] + ft[1] * ft[1] + ft[2] * ft[2]).sqrt();
        let lim = self.friction * fn_mag;
        if ftm > lim {
            let s = if ftm > 0.0 { lim / ftm } else { 0.0 };
            for k in 0..3 {
                ft[k] *= s;
                xi[k] = if k_t > 0.0 { -ft[k] / k_t } else { 0.0 };
            }
        }
        for k in 0..3 {
            fnv[k] += ft[k];
        }
        (fnv, ft)
    }
}

/// Realised restitution of the dimensionless collision y'' = −y^p − γ y^q y', y(0)=0, y'(0)=1,
/// with the total force clipped at zero (no attraction); RK4.
pub fn restitution_of(gamma: f64, p: f64, q: f64) -> f64 {
    let hertz = p == 1.5 && q == 0.25;
    let acc = |y: f64, v: f64| {
        let y = y.max(0.0);
        let (yp, yq) = if hertz {
            let s = y.sqrt();
            (y * s, s.sqrt())
        } else {
            (y.powf(p), if q == 0.0 { 1.0 } else { y.powf(q) })
        };
        let f = yp + gamma * yq * v;
        -f.max(0.0)
    };
    let ds = 2e-4;
    let (mut y, mut v) = (0.0f64, 1.0f64);
    for _ in 0..200_000 {
        let (k1y, k1v) = (v, acc(y, v));
        let (k2y, k2v) = (
            v + 0.5 * ds * k1v,
            acc(y + 0.5 * ds * k1y, v + 0.5 * ds * k1v),
        );
        let (k3y, k3v) = (
            v + 0.5 * ds * k2v,
            acc(y + 0.5 * ds * k2y, v + 0.5 * ds * k2v),
        );
        let (k4y, k4v) = (v + ds * k3v, acc(y + ds * k3y, v + ds * k3v));
        y += ds / 6.0 * (k1y + 2.0 * k2y + 2.0 * k3y + k4y);
        v += ds / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if v < 0.0 && (y <= 0.0 || acc(y, v) >= 0.0) {
            return -v;
        }
    }
    0.0
}

/// γ giving restitution `e` (bisection; e = 1 gives 0).
pub fn calibrate_gamma(e: f64, p: f64, q: f64) -> f64 {
    if e >= 1.0 {
        return 0.0;
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while restitution_of(hi, p, q) > e && hi < 1e3 {
        hi *= 2.0;
    }
    for _ in 0..40 {
        let mid = 0.5 * (lo + hi);
        if restitution_of(mid, p, q) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

/// Rayleigh time T_R = π a √(ρ/G) / (0.1631 ν + 0.8766), s.
pub fn rayleigh_time(radius: f64, density: f64, youngs: f64, poisson: f64) -> f64 {
    let g = youngs / (2.0 * (1.0 + poisson));
    PI * radius * (density / g).sqrt() / (0.1631 * poisson + 0.8766)
}

/// Hertz contact duration t_H = 2.87 (m*² / (R* E*² v))^{1/5} at impact speed v, s.
pub fn hertz_time(m_eff: f64, r_eff: f64, e_star: f64, speed: f64) -> f64 {
    2.87 * (m_eff * m_eff / (r_eff * e_star * e_star * speed.max(1e-300))).powf(0.2)
}

/// Linear spring–dashpot contact duration π √(m*/k_n) (undamped), s.
pub fn linear_time(m_eff: f64, kn: f64) -> f64 {
    PI * (m_eff / kn).sqrt()
}

/// Contact step δt = fraction · min(Rayleigh time, contact duration) for two particles of the
/// smallest radius `a` (m*, R* halved) at impact speed `speed`, s. The Rayleigh time (from E, ν)
/// bounds the linear model too, which keeps ≳ 40 steps per contact at the default fraction.
pub fn contact_step(p: &DemParams, a: f64, speed: f64) -> f64 {
    let m = p.density * 4.0 / 3.0 * PI * a * a * a;
    let tc = match p.contact {
        ContactModel::HertzMindlin => hertz_time(0.5 * m, 0.5 * a, p.effective_modulus(), speed)
            .min(rayleigh_time(a, p.density, p.youngs_modulus, p.poisson)),
        ContactModel::Linear { kn, .. } => {
            linear_time(0.5 * m, kn).min(rayleigh_time(a, p.density, p.youngs_modulus, p.poisson))
        }
    };
    p.contact_step_fraction * tc
}

/// Overlap that carries the normal force `normal_force` (N) for effective radius `r_eff` (m):
/// Hertz δ = (3F / (4E*√R*))^{2/3}, or F/k_n for the linear law, m.
pub(super) fn static_overlap(p: &DemParams, r_eff: f64, normal_force: f64) -> f64 {
    let f = normal_force.max(0.0);
    match p.contact {
        ContactModel::HertzMindlin => {
            (f / (4.0 / 3.0 * p.effective_modulus() * r_eff.sqrt())).powf(2.0 / 3.0)
        }
        ContactModel::Linear { kn, .. } => f / kn,
    }
}

/// Tangential stiffness at overlap δ (m) for effective radius `r_eff` (m), N/m: Mindlin
/// 8G*√(R*δ), or kt_over_kn · k_n for the linear law (as in [`ContactLaw::force`]).
pub(super) fn tangential_stiffness(p: &DemParams, r_eff: f64, overlap: f64) -> f64 {
    match p.contact {
        ContactModel::HertzMindlin => 8.0 * p.effective_shear_modulus() * (r_eff * overlap).sqrt(),
        ContactModel::Linear { kn, kt_over_kn } => kn * kt_over_kn,
    }
}
