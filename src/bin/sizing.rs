//! `sizing` command line: a thin layer over the library.
//!
//! Exit codes (contract): 0 success, 2 partial curve (files still written), 1 bad input.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rayon::prelude::*;
use sizing::diagnose::plan::{plan, PlanOptions};
use sizing::diagnose::report::{sizes_cell, write_diagnosis, write_plan};
use sizing::diagnose::{diagnose, DiagnoseOptions};
use sizing::inverse::compare::{compare, ModelCurve, Noise};
use sizing::inverse::grid::default_grid_steps;
use sizing::inverse::identify::{identify_grid_search, identify_with, IdentifyOptions as FitOptions};
use sizing::inverse::synthetic::{nominal_model_curve, synthetic_observed, synthetic_views};
use sizing::inverse::{curve_sensitivities, Recording};
use sizing::mesh::balloon::profile_volume;
use sizing::report::pressure_diameter::pressure_diameter_svg;
use sizing::report::run::{
    write_curve_csv, write_energies_csv, write_summary, write_vtk_series, ExplicitSummary, RunSummary,
};
use sizing::solve::{
    run_explicit, solve_implicit_warm, ExplicitRun, ExplicitSettings, SavedStates, WarmStart, STATES_FILE,
};
use sizing::{solve_implicit, Curve, ImplicitSettings, Model, Problem};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "sizing",
    version,
    about = "Sizing-balloon inflation: simulation and site stiffness"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The diagnosis gate's arguments, the same for `diagnose` and for `plan`.
#[derive(clap::Args, Debug)]
struct GateArgs {
    /// Only this candidate effect (repeatable; default: every one that applies).
    #[arg(long = "candidate", value_name = "EFFECT")]
    candidates: Vec<String>,
    /// Family-wise false-alarm level of the diagnosis.
    #[arg(long, default_value_t = sizing::diagnose::DEFAULT_ALPHA)]
    alpha: f64,
    /// Leave out the mesh allowance, the two finer control meshes (and, with a balloon,
    /// two jittered ones) that estimate the fit mesh's discretisation error (only right
    /// when the recording was simulated on this very mesh).
    #[arg(long)]
    no_mesh_control: bool,
    /// Output directory.
    #[arg(long, default_value = "out")]
    out: PathBuf,
}

impl GateArgs {
    /// The candidates named on the command line, or None for every one that applies.
    fn candidates(&self) -> Option<Vec<String>> {
        (!self.candidates.is_empty()).then(|| self.candidates.clone())
    }
}

#[derive(Subcommand)]
enum Command {
    /// Run a problem file and write curve.csv, summary.json and VTK files.
    Run {
        problem: PathBuf,
        /// Override a parameter: PATH=VALUE (repeatable; see `sizing params`).
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// implicit (default) or explicit.
        #[arg(long, default_value = "implicit")]
        solver: String,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Resume from the states an earlier implicit run of this problem saved
        /// (its --out directory, or its states.json): the saved points are re-converged
        /// from their own states and the run goes on past the last.
        #[arg(long, value_name = "DIR")]
        resume: Option<PathBuf>,
    },
    /// List every parameter path of a problem with its unit and value.
    Params {
        problem: PathBuf,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
    },
    /// Fit parameters to a recording (identify.json).
    Identify {
        problem: PathBuf,
        #[arg(long)]
        recording: PathBuf,
        /// Parameter to fit, optionally with a start value: PATH[=START] (repeatable).
        #[arg(long = "param", value_name = "PATH[=START]")]
        params: Vec<String>,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// gradient (Gauss–Newton on exact sensitivities) or grid (the study's search).
        #[arg(long, default_value = "gradient")]
        method: String,
        /// Pressure noise σ in mmHg (default: estimated from the recording).
        #[arg(long)]
        noise_p: Option<f64>,
        /// Diameter noise σ in mm (default: estimated from the recording).
        #[arg(long)]
        noise_d: Option<f64>,
        /// Grid method: first step, [PATH=]VALUE (repeatable; a bare VALUE with one --param
        /// only; default a third of the start value, 2 ml for inflation.v0_ml).
        #[arg(long, value_name = "[PATH=]VALUE")]
        grid_step: Vec<String>,
        /// Grid method: halve each step until a level with every step at or below its
        /// precision finds no better neighbour, [PATH=]VALUE (repeatable; default the
        /// --precision of that path, else start/60, 0.1 ml for inflation.v0_ml).
        #[arg(long, value_name = "[PATH=]VALUE")]
        grid_precision: Vec<String>,
        /// Stop the gradient fit once the step left would move each parameter by at most
        /// this, in its units (PATH=VALUE, one per --param; the grid's default precision
        /// when --grid-precision is not given)
        #[arg(long, value_name = "PATH=VALUE")]
        precision: Vec<String>,
        /// Profile-likelihood intervals beside the Gauss–Newton ones (a few forward
        /// solves per parameter and side; notes/identification.md).
        #[arg(long)]
        profile: bool,
        /// Skip the finer control mesh whose discretisation-error estimate widens the
        /// intervals (only right when the recording was simulated on this very mesh).
        #[arg(long)]
        no_mesh_control: bool,
        /// The control mesh's refinement ratio (default 1.5, falling back to 4/3 when
        /// that mesh does not solve).
        #[arg(long, value_name = "R")]
        mesh_control_ratio: Option<f64>,
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Forward solves over a grid of parameters, in parallel (sweep.csv).
    Sweep {
        problem: PathBuf,
        /// PATH=FROM:TO:N (repeatable; the grid is their product).
        #[arg(long = "grid", value_name = "PATH=FROM:TO:N", required = true)]
        grid: Vec<String>,
        #[arg(long)]
        recording: Option<PathBuf>,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Diagnose why a recording does not fit: baseline fit, mismatch, candidate physics
    /// (diagnosis.json, diagnosis.md, residuals.svg).
    Diagnose {
        problem: PathBuf,
        #[arg(long)]
        recording: PathBuf,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Free inflation.v0_ml in the baseline as a nuisance parameter.
        #[arg(long)]
        v0_nuisance: bool,
        /// Pressure noise σ in mmHg (default: estimated from the recording).
        #[arg(long)]
        noise_p: Option<f64>,
        /// Diameter noise σ in mm (default: estimated from the recording).
        #[arg(long)]
        noise_d: Option<f64>,
        #[command(flatten)]
        gate: GateArgs,
    },
    /// Before recording: the smallest size of each candidate effect that a diagnosis of
    /// such a recording would name with 80 % probability (plan.json, plan.md).
    Plan {
        problem: PathBuf,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        /// Samples the recording will have, evenly spaced in volume.
        #[arg(long, default_value_t = 60)]
        samples: usize,
        /// Pressure noise σ of the transducer, mmHg.
        #[arg(long, default_value_t = 1.0)]
        noise_p: f64,
        /// Diameter noise σ of the fluoroscopy, mm (per view with --views).
        #[arg(long, default_value_t = 0.2)]
        noise_d: f64,
        /// Both views (AP and LAT) will be recorded.
        #[arg(long)]
        views: bool,
        #[command(flatten)]
        gate: GateArgs,
    },
    /// Write a synthetic recording of a problem's simulated curve with Gaussian noise.
    Synth {
        problem: PathBuf,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
        #[arg(long, default_value_t = 100)]
        samples: usize,
        /// Pressure noise σ, mmHg.
        #[arg(long, default_value_t = 1.0)]
        noise_p: f64,
        /// Diameter noise σ, mm.
        #[arg(long, default_value_t = 0.2)]
        noise_d: f64,
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Record both fluoroscopic views (diameter_ap_mm, diameter_lat_mm, each with
        /// noise σ_d; diameter_mm their mean)
        #[arg(long)]
        views: bool,
        /// Output CSV file.
        #[arg(long)]
        out: PathBuf,
    },
    /// Run the bundled default problem (PTS-X405 free inflation) into out/demo.
    Demo {
        #[arg(long, default_value = "out/demo")]
        out: PathBuf,
    },
}

/// An error from bad input (exit 1), as opposed to a partial result (exit 2).
fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run {
            problem,
            set,
            solver,
            out,
            resume,
        } => load(&problem, &set).and_then(|p| run(&p, &solver, &out, resume.as_deref())),
        Command::Params { problem, set } => load(&problem, &set).map(|p| {
            print_params(&p);
            ExitCode::SUCCESS
        }),
        Command::Identify {
            problem,
            recording,
            params,
            set,
            method,
            noise_p,
            noise_d,
            grid_step,
            grid_precision,
            precision,
            profile,
            no_mesh_control,
            mesh_control_ratio,
            out,
        } => load(&problem, &set).and_then(|p| {
            let options = IdentifyOptions {
                method,
                noise_p,
                noise_d,
                grid_step,
                grid_precision,
                precision,
                profile,
                mesh_control: !no_mesh_control,
                control_ratio: mesh_control_ratio,
            };
            identify(&p, &recording, &params, &options, &out)
        }),
        Command::Sweep {
            problem,
            grid,
            recording,
            set,
            out,
        } => load(&problem, &set).and_then(|p| sweep(&p, &grid, recording.as_deref(), &out)),
        Command::Synth {
            problem,
            set,
            samples,
            noise_p,
            noise_d,
            seed,
            views,
            out,
        } => load(&problem, &set).and_then(|p| synth(&p, samples, (noise_p, noise_d), seed, views, &out)),
        Command::Diagnose {
            problem,
            recording,
            set,
            v0_nuisance,
            noise_p,
            noise_d,
            gate,
        } => load(&problem, &set).and_then(|p| {
            let rec = Recording::load(&recording)?;
            let options = DiagnoseOptions {
                v0_nuisance,
                noise: noise_override(&rec, noise_p, noise_d),
                alpha: gate.alpha,
                candidates: gate.candidates(),
                discretisation_control: !gate.no_mesh_control,
            };
            diagnose_cmd(&p, &rec, &options, &gate.out)
        }),
        Command::Plan {
            problem,
            set,
            samples,
            noise_p,
            noise_d,
            views,
            gate,
        } => load(&problem, &set).and_then(|p| {
            let alpha = gate.alpha;
            anyhow::ensure!(
                alpha > 0.0 && alpha < 1.0,
                "--alpha {alpha}: expected a level in (0, 1)"
            );
            let out = &gate.out;
            let options = PlanOptions {
                samples,
                noise: Noise {
                    pressure_mmhg: noise_p,
                    diameter_mm: noise_d,
                },
                views,
                alpha,
                candidates: gate.candidates(),
                discretisation_control: !gate.no_mesh_control,
            };
            let result = plan(&p, &options)?;
            write_plan(out, &result)?;
            for e in &result.effects {
                let sizes = e.error.clone().unwrap_or_else(|| sizes_cell(&e.detectable_size));
                eprintln!("{:<18} {sizes}", e.effect);
            }
            eprintln!(
                "{} forward solves, {:.1} s; written to {}",
                result.forward_solves,
                result.wall_s,
                out.join("plan.json").display()
            );
            Ok(ExitCode::SUCCESS)
        }),
        Command::Demo { out } => Problem::from_toml(DEMO_PROBLEM, "problems/ptsx405_free.toml (bundled)", &[])
            .map_err(anyhow::Error::from)
            .and_then(|p| run(&p, "implicit", &out, None)),
    };
    match result {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err:#}");
            ExitCode::from(1)
        }
    }
}

const DEMO_PROBLEM: &str = include_str!("../../problems/ptsx405_free.toml");

fn load(path: &Path, set: &[String]) -> Result<Problem> {
    Ok(Problem::load(path, set)?)
}

fn print_params(problem: &Problem) {
    println!("{:<28} {:>8}  value", "path", "unit");
    for e in problem.params() {
        println!("{:<28} {:>8}  {}", e.path, e.unit, e.value);
    }
}

fn progress_bar() -> ProgressBar {
    let bar = ProgressBar::new(1000);
    if std::io::stderr().is_terminal() {
        bar.set_style(
            ProgressStyle::with_template("{bar:40} {percent:>3}% {elapsed_precise} {msg}").expect("valid template"),
        );
    } else {
        bar.set_draw_target(ProgressDrawTarget::hidden());
    }
    bar
}

fn run(problem: &Problem, solver: &str, out: &Path, resume: Option<&Path>) -> Result<ExitCode> {
    if solver != "implicit" && solver != "explicit" {
        anyhow::bail!("--solver {solver}: expected `implicit` or `explicit`");
    }
    anyhow::ensure!(
        resume.is_none() || solver == "implicit",
        "--resume: only an implicit run saves and resumes states"
    );
    let model = Model::from_problem(problem).context("building the model")?;
    let warm = resume.map(|dir| resumed_states(problem, &model, dir)).transpose()?;
    eprintln!(
        "{}: {} membrane elements, {} unknowns; reference volume {:.3} ml (profile {:.3} ml, recorded V0 {:.2} ml)",
        if problem.title.is_empty() {
            "problem"
        } else {
            &problem.title
        },
        model.elements.len(),
        model.dofs.n_free,
        model.v_ref / 1000.0,
        profile_volume(&problem.balloon.profile) / 1000.0,
        model.v0_ml
    );
    if solver == "explicit" {
        // The explicit variant: the free balloon, a site's lumen filled directly, or a
        // balloon inside a site with penalty contact (deflated start included).
        anyhow::ensure!(
            model.rigid_cylinder.is_none(),
            "--solver explicit: [contact] (rigid cylinder) is not supported"
        );
        anyhow::ensure!(
            model.thickness_factor.is_empty(),
            "--solver explicit: a balloon thickness that varies per element (balloon.thickness_gradient, balloon.cone_thickening) is not supported (the lumped mass assumes a uniform wall)"
        );
        anyhow::ensure!(
            !model.sticks(),
            "--solver explicit: site.contact.sticking = {} is a regularisation of the implicit solver; the explicit contact is frictionless (its damping plays that part): set it to 0",
            problem.site.as_ref().map_or(0.0, |s| s.contact.sticking)
        );
    }
    let bar = progress_bar();
    let mut progress = |f: f64| bar.set_position((f.clamp(0.0, 1.0) * 1000.0) as u64);
    let (curve, explicit) = if solver == "explicit" {
        let run = run_explicit(&model, &ExplicitSettings::from_problem(problem), &mut progress);
        (run.curve.clone(), Some(run))
    } else {
        let settings = ImplicitSettings {
            trace: std::env::var_os("SIZING_TRACE").is_some(),
            ..ImplicitSettings::from_problem(problem)
        };
        let curve = match &warm {
            Some(warm) => solve_implicit_warm(&model, &settings, warm, &mut progress),
            None => solve_implicit(&model, &settings, &mut progress),
        };
        (curve, None)
    };
    bar.finish_and_clear();
    write_outputs(problem, &model, &curve, explicit.as_ref(), out)?;
    let end = curve.points.last().expect("start point");
    let work = match &explicit {
        Some(run) => format!(
            "{} time steps of {:.3e} s (limit: {}), max KE/IE once taut {:.2e}",
            curve.stats.steps,
            curve.stats.dt_min_s,
            run.step_limit(),
            curve.stats.max_kinetic_internal_ratio
        ),
        None => format!(
            "{} increments, {} Newton iterations",
            curve.stats.increments, curve.stats.newton_iterations
        ),
    };
    eprintln!(
        "{}: {work}, {:.2} s; end {:.3} ml at {:.2} mmHg, diameter {:.2} mm",
        curve.status(),
        curve.stats.wall_s,
        end.volume_ml,
        end.pressure_mmhg,
        end.diameter_mm
    );
    Ok(match &curve.failure {
        None => ExitCode::SUCCESS,
        Some(f) => {
            eprintln!("partial curve: {f}");
            ExitCode::from(2)
        }
    })
}

/// The warm start that resumes `problem` from the states saved in `dir`.
fn resumed_states(problem: &Problem, model: &Model, dir: &Path) -> Result<WarmStart> {
    let saved = SavedStates::read(dir).context("--resume")?;
    let (v0, step) = (problem.inflation.v0_ml, problem.inflation.grid_step_ml());
    let warm = WarmStart::resume(&saved, model, v0, step).with_context(|| format!("--resume {}", dir.display()))?;
    eprintln!(
        "resuming from {}: the seated state and {} grid points",
        dir.display(),
        warm.grid_points()
    );
    Ok(warm)
}

fn write_outputs(
    problem: &Problem,
    model: &Model,
    curve: &Curve,
    explicit: Option<&ExplicitRun>,
    out: &Path,
) -> Result<()> {
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    write_curve_csv(&out.join("curve.csv"), curve)?;
    let solver = if explicit.is_some() { "explicit" } else { "implicit" };
    let summary = RunSummary {
        explicit: explicit.map(|run| ExplicitSummary::new(run, problem)),
        ..RunSummary::new(model, curve, solver, &problem.title)
    };
    write_summary(&out.join("summary.json"), &summary)?;
    if let Some(run) = explicit {
        write_energies_csv(&out.join("energies.csv"), &run.history)?;
    }
    write_vtk_series(out, model, curve, problem.output.vtk_every)?;
    if explicit.is_none() {
        let (v0, step) = (problem.inflation.v0_ml, problem.inflation.grid_step_ml());
        let states = out.join(STATES_FILE);
        SavedStates::from_curve(curve, v0, step)
            .write(&states)
            .with_context(|| format!("writing {}", states.display()))?;
    }
    Ok(())
}

struct IdentifyOptions {
    method: String,
    noise_p: Option<f64>,
    noise_d: Option<f64>,
    /// `--grid-step [PATH=]VALUE` as given.
    grid_step: Vec<String>,
    /// `--grid-precision [PATH=]VALUE` as given.
    grid_precision: Vec<String>,
    /// `--precision PATH=VALUE` as given.
    precision: Vec<String>,
    profile: bool,
    mesh_control: bool,
    control_ratio: Option<f64>,
}

/// `--grid-step`/`--grid-precision` values in the order of `paths`: `[PATH=]VALUE` each
/// (a bare VALUE only when one parameter is fitted), `defaults` where none is given.
fn grid_values(flag: &str, specs: &[String], paths: &[String], defaults: Vec<f64>) -> Result<Vec<f64>> {
    let mut values = defaults;
    for spec in specs {
        let (slot, value) = match spec.split_once('=') {
            Some((path, value)) => {
                let Some(slot) = paths.iter().position(|p| p == path.trim()) else {
                    anyhow::bail!("{flag} {spec}: `{}` is not a fitted parameter (--param)", path.trim());
                };
                (slot, value)
            }
            None => {
                anyhow::ensure!(
                    paths.len() == 1,
                    "{flag} {spec}: with {} parameters, name the one it is for (PATH=VALUE)",
                    paths.len()
                );
                (0, spec.as_str())
            }
        };
        let value: f64 = value.trim().parse().with_context(|| format!("{flag} {spec}: value"))?;
        anyhow::ensure!(
            value.is_finite() && value > 0.0,
            "{flag} {spec}: expected a positive value"
        );
        values[slot] = value;
    }
    Ok(values)
}

/// `--precision PATH=VALUE` values in the order of `paths` (None when none was given):
/// every one must name a fitted parameter and every fitted parameter must have one.
fn precisions(specs: &[String], paths: &[String]) -> Result<Option<Vec<f64>>> {
    if specs.is_empty() {
        return Ok(None);
    }
    let mut values = vec![None; paths.len()];
    for spec in specs {
        let (path, value) = spec
            .split_once('=')
            .with_context(|| format!("--precision {spec}: expected PATH=VALUE"))?;
        let value: f64 = value
            .trim()
            .parse()
            .with_context(|| format!("--precision {spec}: value"))?;
        anyhow::ensure!(
            value.is_finite() && value > 0.0,
            "--precision {spec}: expected a positive precision"
        );
        let Some(slot) = paths.iter().position(|p| p == path.trim()) else {
            anyhow::bail!(
                "--precision {spec}: `{}` is not a fitted parameter (--param)",
                path.trim()
            );
        };
        values[slot] = Some(value);
    }
    values
        .iter()
        .zip(paths)
        .map(|(v, path)| v.with_context(|| format!("--precision: none given for `{path}` (give one per --param)")))
        .collect::<Result<Vec<_>>>()
        .map(Some)
}

/// Current value of a numeric parameter path.
fn param_value(problem: &Problem, path: &str) -> Result<f64> {
    let entry = problem.params().into_iter().find(|e| e.path == path);
    match entry {
        Some(e) => e
            .value
            .parse()
            .with_context(|| format!("parameter `{path}` is not a number")),
        None => {
            problem.with_overrides(&[format!("{path}=0")], "problem")?;
            anyhow::bail!("parameter `{path}` is not numeric")
        }
    }
}

fn identify(
    problem: &Problem,
    recording: &Path,
    params: &[String],
    options: &IdentifyOptions,
    out: &Path,
) -> Result<ExitCode> {
    let rec = Recording::load(recording)?;
    let specs: Vec<String> = if params.is_empty() {
        vec!["balloon.thickness".into()]
    } else {
        params.to_vec()
    };
    let mut paths = Vec::new();
    let mut start = Vec::new();
    for spec in &specs {
        let (path, value) = match spec.split_once('=') {
            Some((p, v)) => (
                p.trim().to_string(),
                v.trim()
                    .parse::<f64>()
                    .with_context(|| format!("--param {spec}: start value"))?,
            ),
            None => (spec.trim().to_string(), param_value(problem, spec.trim())?),
        };
        paths.push(path);
        start.push(value);
    }
    let fit_options = FitOptions {
        noise: noise_override(&rec, options.noise_p, options.noise_d),
        profile: options.profile,
        mesh_control: options.mesh_control,
        control_ratio: options.control_ratio,
        precision: precisions(&options.precision, &paths)?,
    };
    if let Some(r) = options.control_ratio {
        anyhow::ensure!(
            r.is_finite() && r > 1.0,
            "--mesh-control-ratio {r}: expected a refinement ratio above 1"
        );
    }
    let result = match options.method.as_str() {
        "gradient" => identify_with(problem, &rec, &paths, &start, &fit_options)?,
        "grid" => {
            let (default_step, default_precision) = default_grid_steps(&paths, &start);
            let default_precision = fit_options.precision.clone().unwrap_or(default_precision);
            let steps = grid_values("--grid-step", &options.grid_step, &paths, default_step)?;
            let precision = grid_values("--grid-precision", &options.grid_precision, &paths, default_precision)?;
            identify_grid_search(problem, &rec, &paths, &start, &steps, &precision, &fit_options)?
        }
        other => anyhow::bail!("--method {other}: expected `gradient` or `grid`"),
    };
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let path = out.join("identify.json");
    std::fs::write(&path, serde_json::to_string_pretty(&result)? + "\n")
        .with_context(|| format!("writing {}", path.display()))?;
    write_pressure_diameter(out, &result.pressure_diameter)?;
    if let Some(svg) = pressure_diameter_svg(&result.pressure_diameter, &rec) {
        let path = out.join("pressure_diameter.svg");
        std::fs::write(&path, svg).with_context(|| format!("writing {}", path.display()))?;
    }
    for p in &result.parameters {
        eprintln!(
            "{} = {:.6} (95 % {:.6} .. {:.6}; noise only {:.6} .. {:.6})",
            p.path, p.value, p.lower95, p.upper95, p.noise_lower95, p.noise_upper95
        );
        if let (Some(lo), Some(hi)) = (p.profile_lower95, p.profile_upper95) {
            eprintln!("  profile likelihood 95 % {lo:.6} .. {hi:.6}");
        }
    }
    for w in &result.warnings {
        eprintln!("warning: {w}");
    }
    if let Some(stop) = result.stopped {
        eprintln!("stopped: {}", stop.describe());
    }
    eprintln!(
        "Err_p {:.3} mmHg, Err_d {:.3} mm, {} forward solves, {:.1} s",
        result.err_p_mmHg, result.err_d_mm, result.forward_solves, result.wall_s
    );
    Ok(ExitCode::SUCCESS)
}

/// The site's pressure–diameter curve with its band, as CSV beside identify.json.
fn write_pressure_diameter(out: &Path, points: &[sizing::inverse::band::PdBandPoint]) -> Result<()> {
    let mut text = String::from("diameter_mm,pressure_mmHg,pressure_lower95,pressure_upper95,volume_ml\n");
    for q in points {
        text.push_str(&format!(
            "{:.6},{:.6},{:.6},{:.6},{:.6}\n",
            q.diameter_mm, q.pressure_mmHg, q.pressure_lower95, q.pressure_upper95, q.volume_ml
        ));
    }
    let path = out.join("pressure_diameter.csv");
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))
}

/// Noise levels from the command line, the missing ones estimated from the recording.
fn noise_override(rec: &Recording, noise_p: Option<f64>, noise_d: Option<f64>) -> Option<Noise> {
    match (noise_p, noise_d) {
        (None, None) => None,
        (p, d) => {
            let estimated = Noise::estimate(rec);
            Some(Noise {
                pressure_mmhg: p.unwrap_or(estimated.pressure_mmhg),
                diameter_mm: d.unwrap_or(estimated.diameter_mm),
            })
        }
    }
}

fn diagnose_cmd(problem: &Problem, rec: &Recording, options: &DiagnoseOptions, out: &Path) -> Result<ExitCode> {
    anyhow::ensure!(
        options.alpha > 0.0 && options.alpha < 1.0,
        "--alpha {}: expected a level in (0, 1)",
        options.alpha
    );
    for (name, v) in [
        ("--noise-p", options.noise.map(|n| n.pressure_mmhg)),
        ("--noise-d", options.noise.map(|n| n.diameter_mm)),
    ] {
        if let Some(v) = v {
            anyhow::ensure!(v.is_finite() && v > 0.0, "{name} {v}: expected a positive σ");
        }
    }
    let d = diagnose(problem, rec, options)?;
    write_diagnosis(out, &d)?;
    eprintln!("baseline: {}", d.baseline.mismatch.summary);
    for h in &d.hypotheses {
        eprintln!(
            "{:<18} ΔAIC {:>9.2}  LR {:>9.2}  p {:.2e}  {}",
            h.effect,
            h.delta_aic,
            h.lr_statistic,
            h.p_value,
            if h.passes { "passes" } else { "-" }
        );
    }
    eprintln!(
        "verdict: {}{}; {} forward solves, {:.1} s; written to {}",
        d.verdict,
        if d.equivalent.is_empty() {
            String::new()
        } else {
            format!(" (equivalent: {})", d.equivalent.join(", "))
        },
        d.forward_solves,
        d.wall_s,
        out.join("diagnosis.json").display()
    );
    Ok(ExitCode::SUCCESS)
}

/// One axis of a sweep: PATH=FROM:TO:N.
fn parse_axis(text: &str) -> Result<(String, Vec<f64>)> {
    let (path, range) = text
        .split_once('=')
        .with_context(|| format!("--grid {text}: expected PATH=FROM:TO:N"))?;
    let parts: Vec<&str> = range.split(':').collect();
    anyhow::ensure!(parts.len() == 3, "--grid {text}: expected PATH=FROM:TO:N");
    let from: f64 = parts[0].parse().with_context(|| format!("--grid {text}: FROM"))?;
    let to: f64 = parts[1].parse().with_context(|| format!("--grid {text}: TO"))?;
    let n: usize = parts[2].parse().with_context(|| format!("--grid {text}: N"))?;
    anyhow::ensure!(n >= 1, "--grid {text}: N must be at least 1");
    let values = (0..n)
        .map(|i| {
            if n == 1 {
                from
            } else {
                from + (to - from) * i as f64 / (n - 1) as f64
            }
        })
        .collect();
    Ok((path.trim().to_string(), values))
}

fn sweep(problem: &Problem, grid: &[String], recording: Option<&Path>, out: &Path) -> Result<ExitCode> {
    let axes: Vec<(String, Vec<f64>)> = grid.iter().map(|g| parse_axis(g)).collect::<Result<_>>()?;
    let rec = recording.map(Recording::load).transpose()?;
    let mut points: Vec<Vec<f64>> = vec![Vec::new()];
    for (_, values) in &axes {
        points = points
            .iter()
            .flat_map(|p| values.iter().map(move |v| [p.clone(), vec![*v]].concat()))
            .collect();
    }
    // Check every override before spending time on solves.
    let problems: Vec<Problem> = points
        .iter()
        .map(|values| {
            let mut sets: Vec<String> = axes
                .iter()
                .zip(values)
                .map(|((p, _), v)| format!("{p}={v:e}"))
                .collect();
            if let Some(r) = &rec {
                sets.push(format!(
                    "inflation.v_end_ml={:e}",
                    r.samples.last().map_or(0.0, |s| s.volume_ml)
                ));
            }
            problem.with_overrides(&sets, "problem")
        })
        .collect::<Result<_, _>>()?;
    let bar = progress_bar();
    bar.set_length(problems.len() as u64);
    let rows: Vec<String> = problems
        .par_iter()
        .zip(&points)
        .map(|(p, values)| {
            let row = sweep_point(p, rec.as_ref());
            bar.inc(1);
            let values: Vec<String> = values.iter().map(|v| format!("{v}")).collect();
            format!("{},{row}", values.join(","))
        })
        .collect();
    bar.finish_and_clear();
    std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
    let header: Vec<&str> = axes.iter().map(|(p, _)| p.as_str()).collect();
    let mut text = format!(
        "{},err_p_mmHg,err_d_mm,objective,status,end_pressure_mmHg,end_diameter_mm\n",
        header.join(",")
    );
    for row in rows {
        text.push_str(&row);
        text.push('\n');
    }
    let path = out.join("sweep.csv");
    std::fs::write(&path, text).with_context(|| format!("writing {}", path.display()))?;
    eprintln!("{} grid points written to {}", points.len(), path.display());
    Ok(ExitCode::SUCCESS)
}

/// Err_p, Err_d, objective (Err_p·Err_d), status and end point of one grid point.
fn sweep_point(problem: &Problem, rec: Option<&Recording>) -> String {
    let model = match Model::from_problem(problem) {
        Ok(m) => m,
        Err(e) => return format!(",,,model_error: {},,", e.to_string().replace(',', ";")),
    };
    let curve = solve_implicit(&model, &ImplicitSettings::from_problem(problem), &mut |_| {});
    let end = curve.points.last().expect("start point");
    let (err_p, err_d) = match rec {
        Some(r) => match curve_sensitivities(problem, &model, &curve, &[]) {
            Ok(sens) => {
                let c = compare(&ModelCurve::new(&curve, &sens), r, Noise::estimate(r));
                (c.err_p_mmhg, c.err_d_mm)
            }
            Err(_) => (f64::NAN, f64::NAN),
        },
        None => (f64::NAN, f64::NAN),
    };
    let objective = if err_d.is_finite() { err_p * err_d } else { err_p };
    format!(
        "{err_p},{err_d},{objective},{},{},{}",
        curve.status(),
        end.pressure_mmhg,
        end.diameter_mm
    )
}

fn synth(problem: &Problem, samples: usize, noise: (f64, f64), seed: u64, views: bool, out: &Path) -> Result<ExitCode> {
    anyhow::ensure!(samples >= 2, "--samples must be at least 2");
    let model_curve = nominal_model_curve(problem)?;
    let record = if views { synthetic_views } else { synthetic_observed };
    let rec = record(&model_curve, samples, noise.0, noise.1, seed, &problem.observation);
    std::fs::write(out, rec.to_csv()).with_context(|| format!("writing {}", out.display()))?;
    eprintln!("{} samples written to {}", samples, out.display());
    Ok(ExitCode::SUCCESS)
}
