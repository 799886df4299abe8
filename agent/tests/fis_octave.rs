//! Oracle: Octave's fuzzy-logic-toolkit (`apt-get install -y
//! --no-install-recommends octave octave-fuzzy-logic-toolkit`), SPEC §5.1.
//! With `DefuzzMethod='wtaver'` Octave computes `sum(mu x) / sum(mu)` on
//! `linspace(lo, hi, 101)`, which is MATLAB's centroid: our default
//! (MATLAB) sampling must give the same numbers. Octave is slow (about 1.7 s
//! per evaluation of the 2601-rule FIS3), so a few points per system, in one
//! Octave run. Fails, not skips, when Octave is missing.

mod fis_common;

use fis_common::*;
use peg_agent::fuzzy::{
    AggMethod, AndMethod, Defuzz, EvalOptions, Evaluator, Fis, ImpMethod, NoFire, OrMethod, systems,
};
use std::process::Command;

const OCTAVE: &str = "apt-get install -y --no-install-recommends octave octave-fuzzy-logic-toolkit";

#[test]
fn octave_matches_matlab_sampling() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(5);
    let mut cases: Vec<(String, Fis, Vec<Vec<f64>>)> = Vec::new();
    for (n, rows) in [(1, 3), (2, 12), (3, 1), (4, 2), (5, 12)] {
        let fis = systems::shipped(n);
        let rows = rng.rows(&fis, rows);
        cases.push((format!("fis{n}"), fis, rows));
    }
    for and in [AndMethod::Min, AndMethod::Prod] {
        for imp in [ImpMethod::Min, ImpMethod::Prod] {
            for agg in [AggMethod::Max, AggMethod::Sum] {
                // Octave's toolkit has no 'probor'; NOT consequents included.
                let fis = coverage_system(and, OrMethod::Max, imp, agg, Defuzz::Centroid, true);
                let rows = rng.rows(&fis, 10);
                cases.push((
                    format!(
                        "cov_{}_{}_{}",
                        and.fis_name(),
                        imp.fis_name(),
                        agg.fis_name()
                    ),
                    fis,
                    rows,
                ));
            }
        }
    }
    let mut script = String::from("pkg load fuzzy-logic-toolkit\n");
    // The shipped files load unchanged (SPEC §5.1).
    for n in 1..=5 {
        let p = dir.path().join(format!("shipped{n}.fis"));
        std::fs::write(&p, systems::shipped_text(n)).unwrap();
        script.push_str(&format!("readfis('{}');\n", p.display()));
    }
    for (tag, fis, rows) in &cases {
        let text = fis
            .to_fis_string()
            .unwrap()
            .replace("DefuzzMethod='centroid'", "DefuzzMethod='wtaver'");
        let p = dir.path().join(format!("{tag}.fis"));
        std::fs::write(&p, text).unwrap();
        let names: Vec<String> = fis.inputs.iter().map(|v| v.name.clone()).collect();
        let inp = dir.path().join(format!("{tag}.in"));
        write_rows(&inp, &names, rows);
        // load() wants a purely numeric file
        let body: String = std::fs::read_to_string(&inp)
            .unwrap()
            .lines()
            .skip(1)
            .map(|l| format!("{l}\n"))
            .collect();
        std::fs::write(&inp, body).unwrap();
        let out = dir.path().join(format!("{tag}.out"));
        script.push_str(&format!(
            "fis = readfis('{}'); x = load('{}'); y = evalfis(x, fis, 101); dlmwrite('{}', y, 'delimiter', ' ', 'precision', '%.17g');\n",
            p.display(),
            inp.display(),
            out.display()
        ));
    }
    let m = dir.path().join("run.m");
    std::fs::write(&m, script).unwrap();
    run(
        Command::new("octave-cli").args(["--no-gui", "-q"]).arg(&m),
        OCTAVE,
    );
    for (tag, fis, rows) in &cases {
        let theirs =
            read_table(&std::fs::read_to_string(dir.path().join(format!("{tag}.out"))).unwrap());
        let opts = EvalOptions {
            no_fire: NoFire::Nan,
            ..EvalOptions::matlab()
        };
        let ev = Evaluator::new(fis, opts).unwrap();
        let ours: Vec<Vec<f64>> = rows
            .iter()
            .map(|r| {
                let mut y = vec![0.0; fis.outputs.len()];
                ev.evaluate(r, &mut y);
                y
            })
            .collect();
        let worst = compare(tag, rows, &ours, &theirs, 1e-9);
        eprintln!(
            "{tag} (MATLAB 101): max |ours - Octave| = {worst:e} over {} rows",
            rows.len()
        );
    }
}
