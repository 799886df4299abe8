use super::*;
use peg_world::Mode;
use peg_world::scenario::AgentRole;
use std::collections::HashSet;
use std::path::Path;

fn parse(text: &str) -> Result<Sweep, SweepError> {
    Sweep::parse(text, "sweep.toml", Path::new("."), None)
}

#[test]
fn grid_expands_first_key_outermost() {
    let s = parse(
        r#"
preset = "sim10"
seeds = { from = 1, to = 3 }
[grid]
"agents.evader.camouflage" = ["low", "high"]
"learning.violation_weight" = [1.0, 2.0]
"#,
    )
    .unwrap();
    assert_eq!(
        s.params,
        ["agents.evader.camouflage", "learning.violation_weight"]
    );
    assert_eq!(s.points.len(), 4);
    assert_eq!(s.points[1].cells, ["low", "2.0"]);
    assert_eq!(s.points[2].cells, ["high", "1.0"]);
    let games = s.games();
    assert_eq!(games.len(), 12);
    let keys: HashSet<&String> = games.iter().flat_map(|g| &g.keys).collect();
    assert_eq!(keys.len(), 12, "keys are distinct");
    assert_eq!(
        s.scenario(&games[3]).agents.evader.unwrap().camouflage,
        peg_world::Level::Low
    );
    assert_eq!(s.scenario(&games[11]).learning.violation_weight, 2.0);
    assert_eq!(s.scenario(&games[11]).seed, 3);
    // Keys are stable: the same text gives the same keys.
    let again = parse(
        "preset = \"sim10\"\nseeds = { from = 1, to = 3 }\n[grid]\n\"agents.evader.camouflage\" = [\"low\", \"high\"]\n\"learning.violation_weight\" = [1.0, 2.0]\n",
    )
    .unwrap();
    assert_eq!(again.games()[5].keys, games[5].keys);
    let h = s.header();
    assert_eq!(
        &h[..5],
        [
            "key",
            "agents.evader.camouflage",
            "learning.violation_weight",
            "seed",
            "mode"
        ]
    );
    assert!(h.contains(&"pursuer.decision_us.p50".to_string()));
}

#[test]
fn unquoted_dotted_keys_and_lists() {
    let s = parse(
        r#"
seeds = [4, 2]
[grid]
agents.pursuer.start = [[250, 220], [150, 150]]
mode = ["pe", "single"]
[[list]]
"max_ticks" = 10
[[list]]
"max_ticks" = 20
"decision.wetting" = false
"#,
    )
    .unwrap();
    assert_eq!(
        s.params,
        [
            "agents.pursuer.start",
            "mode",
            "max_ticks",
            "decision.wetting"
        ]
    );
    assert_eq!(s.points.len(), 8);
    assert_eq!(s.points[0].cells, ["[250, 220]", "pe", "10", ""]);
    assert_eq!(s.points[7].cells, ["[150, 150]", "single", "20", "false"]);
    assert_eq!(
        s.roles,
        [AgentRole::Rover, AgentRole::Evader, AgentRole::Pursuer]
    );
    assert_eq!(s.header().iter().filter(|c| *c == "mode").count(), 1);
    assert_eq!(s.seeds, [4, 2]);
}

fn err(text: &str) -> String {
    parse(text).unwrap_err().to_string()
}

#[test]
fn bad_values_name_the_line_and_the_key() {
    let e = err("preset = \"sim10\"\n[grid]\n\"agents.evader.camouflage\" = [\"low\", \"hgih\"]\n");
    assert!(
        e.starts_with("sweep.toml:3: grid key `agents.evader.camouflage`, value 2"),
        "{e}"
    );
    assert!(e.contains("hgih"), "{e}");
    let e = err("[grid]\n\"agents.evader.armor\" = [\"low\"]\n");
    assert!(e.starts_with("sweep.toml:2:"), "{e}");
    assert!(e.contains("armor"), "{e}");
    let e = err("seedz = 3\n");
    assert!(e.contains("seedz") && e.contains("line 1"), "{e}");
    assert!(!e.contains("[set]"), "no table, no hint: {e}");
    // A scenario's table at the top: the message says where its keys go.
    let e = err("preset = \"sim5\"\n[learning]\nalpha = 0.2\n");
    assert!(e.contains("`learning`") && e.contains("line 2"), "{e}");
    assert!(e.contains("[set] \"learning.alpha\" = ..."), "{e}");
    let e = err("\n\nseeds = { from = 5, to = 1 }\n");
    assert!(e.starts_with("sweep.toml:3: `seeds`"), "{e}");
    let e = err("[grid]\nmax_ticks = 5\n");
    assert!(e.contains("expected a list"), "{e}");
    let e = err("[grid]\nseed = [1, 2]\n");
    assert!(e.contains("`seeds`"), "{e}");
    let e = err("[grid]\nmax_ticks = [5, 5]\n");
    assert!(e.contains("twice"), "{e}");
    let e = err("preset = \"sim99\"\n");
    assert!(e.starts_with("sweep.toml:1: `preset`"), "{e}");
    let e = err("runs = 0\n");
    assert!(e.contains("`runs`"), "{e}");
    let e = err("[set]\nmax_ticks = 0\n");
    assert!(e.starts_with("sweep.toml:2: [set] key `max_ticks`"), "{e}");
    let e = err("[grid]\n\"max_ticks\" = [1]\n\"max_ticks.x\" = [1]\n");
    assert!(e.contains("not a table"), "{e}");
}

#[test]
fn runs_make_learning_rows() {
    let s = parse("runs = 3\nseeds = [1, 2]\n[set]\nmode = \"single\"\n").unwrap();
    let g = s.games();
    assert_eq!(g.len(), 2);
    assert_eq!(g[0].keys.len(), 3);
    assert_eq!(s.scenario(&g[0]).mode, Mode::SingleLearn);
    assert!(s.header().contains(&"run".to_string()));
}

#[test]
fn torn_last_lines_are_dropped() {
    let dir = tempdir();
    let path = dir.join("r.csv");
    let header: Vec<String> = ["key", "a", "seed", "mode", "ticks"]
        .map(String::from)
        .to_vec();
    let rows = vec![
        ["k1", "x,y", "1", "pe", "3"].map(String::from).to_vec(),
        ["k2", "z", "2", "pe", "4"].map(String::from).to_vec(),
    ];
    let mut bytes = encode_rows(std::slice::from_ref(&header));
    bytes.extend(encode_rows(&rows));
    bytes.extend(b"k3,z,3,p");
    std::fs::write(&path, &bytes).unwrap();
    let ex = read_csv(&path, &header).unwrap();
    assert!(ex.torn);
    assert_eq!(ex.rows.len(), 2);
    assert!(ex.keys.contains("k1") && ex.keys.contains("k2"));
    let mut out = CsvOut::open(&path, &header, &ex).unwrap();
    out.append(&[["k3", "z", "3", "pe", "5"].map(String::from).to_vec()])
        .unwrap();
    let ex = read_csv(&path, &header).unwrap();
    assert!(!ex.torn);
    assert_eq!(ex.rows.len(), 3);
    assert_eq!(&ex.rows[2][4], "5");
    // While it is open, nobody else may write it (`peg sweep` twice).
    let busy = CsvOut::open(&path, &header, &ex)
        .err()
        .map(|e| e.to_string());
    assert!(busy.is_some_and(|e| e.contains("another peg sweep")));
    drop(out);
    // Another sweep's file is refused.
    let other: Vec<String> = ["key", "b", "seed", "mode", "ticks"]
        .map(String::from)
        .to_vec();
    let e = read_csv(&path, &other).unwrap_err().to_string();
    assert!(e.contains("another sweep") && e.contains("column 2"), "{e}");
    // A torn header: the file starts over.
    std::fs::write(&path, b"key,a,se").unwrap();
    let ex = read_csv(&path, &header).unwrap();
    assert!(!ex.has_header);
    CsvOut::open(&path, &header, &ex).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), encode_rows(&[header]));
    let _ = std::fs::remove_dir_all(dir);
}

fn tempdir() -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!(
        "peg-sweep-test-{}-{:?}",
        std::process::id(),
        std::thread::current().id()
    ));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn parallel_runs_every_item_once() {
    let items: Vec<u64> = (0..100).collect();
    let mut seen = vec![0u32; 100];
    run_parallel(
        &items,
        3,
        |x| x * 2,
        |i, r| {
            assert_eq!(r, items[i] * 2);
            seen[i] += 1;
            true
        },
    );
    assert!(seen.iter().all(|n| *n == 1));
    let mut n = 0;
    run_parallel(
        &items,
        2,
        |x| *x,
        |_, _| {
            n += 1;
            n < 5
        },
    );
    assert_eq!(n, 5);
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(200))]
    #[test]
    fn parser_never_panics(text in "[\\[\\]a-z=\".,0-9 \n{}_-]{0,80}") {
        let _ = parse(&text);
    }

    #[test]
    fn parser_never_panics_on_grid_values(
        key in "(agents\\.(evader|pursuer|rover)\\.(armour|start|camouflage|x)|max_ticks|mode|fis\\.points|a\\.b)",
        vals in proptest::collection::vec("(\"low\"|\"high\"|-?[0-9]{1,3}|\\[[0-9]{1,3}, ?[0-9]{1,3}\\]|true|1\\.5|\"pe\")", 1..4),
    ) {
        let text = format!("[grid]\n\"{key}\" = [{}]\n", vals.join(", "));
        let _ = parse(&text);
    }
}
