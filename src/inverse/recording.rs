//! Recordings: what the cardiologist's equipment wrote, as CSV with header
//! `time_s,volume_ml,pressure_mmHg,diameter_mm` (`diameter_mm` may be empty; extra
//! columns such as `diameter_ap_mm` are allowed and kept when known).
//!
//! The two fluoroscopic views, `diameter_ap_mm` and `diameter_lat_mm`, come in pairs: a
//! sample with one and not the other is refused (its mean would be that one view, and
//! the fit view by view takes both at every diameter sample). Where both views are given
//! and the mean is empty, the mean is their average, d = (d_AP + d_LAT)/2, the model's
//! own definition, so that a fit on the mean (identification) sees the sample too.
//!
//! Further sections (`observation.extra_sections_mm` of the problem) are the columns
//! `diameter_2_mm`, `diameter_3_mm`, … in the problem's order, each a mean of the two
//! views like `diameter_mm`, each empty where it was not read; they must be numbered
//! without gaps.
//!
//! Validation names the file, the line and what was expected: missing columns, values
//! that are not numbers, NaN, volumes that do not increase (the pump only pushes),
//! pressures and diameters outside physical ranges. Inside, volumes are ml and
//! pressures mmHg as recorded; conversion happens where model and recording meet.

use std::path::Path;

/// One recorded sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    pub time_s: f64,
    pub volume_ml: f64,
    pub pressure_mmhg: f64,
    pub diameter_mm: Option<f64>,
    pub diameter_ap_mm: Option<f64>,
    pub diameter_lat_mm: Option<f64>,
    /// The further sections' mean diameters (`diameter_2_mm`, …), one entry per column.
    pub extra_diameters_mm: Vec<Option<f64>>,
}

/// The recording's column stem of further section `k` (0-based): `diameter_{k + 2}`,
/// the main section being the first.
pub fn extra_section_column(k: usize) -> String {
    format!("diameter_{}", k + 2)
}

/// Further-section columns of a header: how many, numbered from 2 without gaps.
fn extra_section_columns(headers: &csv::StringRecord, file: &str) -> Result<Vec<usize>, RecordingError> {
    let numbered = |h: &str| -> Option<usize> { h.strip_prefix("diameter_")?.strip_suffix("_mm")?.parse().ok() };
    let mut found: Vec<(usize, usize)> = headers
        .iter()
        .enumerate()
        .filter_map(|(col, h)| numbered(h).map(|k| (k, col)))
        .collect();
    found.sort();
    for (i, &(k, _)) in found.iter().enumerate() {
        if k != i + 2 {
            return Err(RecordingError::MissingColumn {
                file: file.into(),
                column: format!(
                    "{}_mm (further sections are numbered from 2 without gaps; found diameter_{k}_mm)",
                    extra_section_column(i)
                ),
            });
        }
    }
    Ok(found.into_iter().map(|(_, col)| col).collect())
}

/// A validated recording, samples in increasing volume.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    pub source: String,
    pub samples: Vec<Sample>,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum RecordingError {
    #[error("{file}: cannot read: {message}")]
    Io { file: String, message: String },
    #[error("{file}: missing column `{column}` in the header (expected time_s,volume_ml,pressure_mmHg,diameter_mm)")]
    MissingColumn { file: String, column: String },
    #[error("{file}, line {line}: column `{column}`: {message}")]
    BadValue {
        file: String,
        line: usize,
        column: String,
        message: String,
    },
    #[error("{file}, line {line}: volume {volume} ml does not increase (previous {previous} ml); a recording must be monotone in volume")]
    NotIncreasing {
        file: String,
        line: usize,
        volume: f64,
        previous: f64,
    },
    #[error("{file}: no samples")]
    Empty { file: String },
    #[error("{file}: records {recorded} further section(s) (columns diameter_2_mm, …) but the problem places {placed} (observation.extra_sections_mm); expected one offset per column, in the columns' order")]
    Sections {
        file: String,
        recorded: usize,
        placed: usize,
    },
}

/// Physical ranges: a sizing balloon holds 0–500 ml, bursts near 380 mmHg and
/// measures 0–100 mm; values beyond these are unit mistakes, not data.
const VOLUME_RANGE_ML: (f64, f64) = (0.0, 500.0);
const PRESSURE_RANGE_MMHG: (f64, f64) = (-50.0, 1000.0);
const DIAMETER_RANGE_MM: (f64, f64) = (0.0, 100.0);

impl Recording {
    /// Read and validate a recording file.
    pub fn load(path: &Path) -> Result<Recording, RecordingError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| RecordingError::Io {
            file: file.clone(),
            message: e.to_string(),
        })?;
        Recording::parse(&text, &file)
    }

    /// Parse recording text; `file` names it in errors.
    pub fn parse(text: &str, file: &str) -> Result<Recording, RecordingError> {
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let headers = reader
            .headers()
            .map_err(|e| RecordingError::Io {
                file: file.into(),
                message: e.to_string(),
            })?
            .clone();
        let column = |name: &str| headers.iter().position(|h| h == name);
        let required = |name: &str| {
            column(name).ok_or_else(|| RecordingError::MissingColumn {
                file: file.into(),
                column: name.into(),
            })
        };
        let (t_col, v_col, p_col, d_col) = (
            required("time_s")?,
            required("volume_ml")?,
            required("pressure_mmHg")?,
            required("diameter_mm")?,
        );
        let (ap_col, lat_col) = (column("diameter_ap_mm"), column("diameter_lat_mm"));
        let extra_cols = extra_section_columns(&headers, file)?;
        let mut samples: Vec<Sample> = Vec::new();
        for (k, record) in reader.records().enumerate() {
            let line = k + 2;
            let record = record.map_err(|e| RecordingError::BadValue {
                file: file.into(),
                line,
                column: "-".into(),
                message: e.to_string(),
            })?;
            let value =
                |col: usize, name: &str, range: (f64, f64), optional: bool| -> Result<Option<f64>, RecordingError> {
                    let text = record.get(col).unwrap_or("");
                    let bad = |message: String| RecordingError::BadValue {
                        file: file.into(),
                        line,
                        column: name.into(),
                        message,
                    };
                    if text.is_empty() {
                        return if optional {
                            Ok(None)
                        } else {
                            Err(bad("empty; a number is expected".into()))
                        };
                    }
                    let v: f64 = text.parse().map_err(|_| bad(format!("`{text}` is not a number")))?;
                    if !v.is_finite() {
                        return Err(bad(format!("{v} is not a finite number")));
                    }
                    if v < range.0 || v > range.1 {
                        return Err(bad(format!(
                            "{v} is outside [{}, {}] (check the units)",
                            range.0, range.1
                        )));
                    }
                    Ok(Some(v))
                };
            let volume_ml = value(v_col, "volume_ml", VOLUME_RANGE_ML, false)?.unwrap_or_default();
            let mut sample = Sample {
                time_s: value(t_col, "time_s", (0.0, f64::MAX), false)?.unwrap_or_default(),
                volume_ml,
                pressure_mmhg: value(p_col, "pressure_mmHg", PRESSURE_RANGE_MMHG, false)?.unwrap_or_default(),
                diameter_mm: value(d_col, "diameter_mm", DIAMETER_RANGE_MM, true)?,
                diameter_ap_mm: ap_col
                    .map(|c| value(c, "diameter_ap_mm", DIAMETER_RANGE_MM, true))
                    .transpose()?
                    .flatten(),
                diameter_lat_mm: lat_col
                    .map(|c| value(c, "diameter_lat_mm", DIAMETER_RANGE_MM, true))
                    .transpose()?
                    .flatten(),
                extra_diameters_mm: (extra_cols.iter().enumerate())
                    .map(|(k, &c)| value(c, &format!("{}_mm", extra_section_column(k)), DIAMETER_RANGE_MM, true))
                    .collect::<Result<_, _>>()?,
            };
            match (sample.diameter_ap_mm, sample.diameter_lat_mm) {
                (Some(ap), Some(lat)) => {
                    sample.diameter_mm.get_or_insert(0.5 * (ap + lat));
                }
                (Some(_), None) | (None, Some(_)) => {
                    let (given, missing) = if sample.diameter_ap_mm.is_some() {
                        ("diameter_ap_mm", "diameter_lat_mm")
                    } else {
                        ("diameter_lat_mm", "diameter_ap_mm")
                    };
                    return Err(RecordingError::BadValue {
                        file: file.into(),
                        line,
                        column: missing.into(),
                        message: format!("empty while `{given}` is given; give both views or neither"),
                    });
                }
                (None, None) => {}
            }
            if let Some(previous) = samples.last() {
                if sample.volume_ml <= previous.volume_ml {
                    return Err(RecordingError::NotIncreasing {
                        file: file.into(),
                        line,
                        volume: sample.volume_ml,
                        previous: previous.volume_ml,
                    });
                }
            }
            samples.push(sample);
        }
        if samples.is_empty() {
            return Err(RecordingError::Empty { file: file.into() });
        }
        Ok(Recording {
            source: file.into(),
            samples,
        })
    }

    /// Whether every sample with any diameter has both views (AP and LAT), and one does.
    /// A parsed recording has its views in pairs; one made in code may not, and then
    /// its views are not used.
    pub fn has_views(&self) -> bool {
        let mut with_d = self
            .samples
            .iter()
            .filter(|s| s.diameter_mm.is_some() || s.diameter_ap_mm.is_some() || s.diameter_lat_mm.is_some())
            .peekable();
        with_d.peek().is_some() && with_d.all(|s| s.diameter_ap_mm.is_some() && s.diameter_lat_mm.is_some())
    }

    /// How many further sections the samples carry (columns `diameter_2_mm`, …).
    pub fn extra_sections(&self) -> usize {
        self.samples
            .iter()
            .map(|s| s.extra_diameters_mm.len())
            .max()
            .unwrap_or(0)
    }

    /// Refuse a recording with more further sections than the problem `placed`, whose
    /// columns could not be read off the model; fewer is fine (those are not fitted).
    pub fn check_sections(&self, placed: usize) -> Result<(), RecordingError> {
        let recorded = self.extra_sections();
        if recorded > placed {
            return Err(RecordingError::Sections {
                file: self.source.clone(),
                recorded,
                placed,
            });
        }
        Ok(())
    }

    /// Write in the contract's format (used to make synthetic recordings), with the
    /// views' columns when any sample has them, then the further sections'.
    pub fn to_csv(&self) -> String {
        let views = self
            .samples
            .iter()
            .any(|s| s.diameter_ap_mm.is_some() || s.diameter_lat_mm.is_some());
        let extra = self.extra_sections();
        let mut out = String::from("time_s,volume_ml,pressure_mmHg,diameter_mm");
        if views {
            out.push_str(",diameter_ap_mm,diameter_lat_mm");
        }
        for k in 0..extra {
            out.push_str(&format!(",{}_mm", extra_section_column(k)));
        }
        out.push('\n');
        let cell = |d: Option<f64>| d.map_or(String::new(), |d| format!("{d:.6}"));
        for s in &self.samples {
            out.push_str(&format!(
                "{:.6},{:.6},{:.6},{}",
                s.time_s,
                s.volume_ml,
                s.pressure_mmhg,
                cell(s.diameter_mm)
            ));
            if views {
                out.push_str(&format!(",{},{}", cell(s.diameter_ap_mm), cell(s.diameter_lat_mm)));
            }
            for k in 0..extra {
                out.push_str(&format!(",{}", cell(s.extra_diameters_mm.get(k).copied().flatten())));
            }
            out.push('\n');
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = "time_s,volume_ml,pressure_mmHg,diameter_mm\n0,69.75,0,40.0\n10,70.5,12.5,\n20,71.0,30.0,40.6\n";

    #[test]
    fn parses_and_round_trips() {
        let rec = Recording::parse(GOOD, "r.csv").unwrap();
        assert_eq!(rec.samples.len(), 3);
        assert_eq!(rec.samples[1].diameter_mm, None);
        assert_eq!(
            Recording::parse(&rec.to_csv(), "again.csv").unwrap().samples,
            rec.samples
        );
        assert!(!rec.has_views());
        let views = "time_s,volume_ml,pressure_mmHg,diameter_mm,diameter_ap_mm,diameter_lat_mm\n\
                     0,69.75,0,40.0,40.5,39.5\n10,70.5,12.5,,,\n20,71.0,30.0,40.6,41.0,40.2\n";
        let rec = Recording::parse(views, "v.csv").unwrap();
        assert!(rec.has_views());
        assert_eq!(rec.samples[2].diameter_lat_mm, Some(40.2));
        assert_eq!(
            Recording::parse(&rec.to_csv(), "again.csv").unwrap().samples,
            rec.samples
        );
        // One sample with the AP view but no LAT view: refused, naming the line and the
        // missing column.
        let partial = views.replace("41.0,40.2", "41.0,");
        let err = Recording::parse(&partial, "p.csv").unwrap_err().to_string();
        assert!(
            err.contains("line 4") && err.contains("diameter_lat_mm") && err.contains("both views"),
            "{err}"
        );
        // Both views without the mean: the mean is their average, and the views are used.
        let no_mean = views.replace("40.6,41.0,40.2", ",41.0,40.2");
        let rec = Recording::parse(&no_mean, "m.csv").unwrap();
        assert!(rec.has_views());
        assert_eq!(rec.samples[2].diameter_mm, Some(0.5 * (41.0 + 40.2)));
        // Made in code: a sample with a diameter and no views leaves the views unused.
        let mut mixed = rec.clone();
        mixed.samples[0].diameter_ap_mm = None;
        mixed.samples[0].diameter_lat_mm = None;
        assert!(!mixed.has_views());
    }

    /// Further sections: read in their numbers' order whatever the columns' order, kept
    /// empty where not read, written back the same; a gap in the numbering and more
    /// sections than the problem places are refused with what was expected.
    #[test]
    fn further_sections_round_trip_and_are_checked_against_the_problem() {
        let text = "time_s,volume_ml,pressure_mmHg,diameter_3_mm,diameter_mm,diameter_2_mm\n\
                    0,69.75,0,25.0,40.0,22.0\n10,70.5,12.5,,40.2,27.1\n";
        let rec = Recording::parse(text, "s.csv").unwrap();
        assert_eq!(rec.extra_sections(), 2);
        assert_eq!(rec.samples[0].extra_diameters_mm, [Some(22.0), Some(25.0)]);
        assert_eq!(rec.samples[1].extra_diameters_mm, [Some(27.1), None]);
        let again = Recording::parse(&rec.to_csv(), "again.csv").unwrap();
        assert_eq!(again.samples, rec.samples);
        assert!(rec.check_sections(2).is_ok() && rec.check_sections(3).is_ok());
        let err = rec.check_sections(1).unwrap_err().to_string();
        assert!(
            err.contains("s.csv") && err.contains("records 2") && err.contains("extra_sections_mm"),
            "{err}"
        );
        let gap = text.replace("diameter_2_mm", "diameter_4_mm");
        let err = Recording::parse(&gap, "g.csv").unwrap_err().to_string();
        assert!(
            err.contains("diameter_2_mm") && err.contains("diameter_3_mm") && err.contains("without gaps"),
            "{err}"
        );
        let bad = text.replace("27.1", "-3");
        let err = Recording::parse(&bad, "b.csv").unwrap_err().to_string();
        assert!(err.contains("line 3") && err.contains("diameter_2_mm"), "{err}");
    }

    #[test]
    fn errors_name_file_line_and_column() {
        let err = Recording::parse("time_s,volume_ml,diameter_mm\n0,1,2\n", "r.csv").unwrap_err();
        assert!(err.to_string().contains("pressure_mmHg") && err.to_string().contains("r.csv"));
        let nan = GOOD.replace("12.5", "NaN");
        let err = Recording::parse(&nan, "r.csv").unwrap_err().to_string();
        assert!(err.contains("line 3") && err.contains("pressure_mmHg"), "{err}");
        let back = GOOD.replace("71.0", "70.0");
        let err = Recording::parse(&back, "r.csv").unwrap_err();
        assert!(matches!(err, RecordingError::NotIncreasing { line: 4, .. }), "{err}");
        let units = GOOD.replace("69.75", "69750");
        assert!(Recording::parse(&units, "r.csv")
            .unwrap_err()
            .to_string()
            .contains("units"));
        let text = GOOD.replace("30.0", "thirty");
        assert!(Recording::parse(&text, "r.csv")
            .unwrap_err()
            .to_string()
            .contains("not a number"));
        assert!(matches!(
            Recording::parse("time_s,volume_ml,pressure_mmHg,diameter_mm\n", "r.csv"),
            Err(RecordingError::Empty { .. })
        ));
    }
}
