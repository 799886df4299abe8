//! The five systems (SPEC §5.2-5.3): shipped files equal the generator, the
//! thesis example rules hold, and both evaluation paths agree.

use peg_agent::fuzzy::systems::{self, DIRECTION_TERMS};
use peg_agent::fuzzy::{EvalOptions, Evaluator, Fis, Sampling, parse_fis};

fn fis_dir() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("fis")
}

#[test]
fn shipped_files_equal_the_generator() {
    if std::env::var_os("PEG_REGENERATE_FIS").is_some() {
        for n in 1..=5 {
            let text = systems::generate(n).to_fis_string().unwrap();
            std::fs::write(fis_dir().join(format!("fis{n}.fis")), &text).unwrap();
        }
    }
    for n in 1..=5 {
        let text = systems::generate(n).to_fis_string().unwrap();
        let path = fis_dir().join(format!("fis{n}.fis"));
        let shipped = std::fs::read_to_string(&path).unwrap();
        assert!(
            shipped == text,
            "{} differs from the generator: run `PEG_REGENERATE_FIS=1 cargo test -p peg-agent --test fis_systems` \
             (or `peg fis export agent/fis`) and rebuild",
            path.display()
        );
        assert_eq!(
            systems::shipped_text(n),
            text,
            "binary carries a stale fis{n}.fis: rebuild"
        );
        assert_eq!(
            systems::shipped(n),
            systems::generate(n),
            "round trip of fis{n}"
        );
    }
}

#[test]
fn rule_counts() {
    let counts: Vec<usize> = (1..=5).map(|n| systems::generate(n).rules.len()).collect();
    assert_eq!(counts, [459, 81, 2601, 867, 17]);
}

fn term(fis_var: &peg_agent::fuzzy::Variable, name: &str) -> i32 {
    fis_var
        .term_index(name)
        .unwrap_or_else(|| panic!("no term {name} in {}", fis_var.name)) as i32
        + 1
}

/// The consequents of the rule with these antecedent labels (must exist, once).
fn consequent(fis: &Fis, ante: &[&str]) -> Vec<String> {
    let idx: Vec<i32> = fis
        .inputs
        .iter()
        .zip(ante)
        .map(|(v, l)| term(v, l))
        .collect();
    let rules: Vec<_> = fis.rules.iter().filter(|r| r.antecedents == idx).collect();
    assert_eq!(rules.len(), 1, "exactly one rule for {ante:?}");
    fis.outputs
        .iter()
        .zip(&rules[0].consequents)
        .map(|(v, &c)| v.terms[c as usize - 1].name.clone())
        .collect()
}

#[test]
fn thesis_example_rules_hold() {
    let f1 = systems::generate_fis1();
    assert_eq!(
        consequent(&f1, &["high", "lower", "high", "HE"]),
        ["higher", "low", "HE"]
    );
    let f2 = systems::generate_fis2();
    for p in ["low", "medium", "high"] {
        assert_eq!(
            consequent(&f2, &["high", "near", p, "low"]),
            ["small", "low", "low"],
            "penetrability {p}"
        );
    }
    let f3 = systems::generate_fis3();
    assert_eq!(
        consequent(&f3, &["HE", "near", "low", "HE"]),
        ["very_large", "low", "LSE"]
    );
    let f4 = systems::generate_fis4();
    assert_eq!(consequent(&f4, &["HE", "HE", "high"]), ["LSE"]);
    let f5 = systems::generate_fis5();
    assert_eq!(consequent(&f5, &["HE"]), ["HW1"]);
}

#[test]
fn principles_spot_checks() {
    // FIS3: obstacle one step counter-clockwise of the target, near: turn clockwise.
    let f3 = systems::generate_fis3();
    assert_eq!(
        consequent(&f3, &["LSE", "near", "high", "HE"]),
        ["large", "high", "RSE"]
    );
    assert_eq!(
        consequent(&f3, &["HE", "very_far", "medium", "HE"]),
        ["small", "low", "HE"]
    );
    assert_eq!(
        consequent(&f3, &["HW1", "far", "low", "HW"]),
        ["large", "low", "LSW"]
    );
    // FIS4: k = 3 - d - c; camouflage low, pursuer ahead: 3 steps CCW.
    let f4 = systems::generate_fis4();
    assert_eq!(consequent(&f4, &["HE", "HE", "low"]), ["RSN"]);
    assert_eq!(consequent(&f4, &["NE", "HE", "low"]), ["RSE"]);
    assert_eq!(consequent(&f4, &["HS", "HE", "low"]), ["HE"]);
    // FIS5: opposite.
    let f5 = systems::generate_fis5();
    assert_eq!(consequent(&f5, &["NE"]), ["SW"]);
    assert_eq!(consequent(&f5, &["HW"]), ["HE"]);
    assert_eq!(consequent(&f5, &["HW1"]), ["HE"]);
    // FIS1: camouflage low, altitude higher: climb clamps at lower; traffic low: delay high.
    let f1 = systems::generate_fis1();
    assert_eq!(
        consequent(&f1, &["low", "higher", "low", "HW1"]),
        ["lower", "high", "HW1"]
    );
}

#[test]
fn direction_classes() {
    let name = |a: f64| DIRECTION_TERMS[systems::direction_class(a)];
    assert_eq!(name(0.0), "HE");
    assert_eq!(name(22.5), "LSE");
    assert_eq!(name(180.0), "HW");
    assert_eq!(name(-180.0), "HW");
    assert_eq!(name(-179.0), "HW1");
    assert_eq!(name(-135.0), "SW");
    assert_eq!(name(-22.0), "RSE");
    assert_eq!(name(-10.0), "HE");
    for t in 0..17 {
        let (lo, hi) = systems::direction_support(t);
        assert!(hi - lo == 45.0 || hi - lo == 15.0);
        for u in [0.0, 0.3, 0.999] {
            let v = systems::sample_in_direction(t, u);
            assert!(v > -180.0 && v <= 180.0);
        }
    }
    assert_eq!(systems::OCTANTS[systems::octant(100.0)], "HN");
    assert_eq!(systems::OCTANTS[systems::octant(-170.0)], "HW");
}

#[test]
fn example_rules_evaluate_as_stated() {
    // FIS3 at the peaks of the example's terms: steer LSE = 22.5 on the circle.
    let fis = systems::shipped(3);
    let steer = systems::goal_steer_output(&fis).unwrap();
    let ev = Evaluator::new(&fis, EvalOptions::matlab().with_circular(steer)).unwrap();
    let mut out = [0.0; 3];
    let rep = ev.evaluate(&[0.0, 1.0, 0.03, 0.0], &mut out);
    assert!(rep.all_fired());
    // one rule fires; the 101-point grid (3.6 degree steps) is not symmetric about 22.5
    assert!((out[steer] - 22.5).abs() < 0.1, "{out:?}");
    assert!(out[0] > 5.0, "very large separation: {out:?}");
    // FIS5 at HE: the opposite heading, ±180 on the circle.
    let fis = systems::shipped(5);
    let ev = Evaluator::new(&fis, EvalOptions::matlab().with_circular(0)).unwrap();
    let mut out = [0.0];
    ev.evaluate(&[0.0], &mut out);
    assert!((out[0].abs() - 180.0).abs() < 1e-9, "{out:?}");
    // Without the circular centroid MATLAB would give the opposite: near 0? No:
    // HW1 alone at -180 gives a centroid near -180 + mass inside the range.
    let plain = Evaluator::new(&fis, EvalOptions::matlab()).unwrap();
    plain.evaluate(&[170.0], &mut out);
    assert!(out[0] > -1.0 && out[0] < 1.0, "pursuer W: steer E: {out:?}");
}

/// Deterministic pseudo-random numbers (xorshift64*), no RNG dependency.
pub struct Rng(u64);
impl Rng {
    pub fn uniform(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545F4914F6CDD1D) >> 11) as f64 / (1u64 << 53) as f64
    }
}

#[test]
fn grid_and_general_paths_agree_bit_for_bit() {
    let mut rng = Rng(0x9E3779B97F4A7C15);
    for n in 1..=5 {
        let fis = systems::shipped(n);
        for sampling in [
            Sampling::Matlab101,
            Sampling::Midpoint(100),
            Sampling::Matlab(57),
        ] {
            for circular in [false, true] {
                let mut opts = EvalOptions {
                    sampling,
                    ..EvalOptions::matlab()
                };
                if circular {
                    let Some(steer) = systems::goal_steer_output(&fis) else {
                        continue;
                    };
                    opts = opts.with_circular(steer);
                }
                let ev = Evaluator::new(&fis, opts).unwrap();
                assert!(ev.uses_grid_path(), "fis{n} takes the grid path");
                let mut x = vec![0.0; fis.inputs.len()];
                let (mut a, mut b) = (vec![0.0; fis.outputs.len()], vec![0.0; fis.outputs.len()]);
                for _ in 0..300 {
                    for (xi, v) in x.iter_mut().zip(&fis.inputs) {
                        // a little outside the range too
                        let [lo, hi] = v.range;
                        *xi = lo - 0.05 * (hi - lo) + 1.1 * (hi - lo) * rng.uniform();
                    }
                    let ra = ev.evaluate(&x, &mut a);
                    let rb = ev.evaluate_general(&x, &mut b);
                    assert_eq!(ra, rb, "fis{n} {x:?}");
                    for (p, q) in a.iter().zip(&b) {
                        assert!(
                            p.to_bits() == q.to_bits(),
                            "fis{n} {sampling:?} {x:?}: {a:?} vs {b:?}"
                        );
                    }
                }
            }
        }
    }
}

/// Evaluating some outputs only gives those the values a full evaluation
/// gives, bit for bit, and leaves the other slots alone, on the grid path
/// and on the general one (the same systems with sum aggregation).
#[test]
fn evaluating_some_outputs_gives_them_the_full_values() {
    let mut rng = Rng(0x2545F4914F6CDD1D);
    for n in 1..=5 {
        let shipped = systems::shipped(n);
        let mut summed = shipped.clone();
        summed.agg_method = peg_agent::fuzzy::AggMethod::Sum;
        for (fis, grid) in [(shipped, true), (summed, false)] {
            let ev = Evaluator::new(&fis, EvalOptions::matlab()).unwrap();
            assert_eq!(ev.uses_grid_path(), grid, "fis{n}");
            let outs = fis.outputs.len();
            let mut x = vec![0.0; fis.inputs.len()];
            let mut full = vec![0.0; outs];
            for _ in 0..200 {
                for (xi, v) in x.iter_mut().zip(&fis.inputs) {
                    let [lo, hi] = v.range;
                    *xi = lo + (hi - lo) * rng.uniform();
                }
                let all = ev.evaluate(&x, &mut full);
                for wanted in 1..(1u64 << outs) {
                    let mut some = vec![f64::NAN; outs];
                    let r = ev.evaluate_only(&x, &mut some, wanted);
                    assert_eq!(r.rules_fired, all.rules_fired, "fis{n}");
                    for o in 0..outs {
                        if wanted & (1 << o) != 0 {
                            assert_eq!(
                                some[o].to_bits(),
                                full[o].to_bits(),
                                "fis{n} {x:?} out {o}"
                            );
                            assert_eq!(r.fired(o), all.fired(o), "fis{n} out {o}");
                        } else {
                            assert!(some[o].is_nan(), "fis{n}: output {o} was written");
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn shipped_files_parse() {
    for n in 1..=5 {
        let f = parse_fis(systems::shipped_text(n)).unwrap();
        f.validate().unwrap();
    }
}
