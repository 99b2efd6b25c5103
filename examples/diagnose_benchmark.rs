//! Diagnosis benchmark (issue 7): recordings with planted effects, made on a finer mesh
//! than the diagnosis uses, then diagnosed blind; prints the confusion table.
//!
//! `cargo run --release --example diagnose_benchmark` (env: SIZING_BENCH_REPS recordings
//! per effect, default 2; SIZING_BENCH_CLEAN clean recordings, default 4;
//! SIZING_BENCH_DIR, default target/diagnose_bench; SIZING_BENCH_FIT and
//! SIZING_BENCH_TRUTH as "n_around,element_length" meshes, default "24,4.0" and "32,3.0").
//! Effects at fixed magnitudes, sign alternating between repetitions: transducer offset
//! ±3 mmHg, line compliance 0.005 ml/mmHg (0.5 ml at 100 mmHg), V0 off by ±1 ml,
//! cones thicker than the body, H (R/r)^a with a = 0.5, 0.3 (1.35×, 1.2× half-way down
//! the cone; the end-to-end gradient of earlier runs is invisible by symmetry, see
//! candidates/balloon_thickness.rs); noise σ = 1 mmHg and 0.2 mm, 60 samples.
//! The recordings go to DIR/recordings/rec_NN.csv and their labels to DIR/labels.csv,
//! which the diagnosis never reads; each diagnosis is what
//! `sizing diagnose problems/ptsx405_free.toml --recording DIR/recordings/rec_NN.csv
//!  --set balloon.n_around=24 --set balloon.element_length=4.0 --out DIR/out/rec_NN`
//! writes (the same library call).
//!
//! `SIZING_BENCH_ONLY=balloon_thickness,none` runs only those rows, `SIZING_BENCH_FROM=k`
//! only the recordings from rec_k on and `SIZING_BENCH_TO=k` only those before rec_k (the
//! others keep their names and seeds; so one recording can be made on another truth mesh).
//!
//! `SIZING_BENCH_SECTION=z` reads the diameter z mm off the default section in the
//! recordings and in the diagnosis alike (`observation.section_offset_mm`; e.g. 29, half-way
//! down the free balloon's cone). `SIZING_BENCH_SECTIONS=z1,z2` records further sections
//! z1, z2 mm off the default one as well (`observation.extra_sections_mm`, columns
//! `diameter_2_mm`, …), in the recordings and in the diagnosis alike.
//!
//! `SIZING_BENCH_SITE=1` benchmarks the site candidates instead, on the lumen-filled tube
//! of study test 2 (problems/tube_compliance.toml, filled to 99.24 mmHg; the balloon in
//! the site waits for robust contact): fit mesh SIZING_BENCH_FIT, truth SIZING_BENCH_TRUTH
//! as "n_around,n_along,n_radial" (default "24,20,2" and "32,30,3"); effects per
//! repetition r = 0, 1: support k = 0.0005, 0.001 MPa/mm (8 %, 15 % of the wall's
//! E h/R² = 0.0066), stiffening β = 0.1, 0.2, a stiff band of factor 0.5 at the section /
//! 1.0 centred 8 mm from it (width 10 mm), pre-stretch λ = 1.15, 1.3. Each diagnosis is
//! `sizing diagnose problems/tube_compliance.toml --recording REC --set
//! site.tube.n_around=24 --set site.tube.n_along=20 --set site.tube.n_radial=2`.
//!
//! `SIZING_BENCH_VIEWS=1` records both fluoroscopic views (AP and LAT, σ = 0.2 mm each,
//! `sizing synth --views`) of the free inflation and plants a calibration error in one:
//! AP scaled by 1 ∓ 0.02, LAT by 1 ± 0.03 (repetitions alternate the sign), plus clean
//! recordings; meshes as above. `SIZING_BENCH_VIEW_SCALE=f` multiplies both magnitudes.
//!
//! `SIZING_BENCH_SITE=tube28` benchmarks the same site effects with the balloon inside
//! the site: study test 3 (the folded PTS-X405 in the 28 mm tube, 36.44 → 56.18 ml),
//! fitted on problems/ptsx405_tube28_coarse.toml as it stands (balloon 32 × 3 mm, tube
//! 32 × 30 × 1), truth SIZING_BENCH_TRUTH as "n_around,element_length,tube_around,
//! tube_along,tube_radial" (default "40,2.4,40,38,2", the coarse mesh refined by 1.25).
//! The magnitudes are the tube's above; against this tube's E h/R² = 0.0034 MPa/mm the
//! supports are 15 % and 30 %. Each diagnosis is `sizing diagnose
//! problems/ptsx405_tube28_coarse.toml --recording REC`.
//!
//! Each planted row also gives its size over the diagnosis's detectable size for that
//! effect (`Hypothesis::detectable_size`, 80 % power): below 1 a miss is what the data
//! allow, not a wrong verdict; the report counts the right verdicts on each side of δ*.

use sizing::diagnose::report::write_diagnosis;
use sizing::diagnose::{candidates, diagnose, DiagnoseOptions, Diagnosis};
use sizing::inverse::synthetic::{nominal_model_curve, synthetic_observed, synthetic_views, NominalCurveError};
use sizing::inverse::Recording;
use sizing::problem::Problem;
use std::collections::BTreeMap;
use std::path::PathBuf;

const PROBLEM: &str = include_str!("../problems/ptsx405_free.toml");
const TUBE: &str = include_str!("../problems/tube_compliance.toml");
const TUBE28: &str = include_str!("../problems/ptsx405_tube28_coarse.toml");

/// The benchmark's problem file and its name.
fn problem_text() -> (&'static str, &'static str) {
    if balloon_in_site() {
        (TUBE28, "ptsx405_tube28_coarse.toml")
    } else if site_mode() {
        (TUBE, "tube_compliance.toml")
    } else {
        (PROBLEM, "ptsx405_free.toml")
    }
}

/// The site candidates' benchmark: on the lumen-filled tube ("1") or with the balloon
/// inside the 28 mm tube ("tube28").
fn site_mode() -> bool {
    std::env::var("SIZING_BENCH_SITE").is_ok_and(|v| v == "1" || v == "tube28")
}

/// The views' benchmark: free inflation recorded in both views (AP and LAT).
fn views_mode() -> bool {
    std::env::var("SIZING_BENCH_VIEWS").is_ok_and(|v| v == "1")
}

fn balloon_in_site() -> bool {
    std::env::var("SIZING_BENCH_SITE").is_ok_and(|v| v == "tube28")
}

/// Balloon and tube mesh overrides from "n_around,element_length,tube_around,tube_along,
/// tube_radial" (the balloon-in-tube benchmark).
fn balloon_and_tube_mesh(name: &str, default: &str) -> Vec<String> {
    let text = std::env::var(name).unwrap_or_else(|_| default.into());
    let v: Vec<&str> = text.split(',').map(str::trim).collect();
    assert_eq!(
        v.len(),
        5,
        "{name}: n_around,element_length,tube_around,tube_along,tube_radial"
    );
    let mut sets = mesh_from(v[0], v[1]);
    sets.extend(tube_mesh_from(&v[2..]));
    sets
}

/// Tube mesh overrides from "n_around,n_along,n_radial".
fn tube_mesh(name: &str, default: &str) -> Vec<String> {
    let text = std::env::var(name).unwrap_or_else(|_| default.into());
    let v: Vec<&str> = text.split(',').map(str::trim).collect();
    assert_eq!(v.len(), 3, "{name}: n_around,n_along,n_radial");
    tube_mesh_from(&v)
}

fn tube_mesh_from(v: &[&str]) -> Vec<String> {
    vec![
        format!("site.tube.n_around={}", v[0]),
        format!("site.tube.n_along={}", v[1]),
        format!("site.tube.n_radial={}", v[2]),
        "output.vtk_every=0".into(),
    ]
}

/// The site candidates' planted effects (DESIGN.md ids) at repetition `r`.
fn site_cases(r: usize) -> Vec<(String, Vec<String>)> {
    let pick = |a: f64, b: f64| if r.is_multiple_of(2) { a } else { b };
    let band_z = pick(0.0, 8.0);
    vec![
        (
            "support".into(),
            vec![format!("site.support.k={}", pick(0.0005, 0.001))],
        ),
        (
            "stiffening".into(),
            vec![format!("site.wall.stiffening={}", pick(0.1, 0.2))],
        ),
        (
            "stiff_band".into(),
            vec![
                format!("site.band.factor={}", pick(0.5, 1.0)),
                format!("site.band.z_mm={band_z}"),
            ],
        ),
        (
            "prestretch".into(),
            vec![format!("site.prestretch={}", pick(1.15, 1.3))],
        ),
    ]
}

fn env_or<T: std::str::FromStr>(name: &str, default: T) -> T {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn mesh(name: &str, default: &str) -> Vec<String> {
    let text = std::env::var(name).unwrap_or_else(|_| default.into());
    let (n, l) = text.split_once(',').expect("n_around,element_length");
    mesh_from(n, l)
}

fn mesh_from(n_around: &str, element_length: &str) -> Vec<String> {
    vec![
        format!("balloon.n_around={}", n_around.trim()),
        format!("balloon.element_length={}", element_length.trim()),
    ]
}

/// The truth's recording: solved on the truth mesh (retrying the slack start with more
/// increments), read through its measurement chain, with noise.
fn record(sets: &[String], seed: u64) -> Result<Recording, String> {
    let mut last = String::new();
    let tries: &[usize] = if balloon_in_site() {
        &[8, 12, 10]
    } else if site_mode() {
        &[30, 40, 24]
    } else {
        &[6, 8, 10]
    };
    for &increments in tries {
        let mut all = sets.to_vec();
        all.push(format!("inflation.increments={increments}"));
        let (text, name) = problem_text();
        let p = Problem::from_toml(text, name, &all).map_err(|e| e.to_string())?;
        let model_curve = match nominal_model_curve(&p) {
            Ok(c) => c,
            Err(NominalCurveError::Solve(f)) => {
                last = f.to_string();
                continue;
            }
            Err(e) => return Err(e.to_string()),
        };
        let record = if views_mode() {
            synthetic_views
        } else {
            synthetic_observed
        };
        let mut rec = record(&model_curve, 60, 1.0, 0.2, seed, &p.observation);
        rec.source = String::new();
        return Ok(rec);
    }
    Err(last)
}

/// The planted effects (label, overrides), `reps` per effect, then `n_clean` clean ones.
fn cases(reps: usize, n_clean: usize) -> Vec<(String, Vec<String>)> {
    let v0 = 69.75;
    let v_end = 83.55;
    let mut cases: Vec<(String, Vec<String>)> = Vec::new();
    // SIZING_BENCH_REP_FROM skips the first repetitions (to extend a run).
    for r in env_or("SIZING_BENCH_REP_FROM", 0usize)..reps {
        if site_mode() {
            cases.extend(site_cases(r));
            continue;
        }
        let sign = if r % 2 == 0 { 1.0 } else { -1.0 };
        if views_mode() {
            let scale: f64 = env_or("SIZING_BENCH_VIEW_SCALE", 1.0);
            cases.push((
                "ap_calibration".into(),
                vec![format!("observation.ap_scale_error={}", -0.02 * sign * scale)],
            ));
            cases.push((
                "lat_calibration".into(),
                vec![format!("observation.lat_scale_error={}", 0.03 * sign * scale)],
            ));
            continue;
        }
        cases.push((
            "pressure_offset".into(),
            vec![format!("observation.pressure_offset_mmhg={}", 3.0 * sign)],
        ));
        cases.push((
            "line_compliance".into(),
            vec!["observation.line_compliance_ml_per_mmhg=0.005".into()],
        ));
        cases.push((
            "v0".into(),
            vec![
                format!("inflation.v0_ml={}", v0 + sign),
                format!("inflation.v_end_ml={}", v_end + sign),
            ],
        ));
        let cone_exponent = if r % 2 == 0 { 0.5 } else { 0.3 };
        cases.push((
            "balloon_thickness".into(),
            vec![format!("balloon.cone_thickening={cone_exponent}")],
        ));
    }
    for _ in 0..n_clean {
        cases.push(("none".into(), Vec::new()));
    }
    cases
}

fn main() {
    let reps: usize = env_or("SIZING_BENCH_REPS", 2);
    let n_clean: usize = env_or("SIZING_BENCH_CLEAN", 4);
    let dir = PathBuf::from(std::env::var("SIZING_BENCH_DIR").unwrap_or_else(|_| "target/diagnose_bench".into()));
    let (fit_mesh, truth_mesh) = if balloon_in_site() {
        // The fit mesh is the coarse file's own; the truth is its r = 1.25 refinement.
        (
            Vec::new(),
            balloon_and_tube_mesh("SIZING_BENCH_TRUTH", "40,2.4,40,38,2"),
        )
    } else if site_mode() {
        let mut fit = tube_mesh("SIZING_BENCH_FIT", "24,20,2");
        fit.push("inflation.increments=12".into());
        (fit, tube_mesh("SIZING_BENCH_TRUTH", "32,30,3"))
    } else {
        (mesh("SIZING_BENCH_FIT", "24,4.0"), mesh("SIZING_BENCH_TRUTH", "32,3.0"))
    };
    let (mut fit_mesh, mut truth_mesh) = (fit_mesh, truth_mesh);
    // Where the diameters are read: the same in the recordings and the diagnosis.
    let sections = [
        std::env::var("SIZING_BENCH_SECTION").map(|z| format!("observation.section_offset_mm={z}")),
        std::env::var("SIZING_BENCH_SECTIONS").map(|zs| format!("observation.extra_sections_mm=[{zs}]")),
    ];
    for set in sections.into_iter().flatten() {
        fit_mesh.push(set.clone());
        truth_mesh.push(set);
    }
    std::fs::create_dir_all(dir.join("recordings")).expect("bench dir");
    let cases = cases(reps, n_clean);
    // SIZING_BENCH_ONLY=effect,...: run only these rows (the others' seeds and names stay).
    let only: Vec<String> = std::env::var("SIZING_BENCH_ONLY")
        .map(|v| v.split(',').map(|e| e.trim().to_string()).collect())
        .unwrap_or_default();
    let first: usize = env_or("SIZING_BENCH_FROM", 0);
    let end: usize = env_or("SIZING_BENCH_TO", usize::MAX);
    let mut labels = String::from("recording,effect,sets,seed\n");
    let mut confusion: BTreeMap<(String, String), usize> = BTreeMap::new();
    let mut rows = Vec::new();
    // (named right, planted) for the planted recordings below and at or above their δ*.
    let mut by_visibility = [(0usize, 0usize); 2];
    let (text, file) = problem_text();
    let problem = Problem::from_toml(text, file, &fit_mesh).expect("fit problem");
    for (k, (effect, sets)) in cases.iter().enumerate() {
        if (!only.is_empty() && !only.contains(effect)) || k < first || k >= end {
            continue;
        }
        let name = format!("rec_{k:02}");
        let seed = 5000 + k as u64;
        let mut all = truth_mesh.clone();
        all.extend(sets.iter().cloned());
        let rec = match record(&all, seed) {
            Ok(r) => r,
            Err(e) => {
                eprintln!("{name}: truth solve failed ({e}); skipped");
                continue;
            }
        };
        let path = dir.join("recordings").join(format!("{name}.csv"));
        std::fs::write(&path, rec.to_csv()).expect("write recording");
        labels.push_str(&format!("{name},{effect},{},{seed}\n", sets.join(" ")));
        std::fs::write(dir.join("labels.csv"), &labels).expect("labels");
        // The diagnosis sees only the file, as the CLI would.
        let rec = Recording::load(&path).expect("read back");
        let d = match diagnose(&problem, &rec, &DiagnoseOptions::default()) {
            Ok(d) => d,
            Err(e) => {
                eprintln!("{name}: diagnosis failed: {e}");
                *confusion.entry((effect.clone(), "error".into())).or_default() += 1;
                continue;
            }
        };
        write_diagnosis(&dir.join("out").join(&name), &d).expect("write diagnosis");
        let best = d.hypotheses.first().map_or("-".to_string(), |h| h.effect.clone());
        let verdict_h = d.hypotheses.iter().find(|h| h.effect == d.verdict);
        let ratios = planted_over_detectable(&problem, effect, sets, &d);
        if let Some(smallest) = ratios.iter().copied().reduce(f64::min) {
            let side = &mut by_visibility[usize::from(smallest >= 1.0)];
            side.0 += usize::from(d.verdict == *effect);
            side.1 += 1;
        }
        let visible = if ratios.is_empty() {
            "-".to_string()
        } else {
            ratios.iter().map(|r| format!("{r:.2}")).collect::<Vec<_>>().join(", ")
        };
        eprintln!(
            "{name}: truth {effect:<17} verdict {:<17} (equivalent {:?}) best ΔAIC {:<17} planted/detectable {visible} baseline Err_p {:.2} → {:.2} mmHg, {} solves, {:.0} s",
            d.verdict,
            d.equivalent,
            best,
            d.baseline.err_p_mmHg,
            verdict_h.and_then(|h| h.fit.as_ref()).map_or(d.baseline.err_p_mmHg, |f| f.err_p_mmHg),
            d.forward_solves,
            d.wall_s
        );
        *confusion.entry((effect.clone(), d.verdict.clone())).or_default() += 1;
        rows.push(format!(
            "| {name} | {effect} | {visible} | {} | {} | {:.2} | {:.2} | {:.3} | {:.3} | {:.1} |",
            d.verdict,
            if d.equivalent.is_empty() {
                "-".into()
            } else {
                d.equivalent.join(", ")
            },
            d.baseline.err_p_mmHg,
            verdict_h
                .and_then(|h| h.fit.as_ref())
                .map_or(d.baseline.err_p_mmHg, |f| f.err_p_mmHg),
            d.baseline.err_d_mm,
            verdict_h
                .and_then(|h| h.fit.as_ref())
                .map_or(d.baseline.err_d_mm, |f| f.err_d_mm),
            verdict_h.map_or(0.0, |h| h.delta_aic),
        ));
    }
    let site = ["support", "stiffening", "stiff_band", "prestretch"];
    let observed = ["pressure_offset", "line_compliance", "v0"];
    let views = ["ap_calibration", "lat_calibration"];
    let effects: Vec<&str> = if site_mode() {
        site.iter().chain(&["none"]).copied().collect()
    } else if views_mode() {
        views.iter().chain(&["none"]).copied().collect()
    } else {
        observed.iter().chain(&["balloon_thickness", "none"]).copied().collect()
    };
    let named: Vec<&str> = if site_mode() {
        site.iter()
            .chain(&observed)
            .chain(&["none", "error"])
            .copied()
            .collect()
    } else if views_mode() {
        views
            .iter()
            .chain(&observed)
            .chain(&["balloon_thickness", "none", "error"])
            .copied()
            .collect()
    } else {
        effects.iter().chain(&["error"]).copied().collect()
    };
    let mut table = format!(
        "| truth \\ named | {} |\n|---|{}\n",
        named.join(" | "),
        "---|".repeat(named.len())
    );
    for e in effects {
        let cells: Vec<String> = named
            .iter()
            .map(|n| {
                confusion
                    .get(&(e.to_string(), n.to_string()))
                    .copied()
                    .unwrap_or(0)
                    .to_string()
            })
            .collect();
        table.push_str(&format!("| {e} | {} |\n", cells.join(" | ")));
    }
    let visibility = format!(
        "Planted at or above their detectable size: named right {}/{}; below it: {}/{}.\n",
        by_visibility[1].0, by_visibility[1].1, by_visibility[0].0, by_visibility[0].1
    );
    let report = format!(
        "Fit mesh {:?}, truth mesh {:?}\n\n{table}\n{visibility}\n| recording | truth | planted / detectable | verdict | equivalent | Err_p before | Err_p after | Err_d before | Err_d after | ΔAIC |\n|---|---|---|---|---|---|---|---|---|---|\n{}\n",
        fit_mesh,
        truth_mesh,
        rows.join("\n")
    );
    std::fs::write(dir.join("confusion.md"), &report).expect("write table");
    println!("{report}");
}

/// The planted size over the diagnosis's detectable size for the truth's own candidate,
/// per planted parameter that has a null (empty for a clean recording or a location).
fn planted_over_detectable(problem: &Problem, effect: &str, sets: &[String], d: &Diagnosis) -> Vec<f64> {
    let (Some(h), Some(c)) = (
        d.hypotheses.iter().find(|h| h.effect == effect),
        candidates::all().into_iter().find(|c| c.id() == effect),
    ) else {
        return Vec::new();
    };
    let params = c.params(problem);
    sets.iter()
        .filter_map(|s| {
            let (path, value) = s.split_once('=')?;
            let value: f64 = value.parse().ok()?;
            let null = params.iter().find(|p| p.path == path)?.null;
            let size = h.detectable_size.get(path)?;
            Some((value - null).abs() / size)
        })
        .collect()
}
