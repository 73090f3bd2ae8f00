//! `report.md`: the numbers and plots of a run on one page.

use super::analysis::Analysis;
use super::dbf_solver::LambdaModel;
use super::found::Found;
use super::lambda::Estimate;
use super::overdispersion::Scatter;
use super::sample::SampleInfo;
use std::fmt::Write;

fn est(e: &Found<Estimate>) -> String {
    match e {
        Found::Value(e) => format!(
            "{:.0} 1/m (95 %: {:.0} – {:.0}; {} particles)",
            e.value, e.low, e.high, e.count
        ),
        Found::Missing { reason, .. } => format!("— ({reason})"),
    }
}

/// ", slices scatter ĉ = … (interval widened ×…)" after a profile estimate.
fn scatter(s: &Found<Scatter>) -> String {
    match s {
        Found::Value(s) if s.widening > 1.0 => format!(
            "; slices scatter ĉ = {:.1} times the counting variance: interval widened {:.2}× from {:.0} – {:.0}",
            s.dispersion, s.widening, s.counting_low, s.counting_high
        ),
        Found::Value(s) => format!(
            "; slices within counting noise (ĉ = {:.2})",
            s.dispersion
        ),
        Found::Missing { reason, .. } => format!("; {reason}"),
    }
}

fn model(m: &LambdaModel) -> String {
    match *m {
        LambdaModel::Constant { lambda0 } => format!("constant λ = {lambda0:.0} 1/m"),
        LambdaModel::Linear { lambda0, epsilon } => {
            format!("λ = {lambda0:.0} (1 + {epsilon:.3e} σ) 1/m")
        }
        LambdaModel::Langmuir { lambda0, sigma_max } => {
            format!("λ = {lambda0:.0} (1 − σ/{sigma_max:.3e}) 1/m")
        }
    }
}

fn num(v: &Found<f64>, fmt: impl Fn(f64) -> String) -> String {
    match v {
        Found::Value(v) => fmt(*v),
        Found::Missing { reason, .. } => format!("— ({reason})"),
    }
}

/// The report; `plots` are the stems written under plots/ (PNG and SVG), `skipped` the charts
/// left out with the reason.
pub fn report_markdown(
    a: &Analysis,
    sample: &SampleInfo,
    plots: &[&str],
    skipped: &[(&str, String)],
) -> String {
    let f = &a.filtration;
    let l = &f.lambda;
    let mut s = String::new();
    let w = &mut s;
    let _ = writeln!(w, "# {}: filtration report\n", sample.name);
    let _ = writeln!(
        w,
        "Sample {:.3} mm long along {} (cross-section {:.3e} m², voxel {:.3} µm), porosity {:.3}, \
         clean permeability {:.3e} m² ({:.0} mD). Injection at u = {:.3e} m/s, c0 = {:.3} %, \
         one pore volume every {:.4} s; {:.2} of {} planned pore volumes recorded.\n",
        sample.length_m * 1e3,
        sample.axis,
        sample.cross_section_m2,
        sample.voxel_size_m * 1e6,
        sample.porosity,
        sample.clean_permeability_m2,
        sample.clean_permeability_m2 / 9.869233e-16,
        sample.darcy_velocity_m_s,
        sample.concentration * 100.0,
        sample.pore_volume_time_s,
        f.pore_volumes_injected,
        sample.planned_pore_volumes
    );
    let _ = writeln!(w, "## Particles\n");
    let _ = writeln!(
        w,
        "| injected | exited (outlet) | exited elsewhere | retained | in flight |"
    );
    let _ = writeln!(w, "|---:|---:|---:|---:|---:|");
    let _ = writeln!(
        w,
        "| {} | {} | {} | {} | {} |\n",
        f.injected,
        f.exited as i64 - f.exited_elsewhere as i64,
        f.exited_elsewhere,
        f.retained,
        f.in_flight
    );
    let _ = writeln!(w, "| mechanism | retained | share of retained volume |");
    let _ = writeln!(w, "|---|---:|---:|");
    for m in &f.retention_by_mechanism {
        let _ = writeln!(
            w,
            "| {} | {} | {:.1} % |",
            m.mechanism,
            m.count,
            100.0 * m.fraction
        );
    }
    let _ = writeln!(w);
    let _ = writeln!(w, "## Filtration coefficient λ\n");
    let _ = writeln!(w, "| estimator | λ |");
    let _ = writeln!(w, "|---|---|");
    let _ = writeln!(
        w,
        "| effluent, −ln(c_out/c_in)/L | {} |",
        est(&l.effluent_per_m)
    );
    let _ = writeln!(
        w,
        "| path length, captures / distance travelled | {} |",
        est(&l.path_length_per_m)
    );
    let _ = writeln!(
        w,
        "| rates, dσ/dt = λ × the particles' own flux{} | {} |",
        match &l.rate_window {
            Found::Value(r) => format!(", 0 – {:.2} pore volumes", r.end_pore_volumes),
            Found::Missing { .. } => String::new(),
        },
        est(&l.rate_per_m)
    );
    let _ = writeln!(
        w,
        "| retention profile (likelihood) | {}{} |",
        est(&l.profile_per_m),
        scatter(&l.profile_scatter)
    );
    let _ = writeln!(
        w,
        "| retention profile (slope of ln σ) | {}{} |\n",
        est(&l.profile_binned_per_m),
        scatter(&l.profile_binned_scatter)
    );
    let _ = writeln!(
        w,
        "Cohort of the effluent, path-length and profile estimates: {}. Of that cohort, {} particles still in flight are left out.\n",
        l.cohort, l.cohort_in_flight
    );
    let t = &l.travel;
    let _ = writeln!(
        w,
        "The cohort's {} decided particles travelled {:.4} m along the axis in {:.3} s of flight (distances from {}): a mean axial speed of {:.3e} m/s, {:.2} times the pore velocity u/φ{}. The path-length and rate estimates use these travels, not u/φ.\n",
        t.decided,
        t.distance_m,
        t.particle_time_s,
        t.measured_from,
        t.mean_axial_speed_m_s,
        t.speed_over_pore_velocity,
        t.median_crossing_pore_volumes
            .map(|m| format!("; those that crossed took a median {m:.2} pore volumes"))
            .unwrap_or_default()
    );
    if let Found::Value(c) = &l.profile_check {
        let _ = writeln!(w, "{}\n", c.note);
    }
    let _ = writeln!(w, "Agreement within the 95 % intervals:\n");
    for a in &l.agreement {
        let _ = writeln!(w, "- {}", a.sentence);
    }
    let _ = writeln!(w, "\n{}\n", l.core_uses);
    let _ = writeln!(w, "### λ(σ) over windows of injected volume\n");
    let _ = writeln!(w, "| pore volumes | decided | σ | λ, 1/m (95 %) |");
    let _ = writeln!(w, "|---|---:|---:|---|");
    for win in &l.lambda_of_sigma.table {
        let lam = match (win.lambda_per_m, win.low, win.high) {
            (Some(v), Some(lo), Some(hi)) => format!("{v:.0} ({lo:.0} – {hi:.0})"),
            _ => "—".into(),
        };
        let lam = match &win.note {
            Some(note) if !win.used => format!("{lam}, not fitted: {note}"),
            _ => lam,
        };
        let _ = writeln!(
            w,
            "| {:.2} – {:.2} | {} | {:.3e} | {} |",
            win.pv_from, win.pv_to, win.decided, win.sigma, lam
        );
    }
    let _ = writeln!(w);
    match &l.lambda_of_sigma.fits {
        Found::Value(fits) => {
            let fl = &fits.filling;
            let _ = writeln!(
                w,
                "- filling λ0(1 + εσ): λ0 = {:.0} ± {:.0} 1/m, ε = {:.3e} ± {:.3e}, χ² = {:.2} ({} dof)",
                fl.lambda0, fl.lambda0_se, fl.epsilon, fl.epsilon_se, fl.chi2, fl.dof
            );
            match &fits.langmuir {
                Found::Value(lm) => {
                    let _ = writeln!(
                        w,
                        "- Langmuir λ0(1 − σ/σ_max): λ0 = {:.0} ± {:.0} 1/m, σ_max = {:.3e} ± {:.3e}, χ² = {:.2}",
                        lm.lambda0, lm.lambda0_se, lm.sigma_max, lm.sigma_max_se, lm.chi2
                    );
                }
                Found::Missing { reason, .. } => {
                    let _ = writeln!(w, "- Langmuir: — ({reason})");
                }
            }
            let _ = writeln!(
                w,
                "- constant: λ = {:.0} ± {:.0} 1/m, χ² = {:.2} ({} dof)",
                fits.constant.lambda,
                fits.constant.lambda_se,
                fits.constant.chi2,
                fits.constant.dof
            );
            let _ = writeln!(w, "- better: **{}** — {}\n", fits.better, fits.why);
        }
        Found::Missing { reason, .. } => {
            let _ = writeln!(w, "No fit of λ(σ): {reason}.\n");
        }
    }
    let _ = writeln!(w, "## Permeability damage\n");
    let _ = writeln!(
        w,
        "{} flow solves; final k/k0 = {:.4}{}.\n",
        f.flow_solves,
        f.final_k_over_k0,
        f.clogged_at_s
            .map(|t| format!("; the sample clogged at {t:.4} s"))
            .unwrap_or_default()
    );
    let _ = writeln!(
        w,
        "σ is the retained particle volume over the bulk volume (the DBF model's σ, which β is \
         fitted against); σ painted the voxel volume the flow lost to them.\n"
    );
    let _ = writeln!(w, "| pore volumes | retained | σ | σ painted | k/k0 |");
    let _ = writeln!(w, "|---:|---:|---:|---:|---:|");
    for p in &l.beta.table {
        let _ = writeln!(
            w,
            "| {:.2} | {} | {:.3e} | {:.3e} | {:.4} |",
            p.pore_volumes, p.retained, p.sigma, p.sigma_painted, p.k_over_k0
        );
    }
    let _ = writeln!(
        w,
        "\nβ (k0/k = 1 + βσ) = {}, standard error {}.\n",
        num(&l.beta.beta, |b| format!("{b:.1}")),
        num(&l.beta.beta_se, |b| format!("{b:.1}"))
    );
    let _ = writeln!(w, "## Closure check\n");
    match &l.closure {
        Found::Value(c) => {
            let _ = writeln!(w, "{}\n", c.verdict);
            let _ = writeln!(
                w,
                "| pore volumes | outlet exits | 95 % interval | model |\n|---|---:|---:|---:|"
            );
            for b in &c.effluent {
                let _ = writeln!(
                    w,
                    "| {:.2}–{:.2} | {} | {:.1}–{:.1} | {:.1}{} |",
                    b.pv_from,
                    b.pv_to,
                    b.exited,
                    b.interval.0,
                    b.interval.1,
                    b.predicted,
                    if b.within { "" } else { " (outside)" }
                );
            }
            if !c.permeability.is_empty() {
                let _ = writeln!(
                    w,
                    "\n| pore volumes | retained (model) | k/k0 | counting interval | model 1/J | (k0/k − 1)/σ |\n|---:|---:|---:|---:|---:|---:|"
                );
                for p in &c.permeability {
                    let _ = writeln!(
                        w,
                        "| {:.2} | {} ({:.0}) | {:.4} | {:.4}–{:.4} | {:.4}{} | {:.0} |",
                        p.pore_volumes,
                        p.retained,
                        p.predicted_retained,
                        p.k_over_k0,
                        p.interval.0,
                        p.interval.1,
                        p.predicted,
                        if p.within { "" } else { " (outside)" },
                        p.secant_beta
                    );
                }
            }
            let _ = writeln!(w);
        }
        Found::Missing { reason, .. } => {
            let _ = writeln!(w, "No closure check: {reason}.\n");
        }
    }
    let _ = writeln!(w, "## Core-scale prediction\n");
    match &l.core_prediction {
        Found::Value(p) => {
            let _ = writeln!(
                w,
                "Deep-bed filtration solver on a {:.3} m core at u = {:.3e} m/s (one pore volume = {:.1} s), \
                 c0 = {:.3} %, {} ({}), β = {}.\n",
                p.length_m,
                p.darcy_velocity_m_s,
                p.pore_volume_time_s,
                p.c0 * 100.0,
                model(&p.lambda_model),
                p.lambda_source,
                num(&p.beta, |b| format!("{b:.1}"))
            );
            let _ = writeln!(
                w,
                "After {} pore volumes: c_out/c0 = {:.4e}, J = ΔP/ΔP0 = {}, retained {:.3e} m³ per m² of core; \
                 solver mass balance {:.1e}. {}\n",
                p.pore_volumes,
                p.final_effluent_ratio,
                num(&p.final_impedance, |j| format!("{j:.4}")),
                p.retained_per_area_m,
                p.mass_balance_relative,
                p.note
            );
        }
        Found::Missing { reason, .. } => {
            let _ = writeln!(w, "No prediction: {reason}.\n");
        }
    }
    let _ = writeln!(w, "## Plots\n");
    for p in plots {
        let _ = writeln!(w, "![{p}](plots/{p}.png)\n");
    }
    for (p, why) in skipped {
        let _ = writeln!(w, "- {p}: not drawn ({why})");
    }
    let _ = writeln!(
        w,
        "\nTables: tables/effluent.csv, tables/retention_profile.csv, tables/lambda_windows.csv, \
         tables/rate_check.csv, tables/permeability.csv, tables/core_prediction.csv. \
         ParaView: vtk/flow_{}.vti, vtk/particles.pvd, vtk/captures.vtp, vtk/pore_surface.vtp.",
        sample.axis
    );
    s
}
