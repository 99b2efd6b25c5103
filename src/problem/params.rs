//! Parameter paths: every leaf of a problem has a dotted path (`balloon.thickness`,
//! `balloon.ogden.mu[0]`) with a unit, so that the command line (`--set`), identification
//! and diagnosis address physics by name.
//!
//! Paths are read off the problem's full serialised tree (defaults included), so the list
//! is always the set of fields the schema has; an unknown path is an error that lists the
//! valid ones.

use super::ProblemError;

/// One addressable parameter: its path, unit and current value as text.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamEntry {
    pub path: String,
    pub unit: &'static str,
    pub value: String,
}

/// Unit of a parameter path (by its pattern with indices removed).
pub fn unit_of(path: &str) -> &'static str {
    let bare: String = strip_indices(path);
    match bare.as_str() {
        "balloon.thickness" | "balloon.element_length" | "balloon.profile" | "balloon.start_radius" => "mm",
        "balloon.ogden.mu" => "MPa",
        "balloon.ogden.d" => "1/MPa",
        "site.wall.E" => "MPa",
        "site.support.k" => "MPa/mm",
        "site.wall.stiffening" | "site.band.factor" | "site.prestretch" => "1",
        "site.band.z_mm" | "site.band.width_mm" => "mm",
        "site.tube.inner_diameter" | "site.tube.thickness" | "site.tube.length" | "site.wall_thickness" => "mm",
        p if p.starts_with("site.rvot.") && (p.ends_with("_diameter") || p.ends_with(".distance")) => "mm",
        p if p.starts_with("site.rvot.") && p.ends_with("_deg") => "deg",
        "site.rvot.balloon_offset" => "mm",
        "site.rvot.balloon_level" => "choice",
        "site.mesh_file" | "site.surface_file" => "file",
        "inflation.p_stop_mmhg" | "inflation.seat_pressure_mmhg" => "mmHg",
        "balloon.thickness_gradient" | "balloon.cone_thickening" => "1",
        "observation.pressure_offset_mmhg" => "mmHg",
        "observation.line_compliance_ml_per_mmhg" => "ml/mmHg",
        "observation.ap_scale_error" | "observation.lat_scale_error" => "1",
        "observation.section_offset_mm" | "observation.extra_sections_mm" => "mm",
        "contact.rigid_cylinder_radius" => "mm",
        "contact.penalty" => "N/mm",
        "site.contact.penalty" => "N/mm",
        "site.contact.search_radius" | "site.contact.penetration_tol" => "mm",
        "site.contact.sticking" => "1",
        "inflation.cavity" => "choice",
        "inflation.v0_ml" | "inflation.v_end_ml" => "ml",
        "inflation.flow_ml_per_h" => "ml/h",
        "balloon.density" | "site.wall.density" => "t/mm^3",
        "explicit.fill_bulk_modulus" => "MPa",
        "explicit.damping" | "explicit.wall_damping" => "1/s",
        "explicit.target_dt" => "s",
        "explicit.taut_pressure_mmhg" => "mmHg",
        "site.wall.law"
        | "site.contact.surface"
        | "solver.ordering"
        | "solver.linear"
        | "balloon.ends"
        | "title"
        | "balloon.relaxed" => "choice",
        _ => "-",
    }
}

fn strip_indices(path: &str) -> String {
    let mut out = String::with_capacity(path.len());
    let mut depth = 0;
    for ch in path.chars() {
        match ch {
            '[' => depth += 1,
            ']' => depth -= 1,
            _ if depth == 0 => out.push(ch),
            _ => {}
        }
    }
    out
}

/// All leaves of a TOML tree as (path, value) pairs, in file order.
pub fn leaves(tree: &toml::Value) -> Vec<(String, toml::Value)> {
    let mut out = Vec::new();
    collect_leaves(tree, String::new(), &mut out);
    out
}

fn collect_leaves(value: &toml::Value, prefix: String, out: &mut Vec<(String, toml::Value)>) {
    match value {
        toml::Value::Table(table) => {
            for (key, child) in table {
                let path = if prefix.is_empty() {
                    key.clone()
                } else {
                    format!("{prefix}.{key}")
                };
                collect_leaves(child, path, out);
            }
        }
        // An empty list is a leaf of its own, so that it is listed and can be set whole.
        toml::Value::Array(items) if items.is_empty() => out.push((prefix, value.clone())),
        toml::Value::Array(items) => {
            for (i, child) in items.iter().enumerate() {
                collect_leaves(child, format!("{prefix}[{i}]"), out);
            }
        }
        leaf => out.push((prefix, leaf.clone())),
    }
}

/// The parameter table of a tree, with units.
pub fn param_entries(tree: &toml::Value) -> Vec<ParamEntry> {
    leaves(tree)
        .into_iter()
        .map(|(path, value)| ParamEntry {
            unit: unit_of(&path),
            value: display_value(&value),
            path,
        })
        .collect()
}

fn display_value(value: &toml::Value) -> String {
    match value {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// One step of a path: a table key or an array index.
enum Step<'a> {
    Key(&'a str),
    Index(usize),
}

fn parse_path(path: &str) -> Option<Vec<Step<'_>>> {
    let mut steps = Vec::new();
    for part in path.split('.') {
        let (key, mut rest) = match part.find('[') {
            Some(i) => (&part[..i], &part[i..]),
            None => (part, ""),
        };
        if key.is_empty() {
            return None;
        }
        steps.push(Step::Key(key));
        while !rest.is_empty() {
            let close = rest.find(']')?;
            if !rest.starts_with('[') {
                return None;
            }
            steps.push(Step::Index(rest[1..close].parse().ok()?));
            rest = &rest[close + 1..];
        }
    }
    Some(steps)
}

fn node_mut<'a>(tree: &'a mut toml::Value, path: &str) -> Option<&'a mut toml::Value> {
    let mut node = tree;
    for step in parse_path(path)? {
        node = match step {
            Step::Key(key) => node.as_table_mut()?.get_mut(key)?,
            Step::Index(i) => node.as_array_mut()?.get_mut(i)?,
        };
    }
    Some(node)
}

/// A list of numbers written as `[a, b, …]` (TOML), each as a float.
fn number_list(text: &str) -> Option<Vec<toml::Value>> {
    let parsed: toml::Table = format!("v = {text}").parse().ok()?;
    let items = parsed.get("v")?.as_array()?;
    let numbers = items.iter().map(|v| match v {
        toml::Value::Float(x) if x.is_finite() => Some(toml::Value::Float(*x)),
        toml::Value::Integer(i) => Some(toml::Value::Float(*i as f64)),
        _ => None,
    });
    numbers.collect()
}

/// Set the leaf at `path` from text, keeping its type (a float leaf accepts integers).
/// A path to a list of numbers (`observation.extra_sections_mm`) takes a whole list,
/// `[a, b, …]`, so that an empty one can be filled.
pub fn set_param(tree: &mut toml::Value, path: &str, text: &str) -> Result<(), ProblemError> {
    let valid = || leaves(tree).into_iter().map(|(p, _)| p).collect::<Vec<_>>().join(", ");
    let valid_list = valid();
    let node = node_mut(tree, path);
    let is_list = |items: &[toml::Value]| items.iter().all(|v| v.is_float() || v.is_integer());
    if let Some(toml::Value::Array(items)) = node {
        if !is_list(items) {
            return Err(ProblemError::UnknownPath {
                path: path.to_string(),
                valid: valid_list,
            });
        }
        *items = number_list(text).ok_or_else(|| ProblemError::BadValue {
            path: path.to_string(),
            value: text.to_string(),
            expected: "a list of finite numbers, [a, b, …]".into(),
        })?;
        return Ok(());
    }
    let Some(leaf) = node.filter(|n| !n.is_table()) else {
        return Err(ProblemError::UnknownPath {
            path: path.to_string(),
            valid: valid_list,
        });
    };
    let bad = |expected: &str| ProblemError::BadValue {
        path: path.to_string(),
        value: text.to_string(),
        expected: expected.to_string(),
    };
    let new = match leaf {
        toml::Value::Float(_) => match text.trim().parse::<f64>() {
            Ok(v) if v.is_finite() => toml::Value::Float(v),
            _ => return Err(bad("a finite number")),
        },
        toml::Value::Integer(_) => toml::Value::Integer(text.trim().parse::<i64>().map_err(|_| bad("an integer"))?),
        toml::Value::Boolean(_) => toml::Value::Boolean(text.trim().parse::<bool>().map_err(|_| bad("true or false"))?),
        _ => toml::Value::String(text.to_string()),
    };
    *leaf = new;
    Ok(())
}

/// Split a `PATH=VALUE` override.
pub fn split_assignment(text: &str) -> Result<(&str, &str), ProblemError> {
    match text.split_once('=') {
        Some((path, value)) if !path.trim().is_empty() => Ok((path.trim(), value.trim())),
        _ => Err(ProblemError::BadAssignment { text: text.to_string() }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tree() -> toml::Value {
        toml::from_str("a = 1.5\n[b]\nc = [2.0, 3.0]\nn = 4\nflag = true\n").unwrap()
    }

    #[test]
    fn leaves_have_indexed_paths() {
        let paths: Vec<String> = leaves(&tree()).into_iter().map(|(p, _)| p).collect();
        assert_eq!(paths, ["a", "b.c[0]", "b.c[1]", "b.n", "b.flag"]);
    }

    #[test]
    fn set_keeps_type_and_rejects_unknown_paths() {
        let mut t = tree();
        set_param(&mut t, "b.c[1]", "7").unwrap();
        assert_eq!(t["b"]["c"][1].as_float(), Some(7.0));
        set_param(&mut t, "b.n", "9").unwrap();
        assert_eq!(t["b"]["n"].as_integer(), Some(9));
        let err = set_param(&mut t, "b.nope", "1").unwrap_err().to_string();
        assert!(err.contains("b.nope") && err.contains("b.c[0]"), "{err}");
        let err = set_param(&mut t, "b.n", "x").unwrap_err().to_string();
        assert!(err.contains("integer"), "{err}");
        let err = set_param(&mut t, "a", "NaN").unwrap_err().to_string();
        assert!(err.contains("finite"), "{err}");
        assert!(set_param(&mut t, "b.c[5]", "1").is_err());
        assert!(set_param(&mut t, "b", "1").is_err(), "a table is not a leaf");
    }

    /// A list of numbers is set whole (`[a, b]`, integers as floats), an empty one too,
    /// and listed as a leaf while empty; a list of anything else is refused.
    #[test]
    fn a_list_of_numbers_is_set_whole() {
        let mut t: toml::Value = toml::from_str("[o]\nempty = []\nc = [2.0]\n").unwrap();
        let paths: Vec<String> = leaves(&t).into_iter().map(|(p, _)| p).collect();
        assert_eq!(paths, ["o.empty", "o.c[0]"]);
        set_param(&mut t, "o.empty", "[29, -10.5]").unwrap();
        assert_eq!(
            t["o"]["empty"].as_array().unwrap(),
            &[toml::Value::Float(29.0), toml::Value::Float(-10.5)]
        );
        set_param(&mut t, "o.c", "[]").unwrap();
        assert!(t["o"]["c"].as_array().unwrap().is_empty());
        for bad in ["29", "[a]", "[1, \"x\"]", "[nan]"] {
            let err = set_param(&mut t, "o.empty", bad).unwrap_err().to_string();
            assert!(
                err.contains("o.empty") && err.contains("list of finite numbers"),
                "{bad}: {err}"
            );
        }
    }

    #[test]
    fn units_ignore_indices() {
        assert_eq!(unit_of("balloon.ogden.mu[2]"), "MPa");
        assert_eq!(unit_of("balloon.thickness"), "mm");
        assert_eq!(unit_of("inflation.v0_ml"), "ml");
        assert_eq!(unit_of("balloon.density"), "t/mm^3");
        assert_eq!(unit_of("explicit.fill_bulk_modulus"), "MPa");
        assert_eq!(unit_of("site.rvot.valve.ap_diameter"), "mm");
        assert_eq!(unit_of("site.rvot.mpa.distance"), "mm");
        assert_eq!(unit_of("site.rvot.mpa_bend_deg"), "deg");
        assert_eq!(unit_of("site.wall_thickness"), "mm");
    }
}
