//! End-to-end: `peg sweep`: the rows do not depend on `--jobs`,
//! a stopped sweep resumes to the same rows (a torn last line included),
//! learning sweeps equal `peg learn`, bad input exits 2 naming the file and
//! line and writes nothing, and `--summary` computes what a hand
//! computation over the CSV gives.

use peg_tests::{peg, stderr, stdout};
use serde_json::Value;
use std::collections::BTreeSet;
use std::path::Path;

use peg_tests::{TINY_SWEEP as SWEEP, TINY_SWEEP_GAME as TINY};

fn setup(sweep: &str) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("tiny.toml"), TINY).unwrap();
    std::fs::write(dir.path().join("sweep.toml"), sweep).unwrap();
    dir
}

fn ok(o: &std::process::Output) -> String {
    assert!(o.status.success(), "{}\n{}", stdout(o), stderr(o));
    stdout(o)
}

/// The rows of a CSV file with the wall-clock columns blanked, as a set,
/// and the header.
fn rows(path: &Path) -> (String, BTreeSet<String>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap().to_string();
    let cols: Vec<&str> = header.split(',').collect();
    let timing: Vec<usize> = cols
        .iter()
        .enumerate()
        .filter(|(_, c)| c.contains(".decision_us."))
        .map(|(i, _)| i)
        .collect();
    let set = lines
        .map(|l| {
            // Our parameter cells may hold quoted commas: split outside quotes.
            let mut cells = Vec::new();
            let (mut cur, mut quoted) = (String::new(), false);
            for ch in l.chars() {
                match ch {
                    '"' => {
                        quoted = !quoted;
                        cur.push(ch);
                    }
                    ',' if !quoted => cells.push(std::mem::take(&mut cur)),
                    c => cur.push(c),
                }
            }
            cells.push(cur);
            assert_eq!(cells.len(), cols.len(), "{l}");
            for &i in &timing {
                cells[i] = String::new();
            }
            cells.join(",")
        })
        .collect();
    (header, set)
}

#[test]
fn rows_do_not_depend_on_jobs_and_resume_is_exact() {
    let dir = setup(SWEEP);
    let d = dir.path();
    let one = ok(&peg(
        &["sweep", "sweep.toml", "--out", "a.csv", "--jobs", "1"],
        d,
    ));
    assert!(one.contains("12 games, 0 already"), "{one}");
    ok(&peg(
        &["sweep", "sweep.toml", "--out", "b.csv", "--jobs", "2"],
        d,
    ));
    let (ha, a) = rows(&d.join("a.csv"));
    let (hb, b) = rows(&d.join("b.csv"));
    assert_eq!(ha, hb);
    assert!(
        ha.starts_with("key,agents.evader.camouflage,agents.pursuer.start,seed,mode,outcome,ticks,evader.path_length,"),
        "{ha}"
    );
    assert!(ha.ends_with(",capture_tick,trajectory_hash"), "{ha}");
    assert_eq!(a.len(), 12);
    assert_eq!(a, b, "same rows whatever --jobs");
    let keys: BTreeSet<&str> = a.iter().map(|r| r.split(',').next().unwrap()).collect();
    assert_eq!(keys.len(), 12);
    assert!(a.iter().any(|r| r.contains("\"[30, 30]\"")), "{a:?}");

    // Nothing left to play.
    let again = ok(&peg(&["sweep", "sweep.toml", "--out", "a.csv"], d));
    assert!(again.contains("all 12 games already"), "{again}");

    // A run stopped after 5 games, in the middle of writing the 6th row.
    let text = std::fs::read_to_string(d.join("a.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let mut cut = lines[..6].join("\n");
    cut.push('\n');
    cut.push_str(&lines[6][..lines[6].len() / 2]);
    std::fs::write(d.join("c.csv"), cut).unwrap();
    let o = peg(&["sweep", "sweep.toml", "--out", "c.csv", "--jobs", "2"], d);
    let out = ok(&o);
    assert!(stderr(&o).contains("torn last line"), "{}", stderr(&o));
    assert!(out.contains("5 already in c.csv; played 7"), "{out}");
    let (hc, c) = rows(&d.join("c.csv"));
    assert_eq!(hc, ha);
    assert_eq!(c, a, "the resumed file has the same rows");
    assert_eq!(
        std::fs::read_to_string(d.join("c.csv"))
            .unwrap()
            .lines()
            .count(),
        13,
        "no duplicate rows"
    );
}

/// Three shards of a sweep, as three hosts would play them, hold every
/// game exactly once, and their files concatenated are the whole sweep's.
#[test]
fn shards_split_the_games_and_concatenate_to_the_whole_sweep() {
    let dir = setup(SWEEP);
    let d = dir.path();
    ok(&peg(&["sweep", "sweep.toml", "--out", "all.csv"], d));
    let (h, all) = rows(&d.join("all.csv"));
    let mut merged = BTreeSet::new();
    let mut sizes = Vec::new();
    for k in 1..=3 {
        let out = format!("s{k}.csv");
        let shard = format!("{k}/3");
        ok(&peg(
            &["sweep", "sweep.toml", "--out", &out, "--shard", &shard],
            d,
        ));
        let (hk, rows_k) = rows(&d.join(&out));
        assert_eq!(hk, h);
        sizes.push(rows_k.len());
        for r in rows_k {
            assert!(merged.insert(r), "a game in two shards");
        }
    }
    assert_eq!(merged, all, "the shards together are the sweep");
    assert_eq!(sizes.iter().sum::<usize>(), 12, "{sizes:?}");
    // The merged file is complete for the whole sweep: nothing to play.
    let mut text = std::fs::read_to_string(d.join("s1.csv")).unwrap();
    for k in 2..=3 {
        let more = std::fs::read_to_string(d.join(format!("s{k}.csv"))).unwrap();
        text.extend(more.lines().skip(1).map(|l| format!("{l}\n")));
    }
    std::fs::write(d.join("merged.csv"), text).unwrap();
    let again = ok(&peg(&["sweep", "sweep.toml", "--out", "merged.csv"], d));
    assert!(again.contains("all 12 games already"), "{again}");
    for bad in ["0/3", "4/3", "2", "a/b"] {
        let o = peg(
            &["sweep", "sweep.toml", "--out", "x.csv", "--shard", bad],
            d,
        );
        assert_eq!(o.status.code(), Some(2), "--shard {bad}");
        assert!(!d.join("x.csv").exists());
    }
}

/// The keys of a results file, in its order.
fn keys_in_order(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    text.lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().to_string())
        .collect()
}

/// `--merge` joins the shards' files into one in the sweep's order, with
/// the rows the output already holds: exit 1 while a shard is missing, a
/// duplicate dropped, two trajectories of one game refused (exit 2, the
/// output untouched), and the merged summary is the whole sweep's.
#[test]
fn merge_joins_shards_in_the_sweeps_order_and_refuses_two_trajectories() {
    let dir = setup(SWEEP);
    let d = dir.path();
    ok(&peg(
        &["sweep", "sweep.toml", "--out", "all.csv", "--jobs", "1"],
        d,
    ));
    for k in 1..=3 {
        let (out, shard) = (format!("s{k}.csv"), format!("{k}/3"));
        ok(&peg(
            &["sweep", "sweep.toml", "--out", &out, "--shard", &shard],
            d,
        ));
    }
    let merge = |parts: &[&str]| {
        let mut a = vec!["sweep", "sweep.toml", "--out", "m.csv", "--merge"];
        a.extend(parts);
        peg(&a, d)
    };
    let o = merge(&["s1.csv", "s2.csv"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("missing"), "{}", stderr(&o));
    let o = merge(&["s3.csv"]);
    assert!(stdout(&o).contains("12 of 12 rows"), "{}", ok(&o));
    assert_eq!(rows(&d.join("m.csv")), rows(&d.join("all.csv")));
    assert_eq!(
        keys_in_order(&d.join("m.csv")),
        keys_in_order(&d.join("all.csv")),
        "in the sweep's order, as one job plays it"
    );
    let merged = std::fs::read(d.join("m.csv")).unwrap();
    let o = merge(&["s1.csv"]);
    let n1 = keys_in_order(&d.join("s1.csv")).len();
    let out = ok(&o);
    assert!(out.contains(&format!(" {n1} duplicate")), "{out}");
    assert_eq!(std::fs::read(d.join("m.csv")).unwrap(), merged);

    // One game's trajectory changed in a copy: a different build played it.
    let text = std::fs::read_to_string(d.join("s2.csv")).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let other = if lines[1].ends_with('0') { "1" } else { "0" };
    lines[1] = format!("{}{other}", &lines[1][..lines[1].len() - 1]);
    std::fs::write(d.join("other-build.csv"), lines.join("\n") + "\n").unwrap();
    let o = merge(&["other-build.csv"]);
    assert_eq!(o.status.code(), Some(2));
    for needle in [
        "two different trajectories",
        "other-build.csv",
        "m.csv",
        "same binary",
    ] {
        assert!(stderr(&o).contains(needle), "{needle}: {}", stderr(&o));
    }
    assert_eq!(std::fs::read(d.join("m.csv")).unwrap(), merged, "untouched");
    // A file that is not there, a file of another sweep.
    let o = merge(&["nowhere.csv"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nowhere.csv"), "{}", stderr(&o));
    std::fs::write(d.join("foreign.csv"), "key,seed,outcome\n1,1,reached\n").unwrap();
    let o = merge(&["foreign.csv"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("foreign.csv"), "{}", stderr(&o));
    assert_eq!(std::fs::read(d.join("m.csv")).unwrap(), merged, "untouched");

    let summary = |file: &str| {
        ok(&peg(
            &[
                "sweep",
                "sweep.toml",
                "--out",
                file,
                "--summary",
                "--no-run",
                "--json",
            ],
            d,
        ))
    };
    assert_eq!(
        peg_tests::summary_without_timings(&summary("m.csv")),
        peg_tests::summary_without_timings(&summary("all.csv"))
    );
}

/// A game whose terrain cannot be played refuses the sweep (exit 2,
/// nothing written), unless `--skip-unplayable`: then it is named and left
/// out, and the others play.
#[test]
fn unplayable_terrains_refuse_the_sweep_or_are_skipped() {
    // A flat 80 x 80 DEM whose regions layer has a no-go wall at x = 40:
    // the destination east of it is cut off from the start, the one west
    // of it is not.
    let asc = |cell: &dyn Fn(usize) -> u8| {
        let mut t = String::from(
            "ncols 80\nnrows 80\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value -9999\n",
        );
        for _ in 0..80 {
            let row: Vec<String> = (0..80).map(|x| cell(x).to_string()).collect();
            t.push_str(&row.join(" "));
            t.push('\n');
        }
        t
    };
    let dir = setup(
        "scenario = \"walled.toml\"\nseeds = [1, 2]\n[grid]\n\"agents.evader.destination\" = [[30, 70], [70, 70]]\n",
    );
    let d = dir.path();
    std::fs::write(d.join("flat.asc"), asc(&|_| 0)).unwrap();
    std::fs::write(d.join("wall.asc"), asc(&|x| if x == 40 { 8 } else { 0 })).unwrap();
    std::fs::write(
        d.join("walled.toml"),
        "base = \"blank\"\nmode = \"pe\"\nmax_ticks = 40\n\
         [terrain]\nwidth = 80\nheight = 80\ndem = \"flat.asc\"\nregions = \"wall.asc\"\n\
         [agents.evader]\nstart = [5, 5]\ndestination = [30, 70]\n\
         [agents.pursuer]\nstart = [20, 60]\n",
    )
    .unwrap();
    let o = peg(&["sweep", "sweep.toml", "--out", "a.csv"], d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("cut off"), "{}", stderr(&o));
    assert!(!d.join("a.csv").exists());
    let o = peg(
        &["sweep", "sweep.toml", "--out", "a.csv", "--skip-unplayable"],
        d,
    );
    let out = ok(&o);
    assert_eq!(stderr(&o).matches("skipped: ").count(), 2, "{}", stderr(&o));
    assert!(out.contains("2 skipped (unplayable terrain)"), "{out}");
    let (_, rows) = rows(&d.join("a.csv"));
    assert_eq!(rows.len(), 2, "{rows:?}");
    assert!(rows.iter().all(|r| r.contains("\"[30, 70]\"")), "{rows:?}");
}

/// Two `peg sweep`s on one results file: the second is refused (exit 2)
/// while the first writes, and the file is left to the first.
#[test]
fn a_second_sweep_on_the_same_file_is_refused_while_the_first_writes() {
    let dir = setup("scenario = \"tiny.toml\"\nseeds = { from = 1, to = 5000 }\n");
    let d = dir.path();
    let mut first = std::process::Command::new(peg_tests::bin("peg"))
        .args(["sweep", "sweep.toml", "--out", "a.csv", "--jobs", "1"])
        .current_dir(d)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .spawn()
        .unwrap();
    let until = std::time::Instant::now() + std::time::Duration::from_secs(60);
    while std::fs::metadata(d.join("a.csv")).map_or(0, |m| m.len()) == 0 {
        assert!(
            std::time::Instant::now() < until,
            "the first sweep never wrote"
        );
        std::thread::sleep(std::time::Duration::from_millis(5));
    }
    let o = peg(&["sweep", "sweep.toml", "--out", "a.csv"], d);
    let still_running = first.try_wait().unwrap().is_none();
    first.kill().unwrap();
    first.wait().unwrap();
    assert!(
        still_running,
        "the first sweep ended before the second started"
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("another peg sweep is writing"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn learning_sweeps_equal_peg_learn() {
    let dir = setup("scenario = \"tiny.toml\"\nmode = \"single\"\nruns = 3\nseeds = [2]\n");
    let d = dir.path();
    ok(&peg(
        &["sweep", "sweep.toml", "--out", "l.csv", "--jobs", "2"],
        d,
    ));
    let text = std::fs::read_to_string(d.join("l.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(&header[..4], ["key", "seed", "run", "mode"]);
    let hash_col = header.iter().position(|c| *c == "trajectory_hash").unwrap();
    let mut got: Vec<(String, String)> = lines
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            assert_eq!(c[3], "single-learn");
            (c[2].to_string(), c[hash_col].to_string())
        })
        .collect();
    got.sort();
    std::fs::write(
        d.join("single.toml"),
        TINY.replacen("mode = \"pe\"", "mode = \"single\"", 1),
    )
    .unwrap();
    let learn = ok(&peg(
        &[
            "learn",
            "single.toml",
            "--runs",
            "3",
            "--seed",
            "2",
            "--json",
        ],
        d,
    ));
    let v: Value = serde_json::from_str(&learn).unwrap();
    let want: Vec<(String, String)> = v["runs"]
        .as_array()
        .unwrap()
        .iter()
        .enumerate()
        .map(|(i, r)| {
            (
                (i + 1).to_string(),
                r["trajectory_hash"].as_str().unwrap().to_string(),
            )
        })
        .collect();
    assert_eq!(got, want, "run by run, the games of peg learn");
}

/// `peg sweep` with `sweep` must exit 2, say every needle, and leave no CSV.
fn refused(sweep: &str, extra: &[&str], needles: &[&str]) {
    let dir = setup(sweep);
    let mut args = vec!["sweep", "sweep.toml", "--out", "r.csv"];
    args.extend_from_slice(extra);
    let o = peg(&args, dir.path());
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{sweep}: {err}");
    for n in needles {
        assert!(err.contains(n), "{sweep}: `{n}` not in: {err}");
    }
    assert!(!err.contains("panicked"), "{err}");
    assert!(!dir.path().join("r.csv").exists(), "{sweep}: no CSV");
}

#[test]
fn bad_input_exits_2_naming_the_line_and_writes_nothing() {
    // An unknown key of the sweep file.
    refused(
        "scenario = \"tiny.toml\"\nsedes = [1]\n",
        &[],
        &["sweep.toml", "line 2", "sedes"],
    );
    // A value the scenario refuses: the key, the value and the line.
    refused(
        "scenario = \"tiny.toml\"\n[grid]\n\"max_ticks\" = [10]\n\"agents.evader.armour\" = [\"low\", \"steel\"]\n",
        &[],
        &[
            "sweep.toml:4:",
            "grid key `agents.evader.armour`, value 2",
            "steel",
        ],
    );
    // An unknown scenario key, found by the scenario parser.
    refused(
        "scenario = \"tiny.toml\"\n\n[grid]\n\"agents.evader.armor\" = [\"low\"]\n",
        &[],
        &["sweep.toml:4:", "armor"],
    );
    // A position the terrain refuses: the game is named.
    refused(
        "scenario = \"tiny.toml\"\n[grid]\n\"agents.pursuer.start\" = [[500, 5]]\n",
        &[],
        &["sweep.toml", "agents.pursuer.start"],
    );
    refused(
        "scenario = \"missing.toml\"\n",
        &[],
        &["sweep.toml:1:", "missing.toml"],
    );
    refused(
        "seeds = { from = 3, to = 1 }\n",
        &[],
        &["sweep.toml:1:", "seeds"],
    );
    refused("scenario = \"tiny.toml\"\n", &["--jobs", "0"], &["--jobs"]);
    refused(
        "scenario = \"tiny.toml\"\n",
        &["--dem", "nope.asc"],
        &["sweep.toml", "nope.asc"],
    );
    refused(
        "scenario = \"tiny.toml\"\n",
        &["--summary", "--no-run"],
        &["--no-run"],
    );
}

#[test]
fn a_csv_of_another_sweep_is_refused_and_kept() {
    let dir = setup("scenario = \"tiny.toml\"\nseeds = [1]\n[grid]\nmax_ticks = [5]\n");
    let d = dir.path();
    ok(&peg(&["sweep", "sweep.toml", "--out", "r.csv"], d));
    let before = std::fs::read(d.join("r.csv")).unwrap();
    std::fs::write(
        d.join("sweep.toml"),
        "scenario = \"tiny.toml\"\nseeds = [1]\n[grid]\n\"intel.evader_period\" = [5]\n",
    )
    .unwrap();
    let o = peg(&["sweep", "sweep.toml", "--out", "r.csv"], d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("another sweep"), "{}", stderr(&o));
    assert_eq!(std::fs::read(d.join("r.csv")).unwrap(), before);
}

fn t95(df: usize) -> f64 {
    [12.7062, 4.3027, 3.1824, 2.7764, 2.5706][df - 1]
}

#[test]
fn summary_matches_a_hand_computation() {
    let dir = setup(
        "scenario = \"tiny.toml\"\nseeds = { from = 1, to = 4 }\n[grid]\n\"agents.pursuer.start\" = [[70, 10], [30, 30]]\n",
    );
    let d = dir.path();
    let o = peg(
        &[
            "sweep",
            "sweep.toml",
            "--out",
            "s.csv",
            "--summary",
            "--json",
        ],
        d,
    );
    let v: Value = serde_json::from_str(&ok(&o)).unwrap();
    assert!(d.join("s.summary.png").exists(), "the chart beside the CSV");
    assert_eq!(v["by"], serde_json::json!(["agents.pursuer.start"]));
    let groups = v["groups"].as_array().unwrap();
    assert_eq!(groups.len(), 2);

    // By hand from the CSV: ticks and captures per pursuer start.
    let text = std::fs::read_to_string(d.join("s.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |c: &str| header.iter().position(|h| *h == c).unwrap();
    for g in groups {
        let start = g["values"][0].as_str().unwrap();
        let quoted = format!("\"{start}\"");
        let mine: Vec<Vec<String>> = text
            .lines()
            .skip(1)
            .filter(|l| l.contains(&quoted))
            .map(|l| {
                l.replace(&quoted, "X")
                    .split(',')
                    .map(String::from)
                    .collect()
            })
            .collect();
        assert_eq!(mine.len(), 4);
        assert_eq!(g["n"], 4);
        // The quoted cell took one column's place, so indices hold.
        let ticks: Vec<f64> = mine
            .iter()
            .map(|r| r[at("ticks")].parse().unwrap())
            .collect();
        let mean = ticks.iter().sum::<f64>() / 4.0;
        let sd = (ticks.iter().map(|t| (t - mean).powi(2)).sum::<f64>() / 3.0).sqrt();
        let half = t95(3) * sd / 2.0;
        let st = g["stats"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["column"] == "ticks")
            .unwrap();
        assert!((st["mean"].as_f64().unwrap() - mean).abs() < 1e-9, "{st}");
        if sd > 0.0 {
            assert!((st["sd"].as_f64().unwrap() - sd).abs() < 1e-9, "{st}");
            let ci = st["ci95"].as_array().unwrap();
            assert!(
                (ci[0].as_f64().unwrap() - (mean - half)).abs() < 1e-9,
                "{st}"
            );
            assert!(
                (ci[1].as_f64().unwrap() - (mean + half)).abs() < 1e-9,
                "{st}"
            );
        }
        let k = mine
            .iter()
            .filter(|r| r[at("outcome")] == "captured")
            .count();
        let rate = g["rates"]
            .as_array()
            .unwrap()
            .iter()
            .find(|r| r["column"] == "outcome=captured")
            .unwrap();
        assert_eq!(rate["k"], k);
        assert_eq!(rate["n"], 4);
        // Wilson interval of k of 4.
        let (n, p, z) = (4.0, k as f64 / 4.0, 1.959_963_984_540_054_f64);
        let c = (p + z * z / (2.0 * n)) / (1.0 + z * z / n);
        let h = z * (p * (1.0 - p) / n + z * z / (4.0 * n * n)).sqrt() / (1.0 + z * z / n);
        let ci = rate["ci95"].as_array().unwrap();
        assert!(
            (ci[0].as_f64().unwrap() - (c - h).max(0.0)).abs() < 1e-9,
            "{rate}"
        );
        assert!(
            (ci[1].as_f64().unwrap() - (c + h).min(1.0)).abs() < 1e-9,
            "{rate}"
        );
    }

    // The table, grouped as asked; nothing is played again.
    let o = peg(
        &[
            "sweep",
            "sweep.toml",
            "--out",
            "s.csv",
            "--summary",
            "--by",
            "mode",
            "--chart",
            "c/s.png",
        ],
        d,
    );
    let table = ok(&o);
    assert!(table.contains("all 8 games already"), "{table}");
    assert!(table.contains("mode=pe (8 rows)"), "{table}");
    assert!(table.contains("outcome=captured"), "{table}");
    assert!(d.join("c/s.png").exists());
    let o = peg(
        &[
            "sweep",
            "sweep.toml",
            "--out",
            "s.csv",
            "--summary",
            "--by",
            "nosuch",
        ],
        d,
    );
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nosuch"), "{}", stderr(&o));
}

/// The games/s figure of `peg sweep`'s last line.
fn games_per_s(out: &str) -> f64 {
    let at = out.find(" games/s").expect("a games/s figure");
    let head = &out[..at];
    let from = head.rfind('(').expect("an opening parenthesis") + 1;
    head[from..].parse().expect("a number")
}

/// The sweep's speed goal: 2 jobs give at least 1.8x the games/s of 1 job.
/// Ignored by default (it wants a quiet machine with 2 free cores):
/// `cargo test --release -p peg-tests --test sweep_cli -- --ignored --nocapture`.
#[test]
#[ignore]
fn throughput_scales_with_jobs() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    std::fs::write(
        d.join("sweep.toml"),
        "preset = \"default\"\nseeds = { from = 1, to = 60 }\n\
         [grid]\n\"agents.evader.camouflage\" = [\"low\", \"high\"]\n",
    )
    .unwrap();
    let one = games_per_s(&ok(&peg(
        &["sweep", "sweep.toml", "--out", "1.csv", "--jobs", "1"],
        d,
    )));
    let two = games_per_s(&ok(&peg(
        &["sweep", "sweep.toml", "--out", "2.csv", "--jobs", "2"],
        d,
    )));
    println!(
        "1 job {one:.2} games/s, 2 jobs {two:.2} games/s: {:.2}x",
        two / one
    );
    assert!(two / one >= 1.8, "{one} -> {two} games/s");
}
