//! End-to-end: `peg bench` (CONTRACT: the Bench object). Every field is
//! there and a number; the table; `--out` writes the latency picture; bad
//! flags exit 2 and write nothing. No timing is asserted: the figures
//! depend on the machine.

use peg_tests::{peg, stderr};
use serde_json::Value;

fn number(v: &Value, path: &str) -> f64 {
    let mut x = v;
    for k in path.split('.') {
        x = &x[k];
    }
    x.as_f64()
        .unwrap_or_else(|| panic!("{path} is not a number: {x} in {v}"))
}

#[test]
fn bench_json_has_every_contract_field() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("pics");
    let o = peg(
        &[
            "bench",
            "--games",
            "2",
            "--json",
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    // Not a terminal: no progress bar on stderr.
    assert!(
        !stderr(&o).contains('\r'),
        "progress on a pipe: {}",
        stderr(&o)
    );
    let b: Value = serde_json::from_slice(&o.stdout).expect("stdout is JSON");
    assert_eq!(b["games"].as_u64(), Some(2), "{b}");
    assert!(b["turns"].as_u64().is_some_and(|t| t > 0), "{b}");
    for role in ["evader", "pursuer"] {
        for q in ["p50", "p90", "p99", "max"] {
            let v = number(&b, &format!("agents.{role}.decision_us.{q}"));
            assert!(v > 0.0, "agents.{role}.decision_us.{q}: {b}");
        }
    }
    for layout in ["multi_process", "in_process"] {
        for q in ["p50", "p99"] {
            number(&b, &format!("turn_us.{layout}.{q}"));
        }
        number(&b, &format!("wall_s.{layout}"));
    }
    for q in ["p50", "p99"] {
        number(&b, &format!("ipc_overhead_us.{q}"));
    }
    for side in ["300", "3000"] {
        assert!(
            b["attach_ms"][side].as_f64().is_some(),
            "attach_ms.{side}: {b}"
        );
    }
    // The default transport alone: no `transports` object.
    assert!(b.get("transports").is_none(), "{b}");
    for f in ["latency.png", "turn.png"] {
        let png = std::fs::read(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert!(png.starts_with(b"\x89PNG"), "{f} is a PNG");
    }
}

#[test]
fn bench_table_names_the_figures() {
    let dir = tempfile::tempdir().unwrap();
    let o = peg(
        &[
            "bench",
            "--games",
            "1",
            "--seed",
            "3",
            "--attach-sides",
            "300",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let t = String::from_utf8_lossy(&o.stdout);
    for w in [
        "1 game (seeds 3..=3)",
        "trajectories equal",
        "evader, multi-process",
        "pursuer, in process",
        "turn, multi-process",
        "overhead",
        "wall, all games",
        "300 x 300",
    ] {
        assert!(t.contains(w), "`{w}` missing from the table:\n{t}");
    }
}

#[test]
fn bench_bad_flags_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    for (args, says) in [
        (&["bench", "--games", "x"][..], "--games"),
        (&["bench", "--games", "0"][..], "--games"),
        (
            &["bench", "--transport", "carrier-pigeon"][..],
            "--transport",
        ),
        (&["bench", "--transport", "uds"][..], "not available yet"),
        (&["bench", "--transport", "both"][..], "not available yet"),
        (&["bench", "--no-such-flag"][..], "--no-such-flag"),
        (
            &["bench", "--dem", "missing.asc", "--games", "1"][..],
            "missing.asc",
        ),
        (
            &["bench", "--preset", "no-such-preset"][..],
            "no-such-preset",
        ),
    ] {
        let o = peg(args, dir.path());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert!(o.stdout.is_empty(), "{args:?}: output on stdout");
    }
}
