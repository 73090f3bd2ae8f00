//! Stokes drag integrated exactly over a step (PHYSICS.md §3), and the Faxén wall correction.
//!
//! With the fluid velocity u and all other forces F (buoyant weight, contacts) held constant over
//! a step h, m dv/dt = 3πμd f (u − v) + F has the exact solution
//!   v(t+h) = w + (v − w) e^{−h/τ},   x(t+h) = x + w h + (v − w) τ (1 − e^{−h/τ}),
//! with τ = τ_p / f, τ_p = ρ_p d²/(18μ), w = u + F/(3πμd f) (for F = buoyant weight, w = u + v_t ĝ).
//! It is stable for any h/τ, so the drag relaxation never limits the step.
//! Rotation uses the same form with the Stokes torque −8πμa³ ω (τ_r = ρ_p d²/(60μ)); the fluid
//! is taken as non-rotating (no vorticity term).

use std::f64::consts::PI;

/// Particle response time τ_p = ρ_p d² / (18 μ), s.
#[inline]
pub fn response_time(density: f64, diameter: f64, viscosity: f64) -> f64 {
    density * diameter * diameter / (18.0 * viscosity)
}

/// Rotational response time τ_r = I / (8πμa³) = ρ_p d² / (60 μ), s.
#[inline]
pub fn rotational_response_time(density: f64, diameter: f64, viscosity: f64) -> f64 {
    density * diameter * diameter / (60.0 * viscosity)
}

/// Stokes translational drag coefficient 3πμd, N·s/m.
#[inline]
pub fn drag_coefficient(diameter: f64, viscosity: f64) -> f64 {
    3.0 * PI * viscosity * diameter
}

/// Terminal settling velocity vector v_t ĝ = (ρ_p − ρ_f) g d² / (18 μ), m/s.
#[inline]
pub fn settling_velocity(
    density: f64,
    fluid_density: f64,
    gravity: [f64; 3],
    diameter: f64,
    viscosity: f64,
) -> [f64; 3] {
    let s = (density - fluid_density) * diameter * diameter / (18.0 * viscosity);
    [s * gravity[0], s * gravity[1], s * gravity[2]]
}

/// Faxén drag increase for a sphere of radius `a` whose centre is `h` from a plane wall
/// (motion parallel to the wall): F/F0 = [1 − 9/16 λ + 1/8 λ³ − 45/256 λ⁴ − 1/16 λ⁵]⁻¹, λ = a/h.
/// Applied isotropically; h is clamped to ≥ a (λ ≤ 1, factor ≤ 3.08).
#[inline]
pub fn faxen_factor(a: f64, h: f64) -> f64 {
    let l = (a / h.max(a)).clamp(0.0, 1.0);
    let l3 = l * l * l;
    1.0 / (1.0 - 9.0 / 16.0 * l + l3 / 8.0 - 45.0 / 256.0 * l3 * l - l3 * l * l / 16.0)
}

/// Exponential factors of one step h for response time τ: (e^{−h/τ}, τ (1 − e^{−h/τ})).
#[inline]
pub fn decay(h: f64, tau: f64) -> (f64, f64) {
    let r = h / tau;
    let e = (-r).exp();
    (e, -tau * (-r).exp_m1())
}

/// One exact step: advances (x, v) toward the drift velocity `w` with precomputed `decay` factors.
#[inline(always)]
pub fn exact_step(x: &mut [f64; 3], v: &mut [f64; 3], w: [f64; 3], h: f64, (e, s): (f64, f64)) {
    for k in 0..3 {
        let dv = v[k] - w[k];
        x[k] += w[k] * h + dv * s;
        v[k] = w[k] + dv * e;
    }
}

/// Relaxes ω toward ω_w = torque / (8πμa³) with factor `e` = e^{−h/τ_r}.
#[inline(always)]
pub fn exact_spin(omega: &mut [f64; 3], omega_w: [f64; 3], e: f64) {
    for k in 0..3 {
        omega[k] = omega_w[k] + (omega[k] - omega_w[k]) * e;
    }
}
