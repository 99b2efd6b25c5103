//! Diagnosis output: `diagnosis.json` (DESIGN.md's contract), a short human report
//! `diagnosis.md`, and `residuals.svg` (weighted residuals against recorded volume, per
//! signal, for the baseline and the verdict's refit; drawn as plain SVG elements).

use super::fit::Fit;
use super::locate::Signal;
use super::plan::Plan;
use super::Diagnosis;
use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    #[error("writing {file}: {message}")]
    Io { file: String, message: String },
    #[error("serialising the diagnosis: {0}")]
    Json(#[from] serde_json::Error),
}

fn write(path: &Path, text: &str) -> Result<(), ReportError> {
    std::fs::write(path, text).map_err(|e| ReportError::Io {
        file: path.display().to_string(),
        message: e.to_string(),
    })
}

fn create_dir(dir: &Path) -> Result<(), ReportError> {
    std::fs::create_dir_all(dir).map_err(|e| ReportError::Io {
        file: dir.display().to_string(),
        message: e.to_string(),
    })
}

/// Write diagnosis.json, diagnosis.md and residuals.svg into `dir` (created).
pub fn write_diagnosis(dir: &Path, d: &Diagnosis) -> Result<(), ReportError> {
    create_dir(dir)?;
    // JSON has no NaN/∞: serde_json writes them as null, which is what a reader expects.
    write(&dir.join("diagnosis.json"), &(serde_json::to_string_pretty(d)? + "\n"))?;
    write(&dir.join("diagnosis.md"), &markdown(d))?;
    write(&dir.join("residuals.svg"), &residual_svg(d))?;
    Ok(())
}

/// The human report.
pub fn markdown(d: &Diagnosis) -> String {
    let mut s = String::new();
    let _ = writeln!(s, "# Diagnosis of {}\n", d.recording);
    let _ = writeln!(
        s,
        "**Verdict: {}**{}\n",
        d.verdict,
        if d.equivalent.is_empty() {
            String::new()
        } else {
            format!(" (equally good: {})", d.equivalent.join(", "))
        }
    );
    for line in in_short(d) {
        let _ = writeln!(s, "{line}\n");
    }
    if let Some(line) = also_passing(d) {
        let _ = writeln!(s, "{line}\n");
    }
    let b = &d.baseline;
    let params: Vec<String> = b.params.iter().map(|(k, v)| format!("{k} = {v:.6}")).collect();
    let _ = writeln!(
        s,
        "Baseline ({}): Err_p {:.3} mmHg, Err_d {:.3} mm, χ² {:.1} over {} residuals (noise σ_p {:.3} mmHg, σ_d {:.3} mm).\n",
        params.join(", "),
        b.err_p_mmHg,
        b.err_d_mm,
        b.chi2,
        b.n_residuals,
        d.noise_pressure_mmHg,
        d.noise_diameter_mm
    );
    let _ = writeln!(s, "Mismatch of the baseline: {}.\n", b.mismatch.summary);
    let _ = writeln!(
        s,
        "Candidates tried: {}; a candidate passes when its likelihood-ratio p-value is below α/m = {:.4} (family-wise α = {}), its parameters' 95 % intervals exclude their null values (for one parameter, the profile-likelihood interval), and the value is on the side where the effect can exist (no negative line compliance).\n",
        d.candidates_tried,
        d.alpha_family / d.candidates_tried.max(1) as f64,
        d.alpha_family
    );
    let _ = writeln!(
        s,
        "| effect | parameters (95 % interval) | ΔAIC | LR | p | passes | residuals then noise-like | Err_p mmHg | Err_d mm | named at 80 % from |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|");
    for h in &d.hypotheses {
        let params: Vec<String> = h
            .params
            .iter()
            .map(|(k, v)| param_with_interval(k, *v, h.intervals95.get(k)))
            .collect();
        let (ep, ed) = h
            .fit
            .as_ref()
            .map_or((f64::NAN, f64::NAN), |f| (f.err_p_mmHg, f.err_d_mm));
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} | {:.2} | {:.2e} | {} | {} | {:.3} | {:.3} | {} |",
            h.effect,
            h.error
                .as_deref()
                .map_or(params.join("; "), |e| format!("fit failed: {e}")),
            h.delta_aic,
            h.lr_statistic,
            h.p_value,
            if h.passes { "yes" } else { "no" },
            if h.removes_mismatch { "yes" } else { "no" },
            ep,
            ed,
            sizes_cell(&h.detectable_size)
        );
    }
    let _ = writeln!(
        s,
        "\n\"Named at 80 % from\": how far from its null each effect would have to be for this recording to name it four times in five (linearised at the refit, noise and mesh allowance as above); a smaller effect would pass unseen, and \"none\" does not rule it out."
    );
    if !d.separation.is_empty() {
        let _ = writeln!(s, "\nTo separate the equivalent explanations:\n");
        for sep in &d.separation {
            let _ = writeln!(s, "- {} vs {}: {}", sep.effects[0], sep.effects[1], sep.advice);
        }
    }
    for n in &d.notes {
        let _ = writeln!(s, "\nNote: {n}.");
    }
    let _ = writeln!(
        s,
        "\n{} forward solves, {:.1} s. Residual plot: residuals.svg.",
        d.forward_solves, d.wall_s
    );
    s
}

/// The minute's read: the explanation in one sentence, what modelling it changed in the
/// fit, and the parameters it corrects (the baseline's free parameters, the site's
/// stiffness among them, refitted with the effect), each with its 95 % interval.
fn in_short(d: &Diagnosis) -> Vec<String> {
    let b = &d.baseline;
    let Some(h) = d.hypotheses.iter().find(|h| h.effect == d.verdict) else {
        return vec![
            "**In one sentence:** no candidate explains the recording beyond its noise and the fit mesh's allowance; the baseline model stands.".into(),
            format!("**Parameters:** {}.", with_intervals(&b.params, &b.intervals95)),
        ];
    };
    let own = with_intervals(&h.params, &h.intervals95);
    let mut lines = vec![format!("**In one sentence:** {}: {own}.", h.story)];
    if let Some(f) = &h.fit {
        lines.push(format!(
            "**Improvement:** Err_p {:.3} → {:.3} mmHg, Err_d {:.3} → {:.3} mm, χ² {:.1} → {:.1} over {} residuals, ΔAIC {:.1}.",
            b.err_p_mmHg, f.err_p_mmHg, b.err_d_mm, f.err_d_mm, b.chi2, f.chi2, f.n_residuals, h.delta_aic
        ));
        let corrected: BTreeMap<String, f64> = f
            .params
            .iter()
            .filter(|(k, _)| b.params.contains_key(*k))
            .map(|(k, v)| (k.clone(), *v))
            .collect();
        lines.push(format!(
            "**Parameters, corrected:** {} (baseline: {}).",
            with_intervals(&corrected, &f.intervals95),
            with_intervals(&b.params, &b.intervals95)
        ));
    }
    lines
}

/// `param_with_interval` of each value, joined by "; ".
fn with_intervals(values: &BTreeMap<String, f64>, intervals: &BTreeMap<String, [f64; 2]>) -> String {
    let one = |(k, v): (&String, &f64)| param_with_interval(k, *v, intervals.get(k));
    values.iter().map(one).collect::<Vec<_>>().join("; ")
}

/// "path = v (lo … hi)", or "(held at its bound)" where the interval is NaN (a parameter
/// at its bound is not in the covariance).
fn param_with_interval(path: &str, value: f64, interval: Option<&[f64; 2]>) -> String {
    match interval {
        Some([lo, hi]) if !(lo.is_nan() || hi.is_nan()) => format!("{path} = {value:.5} ({lo:.5} … {hi:.5})"),
        _ => format!("{path} = {value:.5} (held at its bound)"),
    }
}

/// The candidates that pass the gate too, more than `EQUIVALENT_AIC` but less than
/// `RUNNER_UP_AIC` behind the verdict: less well supported, yet not ruled out by the
/// recording (a band off the section, fitted as a line compliance, came second by 4.8
/// units; notes/diagnosis.md).
fn also_passing(d: &Diagnosis) -> Option<String> {
    let verdict = d.hypotheses.iter().find(|h| h.effect == d.verdict)?;
    let others: Vec<String> = d
        .hypotheses
        .iter()
        .filter(|h| h.passes && h.effect != d.verdict && !d.equivalent.contains(&h.effect))
        .filter(|h| h.delta_aic - verdict.delta_aic < RUNNER_UP_AIC)
        .map(|h| format!("{} ({:.1} AIC units behind)", h.effect, h.delta_aic - verdict.delta_aic))
        .collect();
    (!others.is_empty()).then(|| format!("Also passing the gate, less well supported: {}.", others.join(", ")))
}

/// Burnham & Anderson's "essentially no support" beyond 10 AIC units: a candidate that far
/// behind passes the gate only because the residuals are far beyond the noise, and any
/// extra freedom lowers them.
pub const RUNNER_UP_AIC: f64 = 10.0;

/// One panel per fitted signal (pressure, then the diameter or its two views): weighted
/// residuals against volume, baseline in grey and the verdict's refit in blue, with ±2σ
/// lines.
pub fn residual_svg(d: &Diagnosis) -> String {
    let (w, h, margin) = (720.0, 260.0, 50.0);
    let verdict_fit = d.fits.iter().find(|(k, _)| *k == d.verdict).map(|(_, f)| f);
    let baseline = d.fits.iter().find(|(k, _)| k == "baseline").map(|(_, f)| f);
    let signals = Signal::distinct(baseline.iter().flat_map(|f| f.residuals.iter().map(|r| r.signal)));
    let mut s = String::new();
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{}" font-family="sans-serif" font-size="12">"#,
        signals.len().max(1) as f64 * h
    );
    for (panel, signal) in signals.into_iter().enumerate() {
        let y0 = panel as f64 * h;
        let series: Vec<(&str, &Fit)> = [("#999999", baseline), ("#1f5fbf", verdict_fit)]
            .into_iter()
            .filter_map(|(c, f)| f.map(|f| (c, f)))
            .collect();
        let points = |f: &Fit| -> Vec<(f64, f64)> {
            f.residuals
                .iter()
                .filter(|r| r.signal == signal)
                .map(|r| (r.volume_ml, r.weighted))
                .collect()
        };
        let all: Vec<(f64, f64)> = series.iter().flat_map(|(_, f)| points(f)).collect();
        if all.is_empty() {
            continue;
        }
        let (vmin, vmax) = all
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.0), b.max(p.0)));
        let rmax = all.iter().fold(3.0f64, |a, p| a.max(p.1.abs())) * 1.05;
        let sx = |v: f64| margin + (v - vmin) / (vmax - vmin).max(1e-12) * (w - 2.0 * margin);
        let sy = |r: f64| y0 + h / 2.0 - r / rmax * (h / 2.0 - 25.0);
        let _ = writeln!(
            s,
            r#"<text x="{margin}" y="{}">{} residual (model − recording)/σ against volume, ml ({:.2} … {:.2}); grey: baseline, blue: {}</text>"#,
            y0 + 15.0,
            signal.name(),
            vmin,
            vmax,
            d.verdict
        );
        for level in [-2.0, 0.0, 2.0] {
            let _ = writeln!(
                s,
                r#"<line x1="{margin}" x2="{}" y1="{y:.1}" y2="{y:.1}" stroke="{}" stroke-dasharray="{}"/>"#,
                w - margin,
                if level == 0.0 { "#000" } else { "#c33" },
                if level == 0.0 { "none" } else { "4 3" },
                y = sy(level)
            );
        }
        let _ = writeln!(
            s,
            r#"<text x="5" y="{:.1}">+2σ</text><text x="5" y="{:.1}">−2σ</text>"#,
            sy(2.0) + 4.0,
            sy(-2.0) + 4.0
        );
        for (colour, f) in &series {
            for (v, r) in points(f) {
                let _ = writeln!(
                    s,
                    r#"<circle cx="{:.1}" cy="{:.1}" r="2" fill="{colour}"/>"#,
                    sx(v),
                    sy(r)
                );
            }
        }
    }
    s.push_str("</svg>\n");
    s
}

/// Detectable sizes as a table cell, `path ±size` each ("absorbed" when the baseline
/// takes the whole effect, "–" for none).
/// Detectable sizes as one line: `path ±δ*` each, or that the baseline absorbs it.
pub fn sizes_cell(sizes: &std::collections::BTreeMap<String, f64>) -> String {
    let parts: Vec<String> = sizes
        .iter()
        .map(|(k, v)| {
            if v.is_finite() {
                format!("{k} ±{v:.3e}")
            } else {
                format!("{k}: absorbed by the baseline")
            }
        })
        .collect();
    if parts.is_empty() {
        "–".into()
    } else {
        parts.join("; ")
    }
}

/// Write plan.json and plan.md into `dir` (created).
pub fn write_plan(dir: &Path, plan: &Plan) -> Result<(), ReportError> {
    create_dir(dir)?;
    write(&dir.join("plan.json"), &(serde_json::to_string_pretty(plan)? + "\n"))?;
    write(&dir.join("plan.md"), &plan_markdown(plan))
}

/// "at the default section", or "at 0, 29 mm off the default section" for several.
fn sections_text(sections_mm: &[f64]) -> String {
    match sections_mm {
        [0.0] => "at the default section".into(),
        _ => {
            let list: Vec<String> = sections_mm.iter().map(|z| format!("{z}")).collect();
            format!("at {} mm off the default section", list.join(", "))
        }
    }
}

/// The plan as a table a researcher reads before recording.
pub fn plan_markdown(plan: &Plan) -> String {
    let mut s = String::new();
    let base: Vec<String> = plan.baseline.iter().map(|(k, v)| format!("{k} = {v:.6}")).collect();
    let _ = writeln!(
        s,
        "# What a recording of this problem could reveal\n\n{} samples{}, diameters read {}, noise σ_p {} mmHg, σ_d {} mm{}; baseline {}; a diagnosis at family-wise α = {} over {} candidates (α/m = {:.4}).\n",
        plan.samples,
        if plan.views { " of both views" } else { "" },
        sections_text(&plan.sections_mm),
        plan.noise_pressure_mmHg,
        plan.noise_diameter_mm,
        if plan.views { " per view" } else { "" },
        base.join(", "),
        plan.alpha_family,
        plan.effects.len(),
        plan.p_threshold
    );
    let _ = writeln!(
        s,
        "| effect | named at 80 % from (distance from its null) | mesh allowance λ |"
    );
    let _ = writeln!(s, "|---|---|---|");
    for e in &plan.effects {
        let cell = e
            .error
            .as_deref()
            .map_or_else(|| sizes_cell(&e.detectable_size), |err| format!("failed: {err}"));
        let _ = writeln!(s, "| {} | {} | {:.2} |", e.effect, cell, e.discretisation_lambda);
    }
    let _ = writeln!(
        s,
        "\nLinearised at the problem as written (notes/diagnosis.md, \"What each recording can see\"). An effect smaller than its size would pass a diagnosis unseen; a mesh allowance well above the noise's few units means the fit mesh, not the instrument, limits what is seen."
    );
    for n in &plan.notes {
        let _ = writeln!(s, "\nNote: {n}.");
    }
    let _ = writeln!(s, "\n{} forward solves, {:.1} s.", plan.forward_solves, plan.wall_s);
    s
}
