//! Oracle: fuzzylite 6.0 (`apt-get install -y fuzzylite`), SPEC §5.1.
//! Under fuzzylite's semantics (midpoint rule, its resolution, 1e-6
//! activation threshold, NaN when nothing fires) our outputs equal its to
//! 1e-9. These tests fail, not skip, when fuzzylite is missing.

mod fis_common;

use fis_common::*;
use peg_agent::fuzzy::{
    AggMethod, AndMethod, Defuzz, EvalOptions, Evaluator, Fis, ImpMethod, OrMethod, parse_fis,
    systems,
};
use std::process::Command;

const TOL: f64 = 1e-9;

fn ours(fis: &Fis, rows: &[Vec<f64>], resolution: usize) -> Vec<Vec<f64>> {
    let ev = Evaluator::new(fis, EvalOptions::fuzzylite(resolution)).unwrap();
    rows.iter()
        .map(|r| {
            let mut y = vec![0.0; fis.outputs.len()];
            ev.evaluate(r, &mut y);
            y
        })
        .collect()
}

#[test]
fn five_systems_match_fuzzylite() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(7);
    for n in 1..=5 {
        let fis = systems::shipped(n);
        let mut rows = rng.rows(&fis, 600);
        // exact term peaks and shoulders, and the range ends
        for k in 0..40 {
            rows.push(
                fis.inputs
                    .iter()
                    .map(|v| {
                        let t = &v.terms[k % v.terms.len()];
                        let p = t.mf.params();
                        p[(k / v.terms.len()) % p.len()].clamp(v.range[0], v.range[1])
                    })
                    .collect(),
            );
        }
        for res in [100, 1000] {
            let theirs = fuzzylite_eval(dir.path(), &format!("fis{n}_{res}"), &fis, &rows, res);
            let worst = compare(
                &format!("fis{n} N={res}"),
                &rows,
                &ours(&fis, &rows, res),
                &theirs,
                TOL,
            );
            eprintln!("fis{n} midpoint N={res}: max |ours - fuzzylite| = {worst:e}");
        }
    }
}

#[test]
fn every_operator_matches_fuzzylite() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(11);
    let mut worst = 0.0f64;
    for and in [AndMethod::Min, AndMethod::Prod] {
        for or in [OrMethod::Max, OrMethod::Probor] {
            for imp in [ImpMethod::Min, ImpMethod::Prod] {
                for agg in [AggMethod::Max, AggMethod::Sum, AggMethod::Probor] {
                    let fis = coverage_system(and, or, imp, agg, Defuzz::Centroid, false);
                    let rows = rng.rows(&fis, 150);
                    let tag = format!(
                        "{}_{}_{}_{}",
                        and.fis_name(),
                        or.fis_name(),
                        imp.fis_name(),
                        agg.fis_name()
                    );
                    let theirs = fuzzylite_eval(dir.path(), &tag, &fis, &rows, 100);
                    worst = worst.max(compare(&tag, &rows, &ours(&fis, &rows, 100), &theirs, TOL));
                }
            }
        }
    }
    eprintln!("operators: max |ours - fuzzylite| = {worst:e}");
}

#[test]
fn every_defuzzifier_matches_fuzzylite() {
    let dir = tempfile::tempdir().unwrap();
    let mut rng = Rng(13);
    for defuzz in [
        Defuzz::Centroid,
        Defuzz::Bisector,
        Defuzz::Mom,
        Defuzz::Som,
        Defuzz::Lom,
    ] {
        let mut worst = 0.0f64;
        for (imp, agg) in [
            (ImpMethod::Min, AggMethod::Max),
            (ImpMethod::Prod, AggMethod::Sum),
            (ImpMethod::Min, AggMethod::Probor),
        ] {
            let fis = coverage_system(AndMethod::Min, OrMethod::Max, imp, agg, defuzz, false);
            let rows = rng.rows(&fis, 150);
            for res in [100, 333] {
                let tag = format!(
                    "{}_{}_{}_{res}",
                    defuzz.fis_name(),
                    imp.fis_name(),
                    agg.fis_name()
                );
                let theirs = fuzzylite_eval(dir.path(), &tag, &fis, &rows, res);
                worst = worst.max(compare(&tag, &rows, &ours(&fis, &rows, res), &theirs, TOL));
            }
        }
        eprintln!("{}: max |ours - fuzzylite| = {worst:e}", defuzz.fis_name());
    }
}

fn resolution_of(fll: &str) -> usize {
    let r: Vec<usize> = fll
        .lines()
        .filter_map(|l| l.trim().strip_prefix("defuzzifier:"))
        .filter_map(|d| d.split_whitespace().nth(1)?.parse().ok())
        .collect();
    assert!(
        !r.is_empty() && r.iter().all(|&x| x == r[0]),
        "one resolution per engine"
    );
    r[0]
}

/// The fuzzylite example suite shipped with the Debian package: the Mamdani
/// systems our engine supports are converted to .fis by the fuzzylite CLI and
/// must reproduce the expected outputs (.fld, 9 decimals); the others must be
/// rejected by our reader with a clear message.
#[test]
fn fuzzylite_example_suite() {
    let root = std::path::Path::new("/usr/share/doc/fuzzylite/examples/mamdani");
    assert!(root.is_dir(), "{} missing: {FUZZYLITE}", root.display());
    let dir = tempfile::tempdir().unwrap();
    let supported = ["SimpleDimmer", "octave/mamdani_tip_calculator"];
    let unsupported = [
        ("AllTerms", "unknown membership function"),
        ("Laundry", "unknown membership function"),
        ("ObstacleAvoidance", "unknown membership function"),
        ("octave/investment_portfolio", "not supported"),
    ];
    let convert = |name: &str| -> String {
        let fis = dir.path().join(format!("{}.fis", name.replace('/', "_")));
        run(
            Command::new("fuzzylite")
                .arg("-i")
                .arg(root.join(format!("{name}.fll")))
                .args(["-if", "fll", "-o"])
                .arg(&fis)
                .args(["-of", "fis", "-decimals", "12"]),
            FUZZYLITE,
        );
        std::fs::read_to_string(fis).unwrap()
    };
    for name in supported {
        let fis = parse_fis(&convert(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        let res =
            resolution_of(&std::fs::read_to_string(root.join(format!("{name}.fll"))).unwrap());
        let table = read_table(&std::fs::read_to_string(root.join(format!("{name}.fld"))).unwrap());
        let n_in = fis.inputs.len();
        // The .fld prints its inputs with 9 decimals; fuzzylite evaluated the
        // exact grid points (1024 points on one input, 32 x 32 on two, ends
        // included), so snap the printed values back onto that grid.
        let k = (1024f64.powf(1.0 / n_in as f64)).round();
        let rows: Vec<Vec<f64>> = table
            .iter()
            .map(|r| {
                r[..n_in]
                    .iter()
                    .zip(&fis.inputs)
                    .map(|(&x, v)| {
                        let [lo, hi] = v.range;
                        let j = ((x - lo) / (hi - lo) * (k - 1.0)).round();
                        let g = lo + j * (hi - lo) / (k - 1.0);
                        assert!((g - x).abs() < 1e-8, "{name}: input {x} is not on the grid");
                        g
                    })
                    .collect()
            })
            .collect();
        let expected: Vec<Vec<f64>> = table.iter().map(|r| r[n_in..].to_vec()).collect();
        assert_eq!(table.len(), 1024, "{name}");
        // The expected values are printed with 9 decimals: allow their rounding.
        let worst = compare(name, &rows, &ours(&fis, &rows, res), &expected, 5e-10 + TOL);
        eprintln!("{name} (N={res}): max |ours - .fld| = {worst:e} over 1024 rows");
    }
    for (name, why) in unsupported {
        let e = parse_fis(&convert(name)).expect_err(name).to_string();
        assert!(e.contains(why) && e.contains("line"), "{name}: {e}");
        eprintln!("{name}: rejected as expected: {e}");
    }
}
