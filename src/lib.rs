//! `sizing`: finite-element simulation of a compliant sizing balloon inflated in the
//! right ventricular outflow tract, and the inverse problem of the implantation site.
//!
//! Data flow (one direction, see `DESIGN.md`):
//! `problem` (plain serde data) → `model::Model` (mesh, elements, law, supports, built
//! once) → `solve` (implicit, volume-controlled Newton; or explicit dynamics) →
//! `solve::Curve` → `report`.
//!
//! Module map:
//! - `units`: ml ↔ mm³, mmHg ↔ MPa; the only place they are converted.
//! - `problem`: schema, loading with `--set` overrides, validation, parameter paths.
//! - `mesh`: balloon surface from an axisymmetric profile, verification surfaces, checks.
//! - `material`: energy densities over num-dual scalars (Ogden in the Abaqus form, plane
//!   stress, tension-field relaxation).
//! - `element`: membrane quad kinematics into caller-owned buffers.
//! - `constraint`: enclosed volume with gradient and Hessian.
//! - `assembly`: sparsity pattern once, parallel element loops per iteration.
//! - `solve`: implicit Newton on the bordered KKT system with faer's sparse Cholesky;
//!   `solve::explicit`, central differences with lumped mass and a compressible fill fed
//!   by the pump, for comparison.
//! - `observe`: pressure, volume and section diameters.
//! - `inverse`: recordings, sensitivities, identification, the measurement chain.
//! - `diagnose`: baseline fit, mismatch localisation, candidate physics, model selection.
//! - `report`: CSV/JSON writers and VTK for ParaView.
//! - `site`: site physics by path: perivascular support, stiff band, pre-stretch (strain
//!   stiffening lives with the wall laws, `material::wall::site_terms`).

// Element and material kernels index several small arrays with one loop variable;
// iterator chains would hide the tensor index notation of the module docs.
#![allow(clippy::needless_range_loop)]

pub mod assembly;
pub mod closed_form;
pub mod constraint;
pub mod contact;
pub mod diagnose;
pub mod element;
pub mod inverse;
pub mod material;
pub mod mesh;
pub mod model;
pub mod observe;
pub mod problem;
pub mod report;
pub mod site;
pub mod solve;
pub mod units;
pub mod vec3;

pub use model::Model;
pub use problem::Problem;
pub use solve::{solve_explicit, solve_implicit, Curve, CurvePoint, ExplicitSettings, ImplicitSettings};
