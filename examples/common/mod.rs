//! The summary row of the identification examples: medians over seeds, coverage counts.

use sizing::inverse::identify::Identification;
use sizing::report::stats::median;

/// One table row: fits of one method at one true modulus (E first among the parameters,
/// V0 second when freed).
#[derive(Default)]
pub struct Row {
    e: Vec<f64>,
    err: Vec<f64>,
    v0: Vec<f64>,
    noise_covers: usize,
    covers: usize,
    width: Vec<f64>,
    solves: Vec<f64>,
    wall: Vec<f64>,
    failed: usize,
}

impl Row {
    pub fn add(&mut self, fit: Result<Identification, String>, e_true: f64) {
        let fit = match fit {
            Ok(f) => f,
            Err(e) => {
                eprintln!("fit failed: {e}");
                self.failed += 1;
                return;
            }
        };
        let p = &fit.parameters[0];
        self.e.push(p.value);
        self.err.push((p.value / e_true - 1.0).abs());
        self.v0.push(fit.parameters.get(1).map_or(f64::NAN, |v| v.value));
        self.noise_covers += usize::from(p.noise_lower95 <= e_true && e_true <= p.noise_upper95);
        self.covers += usize::from(p.lower95 <= e_true && e_true <= p.upper95);
        self.width.push((p.upper95 - p.lower95) / e_true);
        self.solves.push(fit.forward_solves as f64);
        self.wall.push(fit.wall_s);
    }

    pub fn print(self, e_true: f64, method: &str) {
        let n = self.e.len() + self.failed;
        if n == 0 {
            return;
        }
        let v0 = median(self.v0);
        let v0 = if v0.is_finite() {
            format!("{v0:.3}")
        } else {
            "–".into()
        };
        println!(
            "| {e_true:.2} | {method} | {n} | {:.4} | {:.2} % | {v0} | {}/{n} | {}/{n} ({:.1} %) | {} | {:.0} | {} |",
            median(self.e),
            100.0 * median(self.err),
            self.noise_covers,
            self.covers,
            100.0 * median(self.width),
            median(self.solves),
            median(self.wall),
            self.failed
        );
    }
}
