//! Unit conversions at the edges of the program.
//!
//! Inside, everything is mm, MPa (= N/mm²), mm³ and s. Files and the command line speak
//! ml and mmHg: 1 ml = 1000 mm³, 1 mmHg = 133.322 387 415 Pa = 1.333 223 874 15e-4 MPa
//! (the conventional mmHg, 13.5951 g/cm³ × 9.80665 m/s² × 1 mm).

/// Pressure of one conventional millimetre of mercury, in MPa.
pub const MPA_PER_MMHG: f64 = 1.333_223_874_15e-4;
/// Cubic millimetres in one millilitre.
pub const MM3_PER_ML: f64 = 1000.0;

/// Millilitres to cubic millimetres.
pub fn ml_to_mm3(v_ml: f64) -> f64 {
    v_ml * MM3_PER_ML
}

/// Cubic millimetres to millilitres.
pub fn mm3_to_ml(v_mm3: f64) -> f64 {
    v_mm3 / MM3_PER_ML
}

/// mmHg to MPa.
pub fn mmhg_to_mpa(p_mmhg: f64) -> f64 {
    p_mmhg * MPA_PER_MMHG
}

/// MPa to mmHg.
pub fn mpa_to_mmhg(p_mpa: f64) -> f64 {
    p_mpa / MPA_PER_MMHG
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_are_identities() {
        // Two multiplications by reciprocal constants: a few ulp at most.
        for v in [0.0, 1e-3, 69.75, 83.55, 1e4] {
            assert!((mm3_to_ml(ml_to_mm3(v)) - v).abs() <= 4.0 * f64::EPSILON * v.abs());
            assert!((mpa_to_mmhg(mmhg_to_mpa(v)) - v).abs() <= 4.0 * f64::EPSILON * v.abs());
        }
    }

    #[test]
    fn burst_pressure_of_the_study() {
        // 0.5 atm = 50.6625 kPa = 380.0 mmHg (the study rounds to 380).
        let atm_half_mpa = 0.5 * 0.101_325;
        assert!((mpa_to_mmhg(atm_half_mpa) - 380.0).abs() < 0.01);
    }
}
