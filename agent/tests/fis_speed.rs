//! Speed against fuzzylite 6 (not a timed test: `#[ignore]`d, run by hand):
//!
//! `cargo test --release -p peg-agent --test fis_speed -- --ignored --nocapture`
//!
//! For each of the five systems: `fuzzylite benchmark` on the .fis (converted
//! to FLL, midpoint 100 samples) over 1000 random rows, then our engine on
//! the same rows with the same sampling, and with MATLAB's 101 points; prints
//! ns per evaluation and the ratio.

mod fis_common;

use fis_common::*;
use peg_agent::fuzzy::{EvalOptions, Evaluator, Fis, systems};
use std::process::Command;
use std::time::Instant;

fn ours_ns(fis: &Fis, opts: EvalOptions, rows: &[Vec<f64>]) -> f64 {
    let ev = Evaluator::new(fis, opts).unwrap();
    let mut y = vec![0.0; fis.outputs.len()];
    let mut best = f64::INFINITY;
    for _ in 0..7 {
        let t = Instant::now();
        let reps = 20;
        for _ in 0..reps {
            for r in rows {
                ev.evaluate(std::hint::black_box(r), &mut y);
                std::hint::black_box(&y);
            }
        }
        best = best.min(t.elapsed().as_nanos() as f64 / (reps * rows.len()) as f64);
    }
    best
}

#[test]
#[ignore = "benchmark: run with --release --ignored --nocapture"]
fn speed_against_fuzzylite() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(3);
    println!(
        "{:<5} {:>6} {:>16} {:>14} {:>9} {:>14}",
        "fis", "rules", "fuzzylite ns", "ours mid100", "ratio", "ours matlab101"
    );
    for n in 1..=5 {
        let fis = systems::shipped(n);
        let rows = rng.rows(&fis, 1000);
        let fis_path = dir.path().join(format!("fis{n}.fis"));
        std::fs::write(&fis_path, systems::shipped_text(n)).unwrap();
        let fll = dir.path().join(format!("fis{n}.fll"));
        run(
            Command::new("fuzzylite")
                .arg("-i")
                .arg(&fis_path)
                .args(["-if", "fis", "-o"])
                .arg(&fll)
                .args(["-of", "fll", "-decimals", "17"]),
            FUZZYLITE,
        );
        let inp = dir.path().join(format!("fis{n}.in"));
        let names: Vec<String> = fis.inputs.iter().map(|v| v.name.clone()).collect();
        write_rows(&inp, &names, &rows);
        let fld = dir.path().join(format!("fis{n}.fld"));
        run(
            Command::new("fuzzylite")
                .arg("-i")
                .arg(&fll)
                .args(["-if", "fll", "-o"])
                .arg(&fld)
                .args(["-of", "fld", "-d"])
                .arg(&inp)
                .args(["-decimals", "17"]),
            FUZZYLITE,
        );
        let runs = if n == 3 { 3 } else { 10 };
        let out = run(
            Command::new("fuzzylite")
                .arg("benchmark")
                .arg(&fll)
                .arg(&fld)
                .arg(runs.to_string()),
            FUZZYLITE,
        );
        let text = String::from_utf8_lossy(&out.stdout);
        let mut lines = text.lines().filter(|l| l.contains('\t'));
        let header: Vec<&str> = lines.next().unwrap().split('\t').collect();
        let row: Vec<&str> = lines.next().unwrap().split('\t').collect();
        let col = |name: &str| {
            row[header.iter().position(|h| *h == name).unwrap()]
                .parse::<f64>()
                .unwrap()
        };
        assert_eq!(col("errors"), 0.0, "fuzzylite's own check of its outputs");
        let fl_ns = col("mean(t)") / col("evaluations");
        let mid = ours_ns(&fis, EvalOptions::fuzzylite(100), &rows);
        let mut matlab = EvalOptions::matlab();
        if let Some(s) = systems::goal_steer_output(&fis) {
            matlab = matlab.with_circular(s);
        }
        let m101 = ours_ns(&fis, matlab, &rows);
        println!(
            "fis{n:<2} {:>6} {:>16.0} {:>14.0} {:>8.0}x {:>14.0}",
            fis.rules.len(),
            fl_ns,
            mid,
            fl_ns / mid,
            m101
        );
    }
}
