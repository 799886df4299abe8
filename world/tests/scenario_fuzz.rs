//! No input makes the scenario parser panic: random
//! bytes, random text, and valid scenario files with bytes flipped, cut or
//! spliced. Every outcome is `Ok` or an error that names the file.

use peg_world::scenario::Origin;
use peg_world::{Scenario, presets};
use proptest::prelude::*;
use std::path::PathBuf;

fn origin() -> Origin {
    Origin {
        label: "fuzz.toml".into(),
        dir: PathBuf::from("/nowhere"),
    }
}

fn check(text: &str) {
    if let Err(e) = Scenario::parse(text, &origin()) {
        assert!(
            e.to_string().contains("fuzz.toml"),
            "error without the file's name: {e}"
        );
    }
}

fn valid_files() -> Vec<String> {
    presets::names()
        .into_iter()
        .map(|n| Scenario::preset(n).unwrap().to_toml())
        .collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        check(&String::from_utf8_lossy(&bytes));
    }

    #[test]
    fn toml_like_soup_never_panics(parts in proptest::collection::vec(
        prop_oneof![
            Just("[terrain]\n"), Just("[agents.evader]\n"), Just("[agents.pursuer]\n"), Just("[decision]\n"),
            Just("width = "), Just("height = "), Just("start = "), Just("seed = "), Just("mode = "),
            Just("base = "), Just("obstacle_density = "), Just("[terrain.generator]\n"), Just("[learning]\n"),
            Just("\"sim5\""), Just("\"pe\""), Just("-1"), Just("0"), Just("4294967296"), Just("1e308"), Just("nan"),
            Just("[1, 2]"), Just("[-5, 99999]"), Just("[]"), Just("\n"), Just("\"\""), Just("true"), Just("{ a = 1 }"),
        ],
        0..40,
    )) {
        check(&parts.concat());
    }

    #[test]
    fn mutated_valid_files_never_panic(
        which in 0usize..11,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>(), 0u8..3), 1..6),
    ) {
        let files = valid_files();
        let mut bytes = files[which % files.len()].clone().into_bytes();
        for (at, b, op) in edits {
            if bytes.is_empty() {
                break;
            }
            let i = at.index(bytes.len());
            match op {
                0 => bytes[i] = b,
                1 => bytes.truncate(i),
                _ => bytes.insert(i, b),
            }
        }
        check(&String::from_utf8_lossy(&bytes));
    }
}
