//! Cost of the hex8 wall: element kernel per hex, assembly, and the sparse Cholesky
//! (symbolic and numeric) of a generated tube, with the process' peak memory.
//!
//!   cargo run --release --example hex_speed -- [n_radial n_around n_along [inner_diameter thickness length]] [nofactor]
//!
//! Default: the study-test-2 tube (2 × 48 × 30 = 2,880 hexes, 20 × 1.2 × 60 mm). The
//! 60,000-hex case of notes/benchmarks.md: `-- 4 100 150 28 1.2 90`.
//! The state is the reference mesh inflated radially by 10 % with a small twist (a
//! deformed, non-symmetric state, so no term vanishes); the matrix is factorised at the
//! reference state (p = 0, ends held: positive definite). Times are medians of repeats.
//! Uses only APIs that predate the fast kernel (except the 2-thread factorisation,
//! `SparseCholesky::set_threads`: delete those lines to time an older tree).

use sizing::assembly::Assembler;
use sizing::problem::Problem;
use sizing::solve::linear::SparseCholesky;
use sizing::Model;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

fn peak_rss_mb() -> f64 {
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    status
        .lines()
        .find(|l| l.starts_with("VmHWM:"))
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|v| v.parse::<f64>().ok())
        .map_or(f64::NAN, |kb| kb / 1024.0)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let numbers: Vec<&str> = args.iter().map(|s| s.as_str()).filter(|a| *a != "nofactor").collect();
    let mesh: Vec<&str> = if numbers.len() >= 3 {
        numbers
    } else {
        vec!["2", "48", "30"]
    };
    let mut sets = vec![
        format!("site.tube.n_radial={}", mesh[0]),
        format!("site.tube.n_around={}", mesh[1]),
        format!("site.tube.n_along={}", mesh[2]),
    ];
    if mesh.len() >= 6 {
        sets.push(format!("site.tube.inner_diameter={}", mesh[3]));
        sets.push(format!("site.tube.thickness={}", mesh[4]));
        sets.push(format!("site.tube.length={}", mesh[5]));
    }
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("problems/tube_compliance.toml");
    let problem = Problem::load(&path, &sets).unwrap();
    let t = Instant::now();
    let model = Model::from_problem(&problem).unwrap();
    let build_s = t.elapsed().as_secs_f64();
    let wall = model.wall.as_ref().expect("a tube problem");
    let n_hex = wall.hexes.len();
    println!(
        "tube {} × {} × {} = {n_hex} hexes, {} unknowns, model built in {build_s:.2} s",
        mesh[0], mesh[1], mesh[2], model.dofs.n_free
    );
    let deformed: Vec<[f64; 3]> = model
        .mesh
        .nodes
        .iter()
        .map(|p| {
            let (s, c) = (0.002 * p[2]).sin_cos();
            let (x, y) = (1.1 * p[0], 1.1 * p[1]);
            [c * x - s * y, s * x + c * y, p[2]]
        })
        .collect();

    // element kernel, one thread, over the first hexes (α = 0)
    let sample = n_hex.min(3000);
    let mut out = sizing::element::hex8::HexOut::default();
    let mut per_hex = Vec::new();
    for _ in 0..5 {
        let t = Instant::now();
        for h in &wall.hexes[..sample] {
            let xe = h.nodes.map(|n| deformed[n]);
            h.energy_grad_hess(&xe, &[0.0; 9], &wall.material, &mut out).unwrap();
        }
        per_hex.push(t.elapsed().as_secs_f64() / sample as f64 * 1e6);
    }
    println!(
        "element kernel (condensed, one thread): {:.2} µs per hex",
        median(per_hex)
    );

    // the element loop alone on rayon (what the assembly runs before its serial scatter)
    {
        use rayon::prelude::*;
        let mut outs = vec![sizing::element::hex8::HexOut::default(); n_hex];
        let mut times = Vec::new();
        for _ in 0..5 {
            let t = Instant::now();
            outs.par_iter_mut().zip(wall.hexes.par_iter()).for_each(|(o, h)| {
                let xe = h.nodes.map(|n| deformed[n]);
                h.energy_grad_hess(&xe, &[0.0; 9], &wall.material, o).unwrap();
            });
            times.push(t.elapsed().as_secs_f64());
        }
        println!("element loop alone on rayon: {:.3} s (median of 5)", median(times));
    }

    // whole assembly (rayon over the cores), repeated at the same deformed state
    let mut assembler = Assembler::new(&model);
    let mut assembled = assembler.new_output();
    let mut times = Vec::new();
    for _ in 0..7 {
        let t = Instant::now();
        assembler.assemble(&model, &deformed, 0.0, &mut assembled).unwrap();
        times.push(t.elapsed().as_secs_f64());
    }
    println!(
        "assembly at a deformed state: {:.3} s (median of 7, {} threads)",
        median(times),
        rayon::current_num_threads()
    );

    if args.iter().any(|a| a == "nofactor") {
        println!("peak resident memory {:.0} MB", peak_rss_mb());
        return;
    }
    // Cholesky at the reference state
    let x0 = model.mesh.nodes.clone();
    let mut assembler = Assembler::new(&model);
    let mut assembled = assembler.new_output();
    assembler.assemble(&model, &x0, 0.0, &mut assembled).unwrap();
    let pattern = assembler.pattern().clone();
    let nnz_a = pattern.row_idx.len();
    {
        // Nested dissection (the solver's ordering) beside AMD, same matrix, same run.
        let t = Instant::now();
        let ordering = sizing::solve::ordering::for_model(&model, &pattern);
        let mut nd = SparseCholesky::with_ordering(pattern.clone(), Some(&ordering));
        let symbolic_s = t.elapsed().as_secs_f64();
        let mut times = Vec::new();
        for _ in 0..3 {
            let t = Instant::now();
            nd.factor(&assembled.matrix)
                .expect("positive definite at the reference state");
            times.push(t.elapsed().as_secs_f64());
        }
        let mut rhs = assembled.grad_volume.clone();
        let t = Instant::now();
        nd.solve_in_place(&mut rhs);
        println!(
            "nested dissection: nnz(L) {}, ordering + symbolic {symbolic_s:.3} s, numeric {:.3} s (median of 3), one solve {:.3} s",
            nd.factor_nnz(),
            median(times),
            t.elapsed().as_secs_f64()
        );
    }
    let t = Instant::now();
    let mut cholesky = SparseCholesky::new(pattern);
    let symbolic_s = t.elapsed().as_secs_f64();
    let mut times = Vec::new();
    for _ in 0..3 {
        let t = Instant::now();
        cholesky
            .factor(&assembled.matrix)
            .expect("positive definite at the reference state");
        times.push(t.elapsed().as_secs_f64());
    }
    let sequential = median(times);
    let mut times = Vec::new();
    cholesky.set_threads(2);
    for _ in 0..3 {
        let t = Instant::now();
        cholesky
            .factor(&assembled.matrix)
            .expect("positive definite at the reference state");
        times.push(t.elapsed().as_secs_f64());
    }
    println!(
        "numeric Cholesky on 2 rayon threads: {:.3} s (median of 3)",
        median(times)
    );
    let times = vec![sequential];
    let mut rhs = assembled.grad_volume.clone();
    let t = Instant::now();
    cholesky.solve_in_place(&mut rhs);
    let solve_s = t.elapsed().as_secs_f64();
    println!(
        "AMD Cholesky: nnz(A lower) {nnz_a}, nnz(L) {}, symbolic {symbolic_s:.3} s, numeric {:.3} s (median of 3), one solve {solve_s:.3} s",
        cholesky.factor_nnz(),
        median(times)
    );
    println!("peak resident memory {:.0} MB", peak_rss_mb());
}
