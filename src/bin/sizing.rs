//! `sizing` command line: a thin layer over the library.
//!
//! Exit codes (contract): 0 success, 2 partial curve (files still written), 1 bad input.

use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use sizing::mesh::balloon::profile_volume;
use sizing::report::run::{
    write_curve_csv, write_energies_csv, write_summary, write_vtk_series, ExplicitSummary, RunSummary,
};
use sizing::solve::{run_explicit, ExplicitRun, ExplicitSettings};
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
    },
    /// List every parameter path of a problem with its unit and value.
    Params {
        problem: PathBuf,
        #[arg(long = "set", value_name = "PATH=VALUE")]
        set: Vec<String>,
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
        } => load(&problem, &set).and_then(|p| run(&p, &solver, &out)),
        Command::Params { problem, set } => load(&problem, &set).map(|p| {
            print_params(&p);
            ExitCode::SUCCESS
        }),
        Command::Demo { out } => Problem::from_toml(DEMO_PROBLEM, "problems/ptsx405_free.toml (bundled)", &[])
            .map_err(anyhow::Error::from)
            .and_then(|p| run(&p, "implicit", &out)),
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

fn run(problem: &Problem, solver: &str, out: &Path) -> Result<ExitCode> {
    if solver != "implicit" && solver != "explicit" {
        anyhow::bail!("--solver {solver}: expected `implicit` or `explicit`");
    }
    let model = Model::from_problem(problem).context("building the model")?;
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
        (solve_implicit(&model, &settings, &mut progress), None)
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
    Ok(())
}
