//! The command-line contract: files written, exit codes (0 success, 2 partial curve,
//! 1 bad input), parameter listing, and errors that name the place.

use std::path::PathBuf;
use std::process::Command;

fn sizing() -> Command {
    Command::new(env!("CARGO_BIN_EXE_sizing"))
}

fn problem() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/ptsx405_free.toml")
}

const COARSE: [&str; 4] = ["--set", "balloon.n_around=16", "--set", "balloon.element_length=6"];

#[test]
fn run_writes_curve_summary_and_vtk() {
    let dir = tempfile::tempdir().unwrap();
    let out = sizing()
        .arg("run")
        .arg(problem())
        .args(COARSE)
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.path().join("curve.csv")).unwrap();
    assert!(csv.starts_with("volume_ml,pressure_mmHg,diameter_mm,diameter_ap_mm,diameter_lat_mm"));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "converged");
    assert_eq!(summary["solver"], "implicit");
    for key in [
        "increments",
        "newton_iterations",
        "wall_s",
        "assembly_s",
        "factor_s",
        "solve_s",
    ] {
        assert!(summary[key].is_number(), "summary.json lacks {key}");
    }
    let pvd = std::fs::read_to_string(dir.path().join("balloon.pvd")).unwrap();
    let points = csv.lines().count() - 1;
    assert_eq!(pvd.matches("<DataSet").count(), points);
    assert!(dir.path().join("balloon_0000.vtu").exists());
}

/// `--solver explicit` writes the same files (plus energies.csv) and a summary with the
/// explicit fields. A 1.7 ms inflation keeps the run short; its accuracy is not the point
/// here (tests/explicit_free_inflation.rs checks that).
#[test]
fn explicit_run_writes_the_same_files_and_its_step_fields() {
    let dir = tempfile::tempdir().unwrap();
    let out = sizing()
        .arg("run")
        .arg(problem())
        .args(COARSE)
        .args([
            "--set",
            "explicit.time_scale=2e-6",
            "--set",
            "explicit.fill_bulk_modulus=50",
        ])
        .args(["--solver", "explicit", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.path().join("curve.csv")).unwrap();
    assert!(csv.starts_with("volume_ml,pressure_mmHg,diameter_mm,diameter_ap_mm,diameter_lat_mm"));
    // The default output points are the implicit increments: 6 plus the start.
    assert_eq!(csv.lines().count(), 1 + 7);
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["status"], "converged");
    assert_eq!(summary["solver"], "explicit");
    for key in [
        "increments",
        "newton_iterations",
        "wall_s",
        "assembly_s",
        "factor_s",
        "solve_s",
        "steps",
        "dt_s",
        "dt_membrane_s",
        "dt_fill_s",
        "mass_scale",
        "max_kinetic_internal_ratio",
        "energy_balance_error",
    ] {
        assert!(summary[key].is_number(), "summary.json lacks {key}");
    }
    assert!(summary["dt_limit"] == "membrane" || summary["dt_limit"] == "fill");
    let energies = std::fs::read_to_string(dir.path().join("energies.csv")).unwrap();
    assert!(energies.starts_with("time_s,step,dt_s,volume_ml,fluid_volume_ml,pressure_mmHg,kinetic_Nmm"));
    assert!(dir.path().join("balloon.pvd").exists());

    let out = sizing()
        .arg("run")
        .arg(problem())
        .args(["--solver", "newmark"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("explicit"));
}

#[test]
fn a_partial_curve_exits_with_code_2_and_keeps_its_files() {
    let dir = tempfile::tempdir().unwrap();
    // One Newton iteration and no cut-back cannot converge the slack start.
    let out = sizing()
        .arg("run")
        .arg(problem())
        .args(COARSE)
        .args(["--set", "solver.max_newton=1", "--set", "solver.max_cutbacks=0"])
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2), "{}", String::from_utf8_lossy(&out.stderr));
    let summary = std::fs::read_to_string(dir.path().join("summary.json")).unwrap();
    assert!(summary.contains("increment_too_small"));
    assert!(dir.path().join("curve.csv").exists());
}

#[test]
fn bad_input_exits_with_code_1_and_names_the_place() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.toml");
    std::fs::write(&bad, "[balloon]\nthickness = -0.1\n").unwrap();
    let out = sizing().arg("run").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.toml") && err.contains("balloon.thickness"), "{err}");

    let out = sizing()
        .arg("run")
        .arg(problem())
        .args(["--set", "site.wall.Q=1"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("valid paths"));

    std::fs::write(&bad, "[balloon\n").unwrap();
    let out = sizing().arg("params").arg(&bad).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 1"));

    let out = sizing()
        .arg("run")
        .arg(dir.path().join("missing.toml"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn params_lists_paths_with_units_and_values() {
    let out = sizing()
        .arg("params")
        .arg(problem())
        .args(["--set", "balloon.thickness=0.07"])
        .output()
        .unwrap();
    assert!(out.status.success());
    let text = String::from_utf8_lossy(&out.stdout);
    let line = text
        .lines()
        .find(|l| l.starts_with("balloon.thickness "))
        .expect("thickness listed");
    assert!(line.contains("mm") && line.contains("0.07"), "{line}");
    assert!(text
        .lines()
        .any(|l| l.starts_with("inflation.v0_ml ") && l.contains("ml")));
    assert!(text
        .lines()
        .any(|l| l.starts_with("balloon.ogden.mu[0] ") && l.contains("MPa")));
}

#[test]
fn synth_identify_and_sweep_write_their_contract_files() {
    let dir = tempfile::tempdir().unwrap();
    let rec = dir.path().join("rec.csv");
    let truth = ["--set", "balloon.thickness=0.042"];
    let out = sizing()
        .arg("synth")
        .arg(problem())
        .args(COARSE)
        .args(truth)
        .args(["--samples", "40"])
        .arg("--out")
        .arg(&rec)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    // With --views both views are recorded and the mean column is their average.
    let views = dir.path().join("views.csv");
    let out = sizing()
        .arg("synth")
        .arg(problem())
        .args(COARSE)
        .args(["--samples", "10", "--views", "--out"])
        .arg(&views)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let recorded = sizing::inverse::Recording::load(&views).unwrap();
    assert!(recorded.has_views());
    for s in &recorded.samples {
        let (ap, lat) = (s.diameter_ap_mm.unwrap(), s.diameter_lat_mm.unwrap());
        // Written with 6 decimals: the mean agrees to their rounding.
        assert!((s.diameter_mm.unwrap() - 0.5 * (ap + lat)).abs() < 2e-6, "{s:?}");
    }

    let identify = || {
        let mut command = sizing();
        command
            .arg("identify")
            .arg(problem())
            .args(COARSE)
            .arg("--recording")
            .arg(&rec);
        command
    };
    // A control "refined" by 1 would divide by r^q − 1 = 0: refused before any solve.
    let out = identify().args(["--mesh-control-ratio", "1"]).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("--mesh-control-ratio 1") && err.contains("above 1"),
        "{err}"
    );
    // A precision must be PATH=VALUE, positive, and name a fitted parameter.
    for (bad, says) in [
        ("balloon.thickness", "expected PATH=VALUE"),
        ("balloon.thickness=-1", "positive"),
        ("site.wall.E=0.01", "not a fitted parameter"),
    ] {
        let out = identify()
            .args(["--param", "balloon.thickness=0.03", "--precision", bad])
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(1), "{bad}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!("--precision {bad}")) && err.contains(says),
            "{bad}: {err}"
        );
    }
    // The grid's steps: a bare value only with one parameter, a path must be fitted.
    let two = [
        "--method",
        "grid",
        "--param",
        "balloon.thickness=0.03",
        "--param",
        "inflation.v0_ml",
    ];
    for (flag, bad, says) in [
        ("--grid-step", "0.01", "name the one it is for"),
        ("--grid-step", "site.wall.E=0.1", "not a fitted parameter"),
        ("--grid-precision", "inflation.v0_ml=0", "positive"),
    ] {
        let out = identify().args(two).args([flag, bad]).output().unwrap();
        assert_eq!(out.status.code(), Some(1), "{flag} {bad}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            err.contains(&format!("{flag} {bad}")) && err.contains(says),
            "{flag} {bad}: {err}"
        );
    }

    let out = identify()
        .args(["--param", "balloon.thickness=0.03", "--profile"])
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("identify.json")).unwrap()).unwrap();
    let p = &json["parameters"][0];
    assert_eq!(p["path"], "balloon.thickness");
    for key in ["value", "lower95", "upper95", "profile_lower95", "profile_upper95"] {
        assert!(p[key].is_number(), "{key}");
    }
    // The mesh control (on by default) only widens the noise interval.
    let f = |key: &str| p[key].as_f64().unwrap();
    assert!(f("lower95") <= f("noise_lower95") && f("noise_upper95") <= f("upper95"));
    assert!(json["mesh_control"]["rms_pressure_sigma"].is_number());
    let pd = json["pressure_diameter"].as_array().unwrap();
    assert!(
        pd.len() > 3
            && pd
                .iter()
                .all(|q| q["pressure_lower95"].as_f64() <= q["pressure_upper95"].as_f64())
    );
    let csv = std::fs::read_to_string(dir.path().join("pressure_diameter.csv")).unwrap();
    assert_eq!(csv.lines().count(), pd.len() + 1);
    // The same curve plotted: one vertex of the fitted line per band point.
    let svg = std::fs::read_to_string(dir.path().join("pressure_diameter.svg")).unwrap();
    let line = svg.split(r#"class="fit" points=""#).nth(1).unwrap();
    let vertices = line[..line.find('"').unwrap()].split(' ').count();
    assert_eq!(vertices, pd.len(), "{svg}");
    for key in ["err_p_mmHg", "err_d_mm", "forward_solves", "wall_s"] {
        assert!(json[key].is_number(), "{key}");
    }
    assert!(json["curve"].as_array().is_some_and(|c| !c.is_empty()));
    // A converged fit says which rule ended it (levenberg::LmStop, snake_case).
    let stopped = json["stopped"].as_str().unwrap();
    assert!(
        ["relative_offset", "rejected_near_optimum", "small_step"].contains(&stopped),
        "{stopped}"
    );
    // Every forward solve is recorded, the fit's first, the profile's and control's after.
    let evaluations = json["evaluations"].as_array().unwrap();
    assert_eq!(evaluations.len() as u64, json["forward_solves"].as_u64().unwrap());
    assert_eq!(evaluations[0]["stage"], "fit");
    assert!(evaluations.iter().any(|e| e["stage"] == "profile"));
    assert!(evaluations.last().unwrap()["stage"]
        .as_str()
        .unwrap()
        .starts_with("control"));

    let out = sizing()
        .arg("sweep")
        .arg(problem())
        .args(COARSE)
        .args(["--grid", "balloon.thickness=0.038:0.046:3", "--recording"])
        .arg(&rec)
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.path().join("sweep.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("balloon.thickness,err_p_mmHg,err_d_mm,objective"));
    assert_eq!(lines.len(), 4);
    // The grid point at the truth has the smallest pressure error.
    let err_p: Vec<f64> = lines[1..]
        .iter()
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    assert!(err_p[1] < err_p[0] && err_p[1] < err_p[2], "{err_p:?}");

    let out = sizing()
        .arg("sweep")
        .arg(problem())
        .args(["--grid", "balloon.thickness=1:2"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
}

#[test]
fn tube_run_stops_at_the_pressure_and_writes_the_wall() {
    let dir = tempfile::tempdir().unwrap();
    let tube = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/tube_compliance.toml");
    let coarse = [
        "--set",
        "site.tube.n_around=16",
        "--set",
        "site.tube.n_along=8",
        "--set",
        "inflation.increments=6",
    ];
    let out = sizing()
        .arg("run")
        .arg(&tube)
        .args(coarse)
        .arg("--out")
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.path().join("curve.csv")).unwrap();
    let pressures: Vec<f64> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').nth(1).unwrap().parse().unwrap())
        .collect();
    // Stops at the first point at or above p_stop (99.24 mmHg), not before.
    assert!(*pressures.last().unwrap() >= 99.24);
    assert!(pressures[..pressures.len() - 1].iter().all(|p| *p < 99.24));
    assert!(dir.path().join("wall.pvd").exists() && dir.path().join("balloon.pvd").exists());
    let params = sizing().arg("params").arg(&tube).output().unwrap();
    let text = String::from_utf8_lossy(&params.stdout);
    assert!(text
        .lines()
        .any(|l| l.starts_with("site.wall.E ") && l.contains("MPa") && l.contains("0.55")));
    assert!(text.lines().any(|l| l.starts_with("site.wall.nu ")));
    assert!(text
        .lines()
        .any(|l| l.starts_with("site.wall.law ") && l.contains("hencky")));
}

#[test]
fn explicit_tube_run_names_the_wall_step_and_stops_at_the_pressure() {
    let dir = tempfile::tempdir().unwrap();
    let tube = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/tube_compliance.toml");
    let sets = [
        "site.tube.n_radial=1",
        "site.tube.n_around=16",
        "site.tube.n_along=8",
        "inflation.increments=6",
        "explicit.fill_bulk_modulus=10",
        "explicit.time_scale=1e-5",
        "explicit.damping=250",
    ];
    let out = sizing()
        .arg("run")
        .arg(&tube)
        .args(sets.iter().flat_map(|s| ["--set", s]))
        .args(["--solver", "explicit", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["solver"], "explicit");
    assert_eq!(summary["dt_limit"], "wall");
    assert!(summary["dt_wall_s"].is_number() && summary["dt_fill_s"].is_number());
    // A lumen cavity has no membrane, and there is no contact: no step of their own.
    assert!(summary["dt_membrane_s"].is_null() && summary["dt_contact_s"].is_null());
    assert!(summary["end_pressure_mmHg"].as_f64().unwrap() >= 99.24);
    assert!(dir.path().join("wall.pvd").exists());

    // A rigid cylinder is not supported by the explicit solver: exit 1, naming it.
    let text = std::fs::read_to_string(problem()).unwrap() + "\n[contact]\nrigid_cylinder_radius = 21.0\n";
    let with_cylinder = dir.path().join("cylinder.toml");
    std::fs::write(&with_cylinder, text).unwrap();
    let out = sizing()
        .arg("run")
        .arg(&with_cylinder)
        .args(COARSE)
        .args(["--solver", "explicit"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("[contact]"));
}

/// `site.contact.sticking` regularises the implicit solver only: the explicit one refuses
/// it (exit 1, naming the path) instead of ignoring it, before any solve.
#[test]
fn explicit_run_refuses_sticking() {
    let tube28 = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("problems/ptsx405_tube28_coarse.toml");
    let dir = tempfile::tempdir().unwrap();
    let out = sizing()
        .arg("run")
        .arg(&tube28)
        .args(["--set", "site.contact.sticking=0.1", "--solver", "explicit", "--out"])
        .arg(dir.path())
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("site.contact.sticking = 0.1") && stderr.contains("implicit"),
        "{stderr}"
    );
}

/// `sizing run` of the coarse free inflation with `extra` arguments into `out`: the exit
/// code and stderr.
fn run_coarse(out: &std::path::Path, extra: &[&str]) -> (Option<i32>, String) {
    let o = sizing()
        .arg("run")
        .arg(problem())
        .args(COARSE)
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap();
    (o.status.code(), String::from_utf8_lossy(&o.stderr).to_string())
}

/// Pressures and diameters of a run's curve.csv, by row.
fn curve_rows(dir: &std::path::Path) -> Vec<(f64, f64, f64)> {
    let csv = std::fs::read_to_string(dir.join("curve.csv")).unwrap();
    csv.lines()
        .skip(1)
        .map(|line| {
            let v: Vec<f64> = line.split(',').take(3).map(|x| x.parse().unwrap()).collect();
            (v[0], v[1], v[2])
        })
        .collect()
}

/// Source: `sizing run --resume` (solve::implicit::resume). Goal: a run stopped half way
/// and resumed from its states.json ends on the cold run's curve, in fewer Newton
/// iterations. Set-up: the coarse free inflation, run to 76.65 ml in 3 increments (the
/// first half of the file's 6 increments of 2.3 ml), then the whole file resumed from it,
/// and the whole file cold. Expected: the same volumes; pressures and diameters within
/// 1e-6 relative and 1e-6 mm (both runs stop at force residuals of 1e-9 of the internal
/// force and volume errors of 1e-11, so they differ by about that fraction, amplified by
/// the slack start's conditioning; three orders of margin, far below any noise); bad
/// states (another mesh) exit 1 naming the mesh.
#[test]
fn a_resumed_run_ends_on_the_cold_curve() {
    let dirs = [(); 3].map(|_| tempfile::tempdir().unwrap());
    let [half, resumed, cold] = dirs.each_ref().map(|d| d.path());
    let (code, err) = run_coarse(
        half,
        &["--set", "inflation.v_end_ml=76.65", "--set", "inflation.increments=3"],
    );
    assert_eq!(code, Some(0), "{err}");
    assert!(half.join("states.json").exists());
    let (code, err) = run_coarse(resumed, &["--resume", half.to_str().unwrap()]);
    assert_eq!(code, Some(0), "{err}");
    assert!(err.contains("resuming from"), "{err}");
    let (code, err) = run_coarse(cold, &[]);
    assert_eq!(code, Some(0), "{err}");
    let (r, c) = (curve_rows(resumed), curve_rows(cold));
    assert_eq!(r.len(), c.len());
    for (a, b) in r.iter().zip(&c) {
        assert!((a.0 - b.0).abs() < 1e-9, "volumes {} and {}", a.0, b.0);
        assert!(
            (a.1 - b.1).abs() <= 1e-6 * b.1.abs().max(1.0),
            "pressures {} and {}",
            a.1,
            b.1
        );
        assert!((a.2 - b.2).abs() <= 1e-6, "diameters {} and {}", a.2, b.2);
    }
    assert!(
        newton_iterations(resumed) < newton_iterations(cold),
        "{} against {}",
        newton_iterations(resumed),
        newton_iterations(cold)
    );
    let (code, err) = run_coarse(
        tempfile::tempdir().unwrap().path(),
        &["--set", "balloon.n_around=20", "--resume", half.to_str().unwrap()],
    );
    assert_eq!(code, Some(1), "{err}");
    assert!(err.contains("nodes"), "{err}");
}

/// Goal: states saved by a longer run resume a shorter one on the same grid (the saved
/// points past its end are not used). Set-up: the coarse free inflation's 6 increments
/// saved, then resumed to 76.65 ml (3 increments of the same 2.3 ml). Expected: the
/// resumed run says it uses the saved points and ends at 76.65 ml on the saved curve's
/// point there (re-converged from itself: the same pressure to 1e-9 relative) without a
/// Newton iteration (each saved point is already an equilibrium of this problem within
/// the tolerances; a cold run to 76.65 ml takes 19).
#[test]
fn states_of_a_longer_run_resume_a_shorter_one() {
    let (whole, short) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let run = |out: &std::path::Path, extra: &[&str]| {
        let (code, err) = run_coarse(out, extra);
        assert_eq!(code, Some(0), "{err}");
        err
    };
    run(whole.path(), &[]);
    let err = run(
        short.path(),
        &[
            "--set",
            "inflation.v_end_ml=76.65",
            "--set",
            "inflation.increments=3",
            "--resume",
            whole.path().to_str().unwrap(),
        ],
    );
    assert!(err.contains("6 grid points"), "{err}");
    let (w, s) = (curve_rows(whole.path()), curve_rows(short.path()));
    let end = s.last().unwrap();
    assert!((end.0 - 76.65).abs() < 1e-9, "{end:?}");
    let saved = w.iter().find(|r| (r.0 - end.0).abs() < 1e-9).unwrap();
    assert!((saved.1 - end.1).abs() <= 1e-9 * saved.1, "{saved:?} against {end:?}");
    assert_eq!(newton_iterations(short.path()), 0);
}

/// `newton_iterations` of a run's summary.json.
fn newton_iterations(dir: &std::path::Path) -> u64 {
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    s["newton_iterations"].as_u64().unwrap()
}

/// Source: decisions.md, "A recording with further sections". Goal: a further section
/// goes from the problem (`--set PATH=[...]`) through `run` and `synth` to `identify`,
/// and a mismatch between recording and problem, or a plane off the balloon, is bad
/// input naming the place. Set-up: the coarse free balloon read 29 mm off the centre
/// too, a noisy recording at H = 0.042 mm. Expected: curve.csv and the recording carry
/// `diameter_2_mm`; identify with the section refits H with an interval that covers the
/// truth (95 %, the recording's own seed); without it, exit 1 naming the column count
/// and the path; planes [0, 40] mm, exit 1 naming `observation.extra_sections_mm[1]` (the
/// balloon ends 34.05 mm from its centre).
#[test]
fn further_sections_flow_from_run_and_synth_to_identify() {
    let dir = tempfile::tempdir().unwrap();
    let cone = ["--set", "observation.extra_sections_mm=[29]"];
    let out = sizing()
        .arg("run")
        .arg(problem())
        .args(COARSE)
        .args(cone)
        .arg("--out")
        .arg(dir.path().join("run"))
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let csv = std::fs::read_to_string(dir.path().join("run/curve.csv")).unwrap();
    assert!(
        csv.lines()
            .next()
            .unwrap()
            .ends_with(",diameter_2_mm,diameter_2_ap_mm,diameter_2_lat_mm"),
        "{csv}"
    );
    let rec = dir.path().join("rec.csv");
    let out = sizing()
        .arg("synth")
        .arg(problem())
        .args(COARSE)
        .args(cone)
        .args(["--set", "balloon.thickness=0.042", "--samples", "40", "--out"])
        .arg(&rec)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(sizing::inverse::Recording::load(&rec).unwrap().extra_sections(), 1);
    let identify = |extra: &[&str], out_dir: &str| {
        sizing()
            .arg("identify")
            .arg(problem())
            .args(COARSE)
            .args(extra)
            .args(["--param", "balloon.thickness=0.038", "--recording"])
            .arg(&rec)
            .arg("--out")
            .arg(dir.path().join(out_dir))
            .output()
            .unwrap()
    };
    let out = identify(&cone, "fit");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("fit/identify.json")).unwrap()).unwrap();
    let p = &json["parameters"][0];
    let (lo, hi) = (p["lower95"].as_f64().unwrap(), p["upper95"].as_f64().unwrap());
    assert!(lo < 0.042 && 0.042 < hi, "{p}");
    let out = identify(&[], "refused");
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("records 1 further section") && err.contains("observation.extra_sections_mm"),
        "{err}"
    );
    let out = sizing()
        .arg("run")
        .arg(problem())
        .args(COARSE)
        .args(["--set", "observation.extra_sections_mm=[0, 40]", "--out"])
        .arg(dir.path().join("off"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("observation.extra_sections_mm[1] = 40") && err.contains("misses"),
        "{err}"
    );
}
