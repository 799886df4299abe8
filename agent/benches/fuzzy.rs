//! Criterion benchmark of the fuzzy engine (SPEC §5.1): one evaluation of
//! each of the five systems, MATLAB sampling with the circular goal-steer
//! (as the agents run them), fuzzylite's midpoint-100 sampling, and the
//! general path for comparison. `cargo bench -p peg-agent --bench fuzzy`.
//! The side-by-side ratio against `fuzzylite benchmark` is
//! `cargo test --release -p peg-agent --test fis_speed -- --ignored --nocapture`.

use criterion::{Criterion, criterion_group, criterion_main};
use peg_agent::fuzzy::{EvalOptions, Evaluator, systems};
use std::hint::black_box;

fn inputs(fis: &peg_agent::fuzzy::Fis, n: usize) -> Vec<Vec<f64>> {
    let mut s = 0x2545F4914F6CDD1Du64;
    (0..n)
        .map(|_| {
            fis.inputs
                .iter()
                .map(|v| {
                    s ^= s << 13;
                    s ^= s >> 7;
                    s ^= s << 17;
                    v.range[0]
                        + (v.range[1] - v.range[0]) * ((s >> 11) as f64 / (1u64 << 53) as f64)
                })
                .collect()
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    for n in 1..=5 {
        let fis = systems::shipped(n);
        let rows = inputs(&fis, 256);
        let mut matlab = EvalOptions::matlab();
        if let Some(s) = systems::goal_steer_output(&fis) {
            matlab = matlab.with_circular(s);
        }
        let cases = [
            (
                "matlab101",
                Evaluator::new(&fis, matlab.clone()).unwrap(),
                false,
            ),
            (
                "midpoint100",
                Evaluator::new(&fis, EvalOptions::fuzzylite(100)).unwrap(),
                false,
            ),
            (
                "matlab101-general",
                Evaluator::new(&fis, matlab).unwrap(),
                true,
            ),
        ];
        let mut g = c.benchmark_group(format!("fis{n}"));
        for (name, ev, general) in &cases {
            let mut out = vec![0.0; fis.outputs.len()];
            let mut i = 0;
            g.bench_function(*name, |b| {
                b.iter(|| {
                    let x = &rows[i % rows.len()];
                    i += 1;
                    if *general {
                        black_box(ev.evaluate_general(black_box(x), &mut out));
                    } else {
                        black_box(ev.evaluate(black_box(x), &mut out));
                    }
                })
            });
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
