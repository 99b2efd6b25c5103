//! The partial derivative ∂r/∂θ of the residual at fixed positions and pressure, by
//! central differences of the assembled residual of two models built at θ ± h (forward
//! difference at the lower end of θ's valid range), and the same for the sticking
//! springs' stiffness k(θ).

use super::SensitivityError;
use crate::assembly::Assembler;
use crate::model::Model;
use crate::problem::Problem;

pub(super) const V0_PATH: &str = "inflation.v0_ml";

/// A parameter's perturbed models for the difference of the residual.
pub(super) struct Perturbed {
    /// The difference's denominator: 2h central, h forward.
    step: f64,
    models: Option<(Model, Model, Assembler, Assembler)>,
}

pub(super) fn perturbed(problem: &Problem, base: &Model, path: &str) -> Result<Perturbed, SensitivityError> {
    if path == V0_PATH {
        return Ok(Perturbed {
            step: 1.0,
            models: None,
        });
    }
    let entry = problem.params().into_iter().find(|e| e.path == path);
    let value: f64 = match entry {
        Some(e) => e
            .value
            .parse()
            .map_err(|_| SensitivityError::NotNumeric { path: path.into() })?,
        None => {
            // Let the override report the unknown path with the valid ones.
            problem.with_overrides(&[format!("{path}=0")], "problem")?;
            return Err(SensitivityError::NotNumeric { path: path.into() });
        }
    };
    let step = 1e-6 * value.abs().max(1e-3);
    let build = |v: f64| -> Result<Model, SensitivityError> {
        let p = problem.with_overrides(&[format!("{path}={v:e}")], "problem")?;
        Model::from_problem(&p).map_err(|e| SensitivityError::Model {
            path: path.into(),
            message: e.to_string(),
        })
    };
    // Below the valid range (θ − h rejected as input): forward difference from θ.
    let (plus, (minus, span)) = (
        build(value + step)?,
        match build(value - step) {
            Ok(m) => (m, 2.0 * step),
            Err(SensitivityError::Problem(_)) => (build(value)?, step),
            Err(e) => return Err(e),
        },
    );
    if plus.mesh.nodes != base.mesh.nodes || minus.mesh.nodes != base.mesh.nodes {
        return Err(SensitivityError::ChangesMesh { path: path.into() });
    }
    // The residual does not see the plane, so its difference would report ∂d/∂θ = 0.
    let planes = |m: &Model| (m.section_z, m.extra_section_z.clone());
    if planes(&plus) != planes(base) || planes(&minus) != planes(base) {
        return Err(SensitivityError::MovesSection { path: path.into() });
    }
    let (mut ap, mut am) = (Assembler::new(&plus), Assembler::new(&minus));
    // assembled at converged states of the curve, far apart: relaxed modes make each
    // residual the exact reduced gradient at that state
    ap.set_relax_modes(true);
    am.set_relax_modes(true);
    Ok(Perturbed {
        step: span,
        models: Some((plus, minus, ap, am)),
    })
}

impl Perturbed {
    /// The V0 parameter, which moves only the volume targets.
    pub(super) fn is_v0(&self) -> bool {
        self.models.is_none()
    }

    /// Residual derivative ∂r/∂θ at fixed positions and pressure (free dofs).
    pub(super) fn residual_derivative(&mut self, x: &[[f64; 3]], pressure: f64) -> Result<Vec<f64>, SensitivityError> {
        let (plus, minus, ap, am) = self.models.as_mut().expect("not the V0 parameter");
        let mut out_p = ap.new_output();
        let mut out_m = am.new_output();
        let inverted = |e: crate::assembly::AssemblyError| SensitivityError::Model {
            path: "-".into(),
            message: e.to_string(),
        };
        ap.assemble(plus, x, pressure, &mut out_p).map_err(inverted)?;
        am.assemble(minus, x, pressure, &mut out_m).map_err(inverted)?;
        Ok((0..out_p.grad_energy.len())
            .map(|i| {
                let rp = out_p.grad_energy[i] - pressure * out_p.grad_volume[i];
                let rm = out_m.grad_energy[i] - pressure * out_m.grad_volume[i];
                (rp - rm) / self.step
            })
            .collect())
    }

    /// ∂k/∂θ of slave `slave`'s sticking spring (k ∝ μ0 H of the balloon; 0 for V0).
    pub(super) fn sticking_rate(&self, slave: usize) -> f64 {
        let Some((plus, minus, _, _)) = &self.models else {
            return 0.0;
        };
        let k = |m: &Model| m.wall_contact.as_ref().map_or(0.0, |c| c.sticking[slave]);
        (k(plus) - k(minus)) / self.step
    }
}
