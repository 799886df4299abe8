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
        "trajectories equal in every layout",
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
fn bench_both_transports_side_by_side() {
    let dir = tempfile::tempdir().unwrap();
    // One game and the small terrain's attach keep it quick; the 3000 x
    // 3000 attach is the same code (the default sides, tested above).
    let args = [
        "bench",
        "--games",
        "1",
        "--transport",
        "both",
        "--attach-sides",
        "300",
    ];
    let o = peg(&[&args[..], &["--json"]].concat(), dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let b: Value = serde_json::from_slice(&o.stdout).expect("stdout is JSON");
    // The top level describes the default transport.
    assert_eq!(b["transport"], "iceoryx2", "{b}");
    for t in ["iceoryx2", "uds"] {
        for q in ["p50", "p99"] {
            let v = number(&b, &format!("transports.{t}.ipc_overhead_us.{q}"));
            assert!(v > 0.0, "transports.{t}.ipc_overhead_us.{q}: {b}");
        }
        let v = number(&b, &format!("transports.{t}.attach_ms.300"));
        assert!(v > 0.0, "transports.{t}.attach_ms.300: {b}");
        // The start-up by phase adds up to the start-up (to rounding).
        let phases = [
            "open",
            "spawn_world",
            "spawn_agents",
            "world_ready",
            "attach",
        ];
        let sum: f64 = phases
            .iter()
            .map(|p| number(&b, &format!("transports.{t}.startup_phases_ms.{p}")))
            .sum();
        let startup = number(&b, &format!("transports.{t}.startup_ms"));
        assert!(
            startup > 0.0 && (sum - startup).abs() < 1e-6 * startup.max(1.0),
            "{t}: {b}"
        );
        let world = number(&b, &format!("transports.{t}.startup_phases_ms.spawn_world"));
        assert_eq!(
            world > 0.0,
            t == "iceoryx2",
            "only iceoryx2 has a world: {b}"
        );
    }
    assert_eq!(
        b["ipc_overhead_us"], b["transports"]["iceoryx2"]["ipc_overhead_us"],
        "{b}"
    );
    assert_eq!(
        b["attach_ms"], b["transports"]["iceoryx2"]["attach_ms"],
        "{b}"
    );

    let o = peg(&args, dir.path());
    assert!(o.status.success(), "{}", stderr(&o));
    let t = String::from_utf8_lossy(&o.stdout);
    for w in [
        "transports iceoryx2 and uds",
        "ratio to iceoryx2",
        "overhead p50 (us)",
        "attach 300 x 300 (ms)",
        "uds ",
    ] {
        assert!(t.contains(w), "`{w}` missing from the table:\n{t}");
    }

    // uds alone: the top level describes it, no `transports`.
    let o = peg(
        &[
            "bench",
            "--games",
            "1",
            "--transport",
            "uds",
            "--attach-sides",
            "300",
            "--json",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let b: Value = serde_json::from_slice(&o.stdout).expect("stdout is JSON");
    assert_eq!(b["transport"], "uds", "{b}");
    assert!(b.get("transports").is_none(), "{b}");
    assert!(number(&b, "ipc_overhead_us.p50") > 0.0, "{b}");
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
        (&["bench", "--no-such-flag"][..], "--no-such-flag"),
        (
            &["bench", "--dem", "missing.asc", "--games", "1"][..],
            "missing.asc",
        ),
        (
            &["bench", "--preset", "no-such-preset"][..],
            "no-such-preset",
        ),
        (&["bench", "--terrain-size", "0"][..], "--terrain-size"),
        (&["bench", "--terrain-size", "300,x"][..], "--terrain-size"),
        (&["bench", "--terrain-size", "20000"][..], "300 to 16384"),
        (&["bench", "--terrain-size", "64"][..], "300 to 16384"),
    ] {
        let o = peg(args, dir.path());
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert!(o.stdout.is_empty(), "{args:?}: output on stdout");
    }
}

#[test]
fn bench_by_terrain_size_reports_each_process_and_the_shared_memory() {
    let dir = tempfile::tempdir().unwrap();
    let o = peg(
        &[
            "bench",
            "--games",
            "1",
            "--json",
            "--attach-sides",
            "300",
            "--terrain-size",
            "300,1200",
            "--transport",
            "both",
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let b: Value = serde_json::from_slice(&o.stdout).expect("stdout is JSON");
    let mut mapped = Vec::new();
    for side in ["300", "1200"] {
        for t in ["iceoryx2", "uds"] {
            let x = &b["sizes"][side][t];
            for f in ["terrain_ms", "startup_ms", "attach_ms"] {
                assert!(
                    x[f].as_f64().is_some_and(|v| v > 0.0),
                    "{side} {t} {f}: {b}"
                );
            }
            for role in ["evader", "pursuer"] {
                assert!(number(x, &format!("decision_p50_us.{role}")) > 0.0, "{b}");
            }
            let procs: &[&str] = if t == "uds" {
                &["supervisor", "evader", "pursuer"]
            } else {
                &["supervisor", "world", "evader", "pursuer"]
            };
            for p in procs {
                for q in ["rss", "pss", "private"] {
                    assert!(
                        number(x, &format!("memory_mb.{p}.{q}")) > 0.0,
                        "{side} {t} {p}.{q}: {b}"
                    );
                }
            }
            assert_eq!(x["shm_mb"].is_object(), t == "iceoryx2", "{b}");
        }
        mapped.push(number(&b["sizes"][side]["iceoryx2"], "shm_mb.mapped"));
    }
    // The shared memory follows the terrain: 16 times the cells, more of it.
    assert!(mapped[1] > mapped[0], "{mapped:?}");
}
