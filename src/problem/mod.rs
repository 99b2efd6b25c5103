//! Problem files: the serde schema, loading with overrides, validation, parameter paths.
//!
//! A problem is read in three passes, so that every error names its place: TOML syntax
//! (line and column), schema (the unknown or mistyped field), then physical validity
//! (the field and the range expected). `--set PATH=VALUE` overrides act on the full tree,
//! defaults included, before the schema pass.

pub mod params;
pub mod schema;
mod site_checks;

pub use params::{param_entries, set_param, split_assignment, ParamEntry};
pub use schema::*;

use std::path::Path;

/// Largest `site.contact.sticking`: beyond ten times the membrane's own stiffness the
/// springs would hold the balloon, not regularise it.
const MAX_STICKING: f64 = 10.0;

/// Bad input in a problem file or an override.
#[derive(Debug, thiserror::Error)]
pub enum ProblemError {
    #[error("{file}: cannot read: {message}")]
    Io { file: String, message: String },
    #[error("{file}: {message}")]
    Parse { file: String, message: String },
    #[error("{file}: field `{field}`: expected {expected}, found {found}")]
    Invalid {
        file: String,
        field: String,
        expected: String,
        found: String,
    },
    #[error("unknown parameter path `{path}`; valid paths: {valid}")]
    UnknownPath { path: String, valid: String },
    #[error("parameter `{path}`: cannot set to `{value}`: expected {expected}")]
    BadValue {
        path: String,
        value: String,
        expected: String,
    },
    #[error("override `{text}`: expected PATH=VALUE")]
    BadAssignment { text: String },
}

impl Problem {
    /// Read a problem file and apply `PATH=VALUE` overrides.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Problem, ProblemError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ProblemError::Io {
            file: file.clone(),
            message: e.to_string(),
        })?;
        let mut problem = Problem::from_toml(&text, &file, overrides)?;
        if let Some(site) = problem.site.as_mut() {
            let dir = path.parent().unwrap_or(Path::new("."));
            for file in [&mut site.mesh_file, &mut site.surface_file] {
                if !file.is_empty() && Path::new(file.as_str()).is_relative() {
                    *file = dir.join(file.as_str()).display().to_string();
                }
            }
        }
        Ok(problem)
    }

    /// Parse problem text (`file` names it in errors) and apply overrides.
    pub fn from_toml(text: &str, file: &str, overrides: &[String]) -> Result<Problem, ProblemError> {
        let parse_err = |e: toml::de::Error| ProblemError::Parse {
            file: file.to_string(),
            message: e.to_string().trim_end().to_string(),
        };
        let problem: Problem = toml::from_str(text).map_err(parse_err)?;
        let problem = problem.with_overrides(overrides, file)?;
        problem.validate(file)?;
        Ok(problem)
    }

    /// The full parameter tree, defaults included.
    pub fn to_tree(&self) -> toml::Value {
        toml::Value::try_from(self).expect("a problem always serialises")
    }

    /// A copy with `PATH=VALUE` overrides applied (types kept, paths checked).
    pub fn with_overrides(&self, overrides: &[String], file: &str) -> Result<Problem, ProblemError> {
        if overrides.is_empty() {
            return Ok(self.clone());
        }
        let mut tree = self.to_tree();
        for text in overrides {
            let (path, value) = split_assignment(text)?;
            set_param(&mut tree, path, value)?;
        }
        tree.try_into().map_err(|e: toml::de::Error| ProblemError::Parse {
            file: format!("{file} (after --set)"),
            message: e.to_string().trim_end().to_string(),
        })
    }

    /// Every parameter path with unit and value.
    pub fn params(&self) -> Vec<ParamEntry> {
        param_entries(&self.to_tree())
    }

    /// Physical validity of every field; errors name the field and the range expected.
    pub fn validate(&self, file: &str) -> Result<(), ProblemError> {
        let check = |ok: bool, field: &str, expected: &str, found: String| {
            if ok {
                Ok(())
            } else {
                Err(ProblemError::Invalid {
                    file: file.to_string(),
                    field: field.to_string(),
                    expected: expected.to_string(),
                    found,
                })
            }
        };
        // A string setting that must be one of `options`.
        let choice = |value: &str, field: &str, options: &[&str]| {
            let listed: Vec<String> = options.iter().map(|o| format!("\"{o}\"")).collect();
            check(
                options.contains(&value),
                field,
                &format!("one of {}", listed.join(", ")),
                format!("\"{value}\""),
            )
        };
        let b = &self.balloon;
        let positive = |v: f64| v.is_finite() && v > 0.0;
        check(
            positive(b.thickness),
            "balloon.thickness",
            "a positive length in mm",
            b.thickness.to_string(),
        )?;
        check(
            b.thickness_gradient.is_finite() && b.thickness_gradient.abs() < 1.0,
            "balloon.thickness_gradient",
            "a relative gradient with |g| < 1 (the thickness must stay positive at both ends)",
            b.thickness_gradient.to_string(),
        )?;
        check(
            b.cone_thickening.is_finite() && b.cone_thickening.abs() <= 2.0,
            "balloon.cone_thickening",
            "an exponent with |a| <= 2 (H (R/r)^a; a = 1 is thickness inverse to the hoop stretch)",
            b.cone_thickening.to_string(),
        )?;
        let o = &self.observation;
        check(
            o.pressure_offset_mmhg.is_finite(),
            "observation.pressure_offset_mmhg",
            "a finite offset in mmHg",
            o.pressure_offset_mmhg.to_string(),
        )?;
        check(
            o.line_compliance_ml_per_mmhg.is_finite() && o.line_compliance_ml_per_mmhg >= 0.0,
            "observation.line_compliance_ml_per_mmhg",
            "a compliance >= 0 in ml/mmHg",
            o.line_compliance_ml_per_mmhg.to_string(),
        )?;
        check(
            o.section_offset_mm.is_finite(),
            "observation.section_offset_mm",
            "a finite axial offset in mm",
            o.section_offset_mm.to_string(),
        )?;
        for (k, offset) in o.extra_sections_mm.iter().enumerate() {
            check(
                offset.is_finite(),
                &format!("observation.extra_sections_mm[{k}]"),
                "a finite axial offset in mm",
                offset.to_string(),
            )?;
        }
        for (path, value) in [
            ("observation.ap_scale_error", o.ap_scale_error),
            ("observation.lat_scale_error", o.lat_scale_error),
        ] {
            check(
                value.is_finite() && value.abs() < 0.5,
                path,
                "a relative calibration error with |ε| < 0.5 (the view scales distances by 1 + ε)",
                value.to_string(),
            )?;
        }
        check(
            b.profile.len() >= 2,
            "balloon.profile",
            "at least two (z, r) points",
            format!("{} points", b.profile.len()),
        )?;
        for (i, pair) in b.profile.iter().enumerate() {
            let [z, r] = *pair;
            check(
                z.is_finite() && positive(r),
                &format!("balloon.profile[{i}]"),
                "finite z and r > 0 (mm)",
                format!("({z}, {r})"),
            )?;
            if i > 0 {
                let z_prev = b.profile[i - 1][0];
                check(
                    z > z_prev,
                    &format!("balloon.profile[{i}]"),
                    "z strictly increasing along the meridian",
                    format!("z = {z} after {z_prev}"),
                )?;
            }
        }
        check(
            (0.0..1.0).contains(&b.compression_stiffness),
            "balloon.compression_stiffness",
            "a fraction in [0, 1)",
            b.compression_stiffness.to_string(),
        )?;
        check(
            b.n_around >= 8,
            "balloon.n_around",
            "at least 8 elements around",
            b.n_around.to_string(),
        )?;
        check(
            positive(b.element_length),
            "balloon.element_length",
            "a positive length in mm",
            b.element_length.to_string(),
        )?;
        let o = &b.ogden;
        check(
            !o.mu.is_empty() && o.mu.len() == o.alpha.len(),
            "balloon.ogden.alpha",
            "as many alpha_i as mu_i",
            format!("{} alpha for {} mu", o.alpha.len(), o.mu.len()),
        )?;
        check(
            o.d.len() <= o.mu.len() && !o.d.is_empty(),
            "balloon.ogden.d",
            "between 1 and len(mu) values D_i",
            format!("{} values", o.d.len()),
        )?;
        let inf = &self.inflation;
        check(
            positive(inf.v0_ml),
            "inflation.v0_ml",
            "a positive volume in ml",
            inf.v0_ml.to_string(),
        )?;
        check(
            inf.v_end_ml.is_finite() && inf.v_end_ml > inf.v0_ml,
            "inflation.v_end_ml",
            "a volume in ml above inflation.v0_ml",
            inf.v_end_ml.to_string(),
        )?;
        check(
            inf.increments >= 1,
            "inflation.increments",
            "at least 1",
            inf.increments.to_string(),
        )?;
        if let Some(site) = &self.site {
            site_checks::check_site_terms(site, file)?;
            let w = &site.wall;
            check(
                positive(w.e),
                "site.wall.E",
                "a positive modulus in MPa",
                w.e.to_string(),
            )?;
            check(
                w.nu > -1.0 && w.nu < 0.5,
                "site.wall.nu",
                "a Poisson ratio in (-1, 0.5)",
                w.nu.to_string(),
            )?;
            check(
                positive(w.density),
                "site.wall.density",
                "a positive density in t/mm^3 (1.1e-9 = 1100 kg/m^3)",
                w.density.to_string(),
            )?;
            choice(&w.law, "site.wall.law", &["hencky", "svk", "neo_hookean"])?;
            let t = &site.tube;
            check(
                positive(t.inner_diameter),
                "site.tube.inner_diameter",
                "a positive length in mm",
                t.inner_diameter.to_string(),
            )?;
            check(
                positive(t.thickness),
                "site.tube.thickness",
                "a positive length in mm",
                t.thickness.to_string(),
            )?;
            check(
                positive(t.length),
                "site.tube.length",
                "a positive length in mm",
                t.length.to_string(),
            )?;
            check(
                t.n_radial >= 1 && t.n_around >= 8 && t.n_along >= 1,
                "site.tube.n_around",
                "n_radial >= 1, n_around >= 8, n_along >= 1",
                format!("{} / {} / {}", t.n_radial, t.n_around, t.n_along),
            )?;
            let sources = [
                !site.mesh_file.is_empty(),
                !site.surface_file.is_empty(),
                site.rvot.is_some(),
            ];
            check(
                sources.iter().filter(|&&s| s).count() <= 1,
                "site",
                "at most one of site.mesh_file, site.surface_file and [site.rvot]",
                "more than one".into(),
            )?;
            check(
                positive(site.wall_thickness),
                "site.wall_thickness",
                "a positive length in mm",
                site.wall_thickness.to_string(),
            )?;
            check(
                site.wall_layers >= 1,
                "site.wall_layers",
                "at least 1 hex layer",
                site.wall_layers.to_string(),
            )?;
            if let Some(r) = &site.rvot {
                let lengths = [
                    ("outflow.distance", r.outflow.distance),
                    ("outflow.ap_diameter", r.outflow.ap_diameter),
                    ("outflow.lat_diameter", r.outflow.lat_diameter),
                    ("valve.ap_diameter", r.valve.ap_diameter),
                    ("valve.lat_diameter", r.valve.lat_diameter),
                    ("mpa.distance", r.mpa.distance),
                    ("mpa.ap_diameter", r.mpa.ap_diameter),
                    ("mpa.lat_diameter", r.mpa.lat_diameter),
                ];
                for (name, v) in lengths {
                    check(
                        positive(v),
                        &format!("site.rvot.{name}"),
                        "a positive length in mm",
                        v.to_string(),
                    )?;
                }
                check(
                    r.n_around >= 8 && r.n_around.is_multiple_of(4),
                    "site.rvot.n_around",
                    "a multiple of 4, at least 8",
                    r.n_around.to_string(),
                )?;
                check(r.n_along >= 2, "site.rvot.n_along", "at least 2", r.n_along.to_string())?;
                choice(
                    &r.balloon_level,
                    "site.rvot.balloon_level",
                    &["valve", "outflow", "mpa"],
                )?;
                check(
                    r.balloon_offset.is_finite(),
                    "site.rvot.balloon_offset",
                    "a finite shift in mm",
                    r.balloon_offset.to_string(),
                )?;
            }
        }
        check(
            self.inflation.cavity == Cavity::Balloon || self.site.is_some(),
            "inflation.cavity",
            "\"balloon\" unless a [site] is given",
            "\"lumen\" without a site".into(),
        )?;
        check(
            self.inflation.p_stop_mmhg >= 0.0 && self.inflation.seat_pressure_mmhg >= 0.0,
            "inflation.p_stop_mmhg",
            "a pressure >= 0 (0: none)",
            self.inflation.p_stop_mmhg.to_string(),
        )?;
        check(
            positive(inf.flow_ml_per_h),
            "inflation.flow_ml_per_h",
            "a positive flow in ml/h",
            inf.flow_ml_per_h.to_string(),
        )?;
        check(
            positive(b.density),
            "balloon.density",
            "a positive density in t/mm^3 (1.1e-9 = 1100 kg/m^3)",
            b.density.to_string(),
        )?;
        if let Some(c) = &self.contact {
            check(
                positive(c.rigid_cylinder_radius),
                "contact.rigid_cylinder_radius",
                "a positive radius in mm",
                c.rigid_cylinder_radius.to_string(),
            )?;
            check(
                positive(c.penalty),
                "contact.penalty",
                "a positive stiffness in N/mm",
                c.penalty.to_string(),
            )?;
        }
        if let Some(site) = &self.site {
            let c = &site.contact;
            check(
                positive(c.penalty),
                "site.contact.penalty",
                "a positive stiffness in N/mm",
                c.penalty.to_string(),
            )?;
            check(
                positive(c.search_radius),
                "site.contact.search_radius",
                "a positive distance in mm",
                c.search_radius.to_string(),
            )?;
            check(
                positive(c.penetration_tol),
                "site.contact.penetration_tol",
                "a positive distance in mm",
                c.penetration_tol.to_string(),
            )?;
            choice(
                &c.surface,
                "site.contact.surface",
                &["smooth", "hermite", "catmull_rom", "spline", "faceted"],
            )?;
            check(
                c.sticking.is_finite() && (0.0..=MAX_STICKING).contains(&c.sticking),
                "site.contact.sticking",
                "a factor on the membrane's μ0 H in [0, 10] (0: frictionless)",
                c.sticking.to_string(),
            )?;
        }
        let s = &self.solver;
        check(
            positive(s.newton_tol) && s.newton_tol < 1.0,
            "solver.newton_tol",
            "a relative tolerance in (0, 1)",
            s.newton_tol.to_string(),
        )?;
        check(
            positive(s.volume_tol) && s.volume_tol < 1.0,
            "solver.volume_tol",
            "a relative tolerance in (0, 1)",
            s.volume_tol.to_string(),
        )?;
        check(
            s.max_newton >= 1,
            "solver.max_newton",
            "at least 1",
            s.max_newton.to_string(),
        )?;
        check(
            positive(s.regularisation) && s.regularisation < 1.0,
            "solver.regularisation",
            "a relative shift in (0, 1)",
            s.regularisation.to_string(),
        )?;
        choice(&s.ordering, "solver.ordering", &["auto", "amd", "nested_dissection"])?;
        choice(&s.linear, "solver.linear", &["cholesky", "amg"])?;
        let e = &self.explicit;
        check(
            positive(e.time_scale) && e.time_scale <= 1.0,
            "explicit.time_scale",
            "a factor in (0, 1]: simulated / physical inflation time",
            e.time_scale.to_string(),
        )?;
        check(
            positive(e.fill_bulk_modulus),
            "explicit.fill_bulk_modulus",
            "a positive bulk modulus in MPa",
            e.fill_bulk_modulus.to_string(),
        )?;
        check(
            e.flow_ramp.is_finite() && (0.0..0.5).contains(&e.flow_ramp),
            "explicit.flow_ramp",
            "a fraction in [0, 0.5) of the inflation time",
            e.flow_ramp.to_string(),
        )?;
        check(
            e.damping.is_finite() && e.damping >= 0.0,
            "explicit.damping",
            "a coefficient >= 0 in 1/s",
            e.damping.to_string(),
        )?;
        check(
            (e.wall_damping.is_finite() && e.wall_damping >= 0.0) || e.wall_damping == -1.0,
            "explicit.wall_damping",
            "a coefficient >= 0 in 1/s, or -1 for explicit.damping's",
            e.wall_damping.to_string(),
        )?;
        check(
            e.mass_scale.is_finite() && e.mass_scale >= 1.0,
            "explicit.mass_scale",
            "a factor >= 1 on the density",
            e.mass_scale.to_string(),
        )?;
        check(
            e.target_dt.is_finite() && e.target_dt >= 0.0,
            "explicit.target_dt",
            "a time step >= 0 in s (0: no selective mass scaling)",
            e.target_dt.to_string(),
        )?;
        check(
            positive(e.courant) && e.courant <= 1.0,
            "explicit.courant",
            "a fraction in (0, 1] of the stable time step",
            e.courant.to_string(),
        )?;
        check(
            e.taut_pressure_mmhg.is_finite() && e.taut_pressure_mmhg >= 0.0,
            "explicit.taut_pressure_mmhg",
            "a pressure >= 0 in mmHg",
            e.taut_pressure_mmhg.to_string(),
        )?;
        check(
            e.max_steps >= 1,
            "explicit.max_steps",
            "at least 1",
            e.max_steps.to_string(),
        )?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_default_problem() {
        let p = Problem::from_toml("", "empty.toml", &[]).unwrap();
        assert_eq!(p, Problem::default());
    }

    #[test]
    fn unknown_field_is_named() {
        let err = Problem::from_toml("[balloon]\nthicknes = 0.1\n", "p.toml", &[]).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("p.toml") && msg.contains("thicknes"), "{msg}");
    }

    #[test]
    fn wrong_type_names_the_line() {
        let err = Problem::from_toml("[balloon]\nthickness = \"thin\"\n", "p.toml", &[]).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("line 2") || msg.contains("thickness"), "{msg}");
    }

    #[test]
    fn invalid_values_name_field_and_expectation() {
        let err = Problem::from_toml("[balloon]\nthickness = -1.0\n", "p.toml", &[]).unwrap_err();
        assert!(err.to_string().contains("balloon.thickness"), "{err}");
        let text = "[balloon]\nprofile = [[0.0, 2.0], [-1.0, 3.0]]\n";
        let err = Problem::from_toml(text, "p.toml", &[]).unwrap_err();
        assert!(err.to_string().contains("balloon.profile[1]"), "{err}");
        let err = Problem::from_toml("[inflation]\nv_end_ml = 10.0\n", "p.toml", &[]).unwrap_err();
        assert!(err.to_string().contains("inflation.v_end_ml"), "{err}");
        for (text, field) in [
            ("[balloon]\ndensity = 0.0\n", "balloon.density"),
            ("[inflation]\nflow_ml_per_h = -60.0\n", "inflation.flow_ml_per_h"),
            ("[explicit]\nfill_bulk_modulus = 0.0\n", "explicit.fill_bulk_modulus"),
            ("[explicit]\ntime_scale = 2.0\n", "explicit.time_scale"),
            ("[explicit]\ncourant = 1.5\n", "explicit.courant"),
            ("[explicit]\nmass_scale = 0.5\n", "explicit.mass_scale"),
            ("[explicit]\nwall_damping = -2.0\n", "explicit.wall_damping"),
            ("[site.wall]\ndensity = -1e-9\n", "site.wall.density"),
            ("[solver]\nordering = \"metis\"\n", "solver.ordering"),
            ("[solver]\nlinear = \"lu\"\n", "solver.linear"),
        ] {
            let err = Problem::from_toml(text, "p.toml", &[]).unwrap_err();
            assert!(err.to_string().contains(field), "{err}");
        }
    }

    #[test]
    fn overrides_apply_and_round_trip() {
        let sets = vec![
            "balloon.thickness=0.07".to_string(),
            "balloon.ogden.mu[1]=400".to_string(),
        ];
        let p = Problem::from_toml("", "p.toml", &sets).unwrap();
        assert_eq!(p.balloon.thickness, 0.07);
        assert_eq!(p.balloon.ogden.mu[1], 400.0);
        let again: Problem = p.to_tree().try_into().unwrap();
        assert_eq!(again, p);
        let err = Problem::from_toml("", "p.toml", &["site.wall.Q=1".to_string()]).unwrap_err();
        assert!(err.to_string().contains("valid paths") && err.to_string().contains("balloon.thickness"));
    }

    #[test]
    fn params_list_fixed_paths_with_units() {
        let entries = Problem::default().params();
        let thickness = entries.iter().find(|e| e.path == "balloon.thickness").unwrap();
        assert_eq!(thickness.unit, "mm");
        assert!(entries.iter().any(|e| e.path == "inflation.v0_ml" && e.unit == "ml"));
        assert!(entries
            .iter()
            .any(|e| e.path == "balloon.ogden.mu[2]" && e.unit == "MPa"));
        for (path, unit) in [
            ("balloon.density", "t/mm^3"),
            ("inflation.flow_ml_per_h", "ml/h"),
            ("explicit.fill_bulk_modulus", "MPa"),
            ("explicit.damping", "1/s"),
            ("explicit.wall_damping", "1/s"),
            ("explicit.time_scale", "-"),
        ] {
            assert!(entries.iter().any(|e| e.path == path && e.unit == unit), "{path}");
        }
        // A site's paths are listed once the problem has a site.
        let tube = Problem::from_toml("[site.tube]\n", "t.toml", &[]).unwrap();
        assert!(tube
            .params()
            .iter()
            .any(|e| e.path == "site.wall.density" && e.unit == "t/mm^3"));
    }
}
