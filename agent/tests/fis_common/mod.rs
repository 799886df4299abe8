//! Helpers shared by the fuzzy-engine oracle tests and the benchmark.
#![allow(dead_code)]

use peg_agent::fuzzy::{
    AggMethod, AndMethod, Connective, Defuzz, Fis, ImpMethod, Mf, OrMethod, Rule, Term, Variable,
};
use std::path::Path;
use std::process::Command;

/// Deterministic pseudo-random numbers (xorshift64*), no RNG dependency.
pub struct Rng(pub u64);
impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
    pub fn rows(&mut self, fis: &Fis, n: usize) -> Vec<Vec<f64>> {
        (0..n)
            .map(|_| {
                fis.inputs
                    .iter()
                    .map(|v| v.range[0] + (v.range[1] - v.range[0]) * self.uniform())
                    .collect()
            })
            .collect()
    }
}

/// Runs an external oracle, failing the test with a clear message when it is
/// not installed.
pub fn run(cmd: &mut Command, install: &str) -> std::process::Output {
    let out = match cmd.output() {
        Ok(o) => o,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => panic!(
            "{:?} is not installed; the oracle tests need it: {install}",
            cmd.get_program()
        ),
        Err(e) => panic!("cannot run {:?}: {e}", cmd.get_program()),
    };
    assert!(
        out.status.success(),
        "{:?} failed: {}\n{}",
        cmd,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

pub const FUZZYLITE: &str = "apt-get install -y fuzzylite";

pub fn write_rows(path: &Path, names: &[String], rows: &[Vec<f64>]) {
    let mut s = names.join(" ");
    s.push('\n');
    for r in rows {
        let v: Vec<String> = r.iter().map(|x| format!("{x:.17e}")).collect();
        s.push_str(&v.join(" "));
        s.push('\n');
    }
    std::fs::write(path, s).unwrap();
}

/// Parses a whitespace table (header skipped when it is not numeric).
pub fn read_table(text: &str) -> Vec<Vec<f64>> {
    text.lines()
        .filter(|l| !l.trim().is_empty() && !l.starts_with('#'))
        .filter_map(|l| {
            l.split_whitespace()
                .map(|t| t.parse::<f64>().ok())
                .collect::<Option<Vec<_>>>()
        })
        .collect()
}

/// fuzzylite 6 on `fis` at `rows`, with `resolution` samples (the `.fis`
/// import default is 100; otherwise the engine goes through FLL with the
/// defuzzifier's resolution replaced). Returns the output columns.
pub fn fuzzylite_eval(
    dir: &Path,
    tag: &str,
    fis: &Fis,
    rows: &[Vec<f64>],
    resolution: usize,
) -> Vec<Vec<f64>> {
    let fis_path = dir.join(format!("{tag}.fis"));
    std::fs::write(&fis_path, fis.to_fis_string().unwrap()).unwrap();
    let inputs = dir.join(format!("{tag}.in"));
    let names: Vec<String> = fis.inputs.iter().map(|v| v.name.clone()).collect();
    write_rows(&inputs, &names, rows);
    let out = dir.join(format!("{tag}.fld"));
    let engine = if resolution == 100 {
        fis_path.clone()
    } else {
        let fll = dir.join(format!("{tag}.fll"));
        run(
            Command::new("fuzzylite")
                .args(["-i"])
                .arg(&fis_path)
                .args(["-if", "fis", "-o"])
                .arg(&fll)
                .args(["-of", "fll", "-decimals", "17"]),
            FUZZYLITE,
        );
        let text = std::fs::read_to_string(&fll).unwrap();
        let text: String = text
            .lines()
            .map(|l| {
                if l.trim_start().starts_with("defuzzifier:") {
                    let mut w: Vec<&str> = l.split_whitespace().collect();
                    w.truncate(2);
                    format!("  {} {resolution}\n", w.join(" "))
                } else {
                    format!("{l}\n")
                }
            })
            .collect();
        std::fs::write(&fll, text).unwrap();
        fll
    };
    let fmt = if resolution == 100 { "fis" } else { "fll" };
    run(
        Command::new("fuzzylite")
            .arg("-i")
            .arg(&engine)
            .args(["-if", fmt, "-o"])
            .arg(&out)
            .args(["-of", "fld", "-d"])
            .arg(&inputs)
            .args(["-decimals", "17"]),
        FUZZYLITE,
    );
    let table = read_table(&std::fs::read_to_string(&out).unwrap());
    assert_eq!(table.len(), rows.len(), "{tag}: fuzzylite rows");
    table
        .into_iter()
        .map(|r| r[fis.inputs.len()..].to_vec())
        .collect()
}

fn v(name: &str, range: [f64; 2], terms: &[(&str, &str, &[f64])]) -> Variable {
    Variable {
        name: name.into(),
        range,
        terms: terms
            .iter()
            .map(|(n, k, p)| Term::new(*n, Mf::new(k, p).unwrap()))
            .collect(),
    }
}

fn rule(a: &[i32], c: &[i32], w: f64, or: bool) -> Rule {
    Rule {
        antecedents: a.to_vec(),
        consequents: c.to_vec(),
        weight: w,
        connective: if or { Connective::Or } else { Connective::And },
    }
}

/// A system that uses every membership function (as inputs and outputs),
/// rule weights, NOT antecedents, don't-care entries, missing consequents
/// and OR rules, with the given operators. `not_consequent` adds a rule with
/// a negated consequent (MATLAB/Octave complement the output MF; fuzzylite
/// complements the activation instead, so leave it out against fuzzylite).
pub fn coverage_system(
    and: AndMethod,
    or: OrMethod,
    imp: ImpMethod,
    agg: AggMethod,
    defuzz: Defuzz,
    not_consequent: bool,
) -> Fis {
    let mut f = Fis::new("coverage");
    f.and_method = and;
    f.or_method = or;
    f.imp_method = imp;
    f.agg_method = agg;
    f.defuzz = defuzz;
    f.inputs = vec![
        v(
            "a",
            [0.0, 10.0],
            &[
                ("tri", "trimf", &[0.0, 2.0, 5.0]),
                ("trap", "trapmf", &[3.0, 4.0, 6.0, 8.5]),
                ("gauss", "gaussmf", &[1.3, 7.0]),
                ("gauss2", "gauss2mf", &[0.8, 8.0, 1.1, 9.0]),
            ],
        ),
        v(
            "b",
            [-5.0, 5.0],
            &[
                ("bell", "gbellmf", &[1.5, 2.0, -2.0]),
                ("sig", "sigmf", &[2.0, 1.0]),
                ("dsig", "dsigmf", &[3.0, -1.0, 2.0, 2.0]),
                ("psig", "psigmf", &[2.0, -3.0, -1.5, 0.5]),
            ],
        ),
        v(
            "c",
            [0.0, 1.0],
            &[
                ("s", "smf", &[0.2, 0.7]),
                ("z", "zmf", &[0.1, 0.6]),
                ("pi", "pimf", &[0.1, 0.4, 0.5, 0.9]),
            ],
        ),
    ];
    f.outputs = vec![
        v(
            "y",
            [0.0, 10.0],
            &[
                ("tri", "trimf", &[0.0, 2.5, 5.0]),
                ("trap", "trapmf", &[2.0, 4.0, 5.0, 7.0]),
                ("gauss", "gaussmf", &[1.0, 7.0]),
                ("bell", "gbellmf", &[1.0, 3.0, 9.0]),
            ],
        ),
        v(
            "z",
            [-1.0, 1.0],
            &[
                ("gauss2", "gauss2mf", &[0.2, -0.6, 0.1, -0.4]),
                ("sig", "sigmf", &[-10.0, -0.2]),
                ("dsig", "dsigmf", &[12.0, -0.3, 12.0, 0.3]),
                ("psig", "psigmf", &[15.0, 0.0, -15.0, 0.6]),
                ("s", "smf", &[0.4, 0.95]),
                ("z", "zmf", &[-0.9, -0.5]),
                ("pi", "pimf", &[-0.2, 0.0, 0.1, 0.3]),
            ],
        ),
    ];
    f.rules = vec![
        rule(&[1, 1, 1], &[1, 1], 1.0, false),
        rule(&[2, -2, 0], &[2, 3], 0.7, false),
        rule(&[3, 0, 2], &[3, 0], 1.0, true),
        rule(&[4, 3, 3], &[4, 4], 0.5, false),
        rule(&[-1, 4, 0], &[0, 5], 0.9, true),
        rule(&[0, 2, -3], &[2, 6], 1.0, false),
        rule(&[1, 0, 3], &[4, 7], 0.3, false),
        rule(&[2, 4, 1], &[1, 2], 1.0, true),
        rule(&[3, 1, 0], &[3, 4], 0.8, false),
    ];
    if not_consequent {
        f.rules.push(rule(&[4, 0, 0], &[-1, -2], 0.6, false));
    }
    f.validate().unwrap();
    f
}

/// Max |a - b| over outputs, NaN equal to NaN; panics with context above `tol`.
pub fn compare(
    tag: &str,
    rows: &[Vec<f64>],
    ours: &[Vec<f64>],
    theirs: &[Vec<f64>],
    tol: f64,
) -> f64 {
    let mut worst = 0.0f64;
    for (i, (a, b)) in ours.iter().zip(theirs).enumerate() {
        for (o, (x, y)) in a.iter().zip(b).enumerate() {
            let d = if x.is_nan() && y.is_nan() {
                0.0
            } else if x.is_nan() || y.is_nan() {
                f64::INFINITY
            } else {
                (x - y).abs()
            };
            assert!(
                d <= tol,
                "{tag}: row {i} {:?} output {o}: ours {x} oracle {y} (diff {d:e})",
                rows[i]
            );
            worst = worst.max(d);
        }
    }
    worst
}
