//! Generation time of the default terrain at 300 x 300 and 3000 x 3000
//! (issue: "a benchmark reports generation and load time"; the load half
//! is `benches/dem.rs`). Run: `cargo bench -p peg-world --bench terrain`.

use criterion::{Criterion, criterion_group, criterion_main};
use peg_world::Scenario;
use std::hint::black_box;

fn generation(c: &mut Criterion) {
    let mut g = c.benchmark_group("generate");
    g.sample_size(10);
    for side in [300u32, 3000] {
        let mut s = Scenario::default();
        s.terrain.width = side;
        s.terrain.height = side;
        // Keep the default agents' positions on the grid at either size.
        g.bench_function(format!("{side}x{side}"), |b| {
            b.iter(|| black_box(peg_world::build_terrain(black_box(&s), "bench").unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, generation);
criterion_main!(benches);
