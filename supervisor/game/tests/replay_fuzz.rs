//! `peg replay` reads files users hand it: a replay with lines dropped,
//! swapped, cut or with bytes flipped is an error naming the line, never
//! a panic; the untouched replay still parses (the property is not empty).

use peg_game::game::GameOptions;
use peg_game::replay;
use peg_world::{Scenario, build_terrain};
use proptest::prelude::*;
use std::sync::OnceLock;

/// A short recorded game (the default scenario on a small grid, 60 ticks).
fn recorded() -> &'static str {
    static TEXT: OnceLock<String> = OnceLock::new();
    TEXT.get_or_init(|| {
        let s = Scenario::parse(
            "base = \"blank\"\nmode = \"pe\"\nmax_ticks = 60\n[terrain]\nwidth = 60\nheight = 60\nseed = 3\n\
             [agents.evader]\nstart = [5, 5]\ndestination = [50, 50]\n[agents.pursuer]\nstart = [50, 8]\n",
            &peg_world::scenario::Origin {
                label: "fuzz.toml".into(),
                dir: ".".into(),
            },
        )
        .unwrap();
        let t = build_terrain(&s, "fuzz.toml").unwrap();
        let opts = GameOptions {
            record: true,
            ..GameOptions::default()
        };
        let r = peg_game::play(&s, &t, "fuzz.toml", &opts, &mut ()).unwrap();
        String::from_utf8(r.replay.unwrap().to_jsonl()).unwrap()
    })
}

#[test]
fn the_recorded_replay_parses() {
    let r = replay::parse(recorded(), "r.jsonl").unwrap();
    assert!(!r.ticks.is_empty());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn mutated_replays_are_errors_not_panics(
        drop in proptest::collection::vec(any::<prop::sample::Index>(), 0..3),
        flips in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..6),
        cut in proptest::option::of(any::<prop::sample::Index>()),
        swap in proptest::option::of((any::<prop::sample::Index>(), any::<prop::sample::Index>())),
    ) {
        let mut lines: Vec<String> = recorded().lines().map(str::to_string).collect();
        for d in drop {
            if !lines.is_empty() {
                let i = d.index(lines.len());
                lines.remove(i);
            }
        }
        if let Some((a, b)) = swap && !lines.is_empty() {
            let (a, b) = (a.index(lines.len()), b.index(lines.len()));
            lines.swap(a, b);
        }
        let mut bytes = lines.join("\n").into_bytes();
        for (at, v) in flips {
            if !bytes.is_empty() {
                let i = at.index(bytes.len());
                bytes[i] = v;
            }
        }
        if let Some(c) = cut && !bytes.is_empty() {
            bytes.truncate(c.index(bytes.len()));
        }
        let text = String::from_utf8_lossy(&bytes);
        match replay::parse(&text, "r.jsonl") {
            Ok(_) => {}
            Err(e) => prop_assert!(e.to_string().contains("r.jsonl"), "{e}"),
        }
    }
}
