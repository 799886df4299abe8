//! End-to-end: `peg run --snapshot TICK --out DIR` writes a picture of
//! every agent's mental maps at that tick (`snapshot-TICK-ROLE.png`)
//! beside the other output files; `--snapshot` without `--out` is bad
//! input (exit 2, nothing written); a tick past the game's end is noted
//! on stderr and gets no picture.

use peg_tests::{peg, stderr};
use std::path::Path;
use std::process::Output;

/// Distinct colours of a decoded PNG.
fn colours(path: &Path) -> (u32, u32, usize) {
    let img = image::open(path)
        .unwrap_or_else(|e| panic!("{} does not decode: {e}", path.display()))
        .to_rgb8();
    let mut px: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
    px.sort_unstable();
    px.dedup();
    (img.width(), img.height(), px.len())
}

#[test]
fn snapshot_writes_a_readable_picture_next_to_the_result() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let out_s = out.to_str().unwrap();
    let o = peg(
        &[
            "run",
            "--preset",
            "default",
            "--mode",
            "single",
            "--snapshot",
            "5",
            "--out",
            out_s,
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    for f in ["result.json", "replay.jsonl", "map.png"] {
        assert!(out.join(f).exists(), "{f} is written too");
    }
    let png = out.join("snapshot-5-rover.png");
    assert!(png.exists(), "{}", String::from_utf8_lossy(&o.stdout));
    let (w, h, n) = colours(&png);
    assert!(w >= 1200 && h >= 600, "{w} x {h}");
    assert!(n > 100, "only {n} colours: the maps are not drawn");
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("snapshot-5-rover.png"), "{stdout}");

    // Same game, same picture, byte for byte.
    let again = dir.path().join("again");
    let o = peg(
        &[
            "run",
            "--preset",
            "default",
            "--mode",
            "single",
            "--snapshot",
            "5",
            "--out",
            again.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        std::fs::read(&png).unwrap(),
        std::fs::read(again.join("snapshot-5-rover.png")).unwrap()
    );
}

#[test]
fn snapshot_in_a_pursuit_game_pictures_both_agents_and_notes_missing_ticks() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    let o = peg(
        &[
            "run",
            "--preset",
            "default",
            "--mode",
            "pe",
            "--snapshot",
            "4",
            "--snapshot",
            "1",
            "--snapshot",
            "1",
            "--snapshot",
            "1000000",
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
    );
    check_pe(&o, &out);
}

fn check_pe(o: &Output, out: &Path) {
    assert!(o.status.success(), "{}", stderr(o));
    for t in [1, 4] {
        for role in ["evader", "pursuer"] {
            let f = out.join(format!("snapshot-{t}-{role}.png"));
            assert!(f.exists(), "{}", f.display());
            let (_, _, n) = colours(&f);
            assert!(n > 100, "{}: {n} colours", f.display());
        }
    }
    assert!(!out.join("snapshot-1000000-evader.png").exists());
    let e = stderr(o);
    assert!(e.contains("--snapshot 1000000"), "{e}");
}

#[test]
fn snapshot_without_out_is_bad_input() {
    let dir = tempfile::tempdir().unwrap();
    let o = peg(
        &[
            "run",
            "--preset",
            "default",
            "--mode",
            "single",
            "--snapshot",
            "5",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    let e = stderr(&o);
    assert!(e.contains("--snapshot") && e.contains("--out"), "{e}");
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "nothing written"
    );

    let out = dir.path().join("out");
    let o = peg(
        &[
            "run",
            "--preset",
            "default",
            "--mode",
            "single",
            "--snapshot",
            "0",
            "--out",
            out.to_str().unwrap(),
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--snapshot"), "{}", stderr(&o));
    assert!(!out.exists(), "nothing written for bad input");
}
