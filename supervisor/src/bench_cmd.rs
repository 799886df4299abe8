//! `peg bench`: decision latency per agent, turn time and overhead, and
//! wall time, multi-process against in process on the same games
//! (CONTRACT: the Bench object; `peg_supervisor::bench` does the work).

use crate::output::write_all_atomically;
use crate::scenario_args::ScenarioArgs;
use anyhow::{Result, bail};
use peg_supervisor::bench::{self, BenchError, BenchOptions, BenchReport, BenchTimings};
use peg_world::Mode;
use std::fmt::Write as _;
use std::io::IsTerminal;
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Transport {
    Iceoryx2,
    Uds,
    Both,
}

#[derive(Debug, clap::Args)]
pub struct BenchArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Game mode (overrides the scenario's).
    #[arg(long, value_name = "MODE")]
    pub mode: Option<Mode>,
    /// Games to play in each layout, on seeds SEED, SEED+1, ... (20 games of
    /// the default scenario are about 7000 turns: a p99 from 70 turns).
    #[arg(long, value_name = "N", default_value_t = 20)]
    pub games: u64,
    /// The transport between the processes. Only iceoryx2 (shared memory)
    /// is available so far.
    #[arg(long, value_enum, default_value = "iceoryx2")]
    pub transport: Transport,
    /// Print the Bench object as JSON instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Folder for latency.png (decision times per agent) and turn.png (turn
    /// times and overhead), histograms.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Terrain sides of the attach-time measurement (CONTRACT: 300,3000).
    #[arg(
        long,
        value_name = "N,N",
        value_delimiter = ',',
        default_value = "300,3000",
        hide = true
    )]
    pub attach_sides: Vec<u32>,
    /// Per-turn decision deadline of the multi-process games.
    #[arg(long, value_name = "N", default_value_t = 2000)]
    pub deadline_ms: u64,
    #[command(flatten)]
    pub layout: crate::layout_args::LayoutArgs,
}

pub fn run(args: BenchArgs) -> Result<ExitCode> {
    if args.transport != Transport::Iceoryx2 {
        bail!(
            "--transport {}: not available yet; only iceoryx2 (shared memory) is implemented",
            if args.transport == Transport::Uds {
                "uds"
            } else {
                "both"
            }
        );
    }
    if args.games == 0 {
        bail!("--games: must be at least 1");
    }
    if args.deadline_ms == 0 {
        bail!("--deadline-ms: must be at least 1");
    }
    let r = args.scenario.resolve(args.mode)?;
    if args.scenario.print_scenario {
        print!("{}", r.scenario.to_toml());
        return Ok(ExitCode::SUCCESS);
    }
    // Bad input exits 2 before any process starts: the first game's
    // terrain, positions and fuzzy systems.
    let terrain = peg_world::build_terrain(&r.scenario, &r.label)?;
    peg_supervisor::InProcess::new(&r.scenario, terrain.view(), &r.label)?;
    drop(terrain);

    peg_ipc::install_stop_signals();
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    let prefix = format!(
        "bench-{}-{}",
        std::process::id(),
        t.as_micros() % 1_000_000_000
    );
    let opts = BenchOptions {
        games: args.games,
        attach_sides: args.attach_sides.clone(),
        launch: args
            .layout
            .launch(&prefix, Duration::from_millis(args.deadline_ms))?,
    };
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(bench::steps(&opts));
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{spinner} [{elapsed_precise}] {bar:30} {pos}/{len} {msg}",
        ) {
            b.set_style(style);
        }
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut first = true;
    let mut progress = |msg: &str| {
        if !first {
            bar.inc(1);
        }
        first = false;
        bar.set_message(msg.to_string());
    };
    let outcome = bench::run(&r.scenario, &r.label, &opts, &mut progress);
    bar.finish_and_clear();
    let (report, timings) = match outcome {
        Ok(x) => x,
        Err(e @ BenchError::Differs { .. }) => {
            eprintln!("peg bench: {e}");
            return Ok(ExitCode::FAILURE);
        }
        Err(BenchError::Process(peg_supervisor::processes::ProcessError::Interrupted)) => {
            eprintln!("peg bench: interrupted; the running game was stopped and cleaned up");
            return Ok(ExitCode::from(130));
        }
        Err(e) => return Err(e.into()),
    };

    if let Some(dir) = &args.out {
        let [latency, turn] = pictures(&report, &timings, &r.label);
        let latency = peg_viz::encode_png(&latency)?;
        let turn = peg_viz::encode_png(&turn)?;
        write_all_atomically(dir, &[("latency.png", &latency), ("turn.png", &turn)])?;
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        print!("{}", table(&report, &r.label));
        if let Some(dir) = &args.out {
            println!(
                "wrote {} and {}",
                dir.join("latency.png").display(),
                dir.join("turn.png").display()
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// `latency.png`: every agent's decision times (multi-process, inside the
/// agent); `turn.png`: the turn times of both layouts and the overhead.
fn pictures(report: &BenchReport, t: &BenchTimings, label: &str) -> [image::RgbImage; 2] {
    let subtitle = format!(
        "{label}, {} games, {} turns, {}",
        report.games, report.turns, report.transport
    );
    let draw = |title: &str, groups: Vec<(String, Vec<f64>)>| {
        let refs: Vec<(&str, &[f64])> = groups
            .iter()
            .map(|(n, v)| (n.as_str(), v.as_slice()))
            .collect();
        peg_viz::chart::latency_histogram(title, &subtitle, &refs)
    };
    let decisions = t
        .decisions
        .iter()
        .map(|(role, tm)| (role.name().to_string(), bench::samples_us(tm)))
        .collect();
    let turns = vec![
        (
            "turn, multi-process".to_string(),
            bench::samples_us(&t.turn.multi_process),
        ),
        (
            "turn, in process".to_string(),
            bench::samples_us(&t.turn.in_process),
        ),
        ("overhead".to_string(), bench::samples_us(&t.overhead)),
    ];
    [
        draw(
            "peg bench: decision latency inside the agent (us)",
            decisions,
        ),
        draw("peg bench: turn time and per-turn overhead (us)", turns),
    ]
}

/// The human table.
fn table(b: &BenchReport, label: &str) -> String {
    let mut s = String::new();
    let last = b.seed.wrapping_add(b.games - 1);
    let _ = writeln!(
        s,
        "peg bench: {label}, {} game{} (seeds {}..={last}), {} turns, transport {}; \
         trajectories equal in both layouts",
        b.games,
        if b.games == 1 { "" } else { "s" },
        b.seed,
        b.turns,
        b.transport
    );
    let _ = writeln!(
        s,
        "\n{:<34} {:>9} {:>9} {:>9} {:>10}",
        "decision, inside the agent (us)", "p50", "p90", "p99", "max"
    );
    for (role, a) in &b.agents {
        for (layout, d) in [
            ("multi-process", a.decision_us),
            ("in process", a.decision_us_in_process),
        ] {
            let _ = writeln!(
                s,
                "  {:<32} {:>9.1} {:>9.1} {:>9.1} {:>10.1}",
                format!("{role}, {layout}"),
                d.p50,
                d.p90,
                d.p99,
                d.max
            );
        }
    }
    let _ = writeln!(s, "\n{:<34} {:>9} {:>9}", "per turn (us)", "p50", "p99");
    for (what, p) in [
        ("turn, multi-process", b.turn_us.multi_process),
        ("turn, in process", b.turn_us.in_process),
        ("overhead (turn - slower decision)", b.ipc_overhead_us),
    ] {
        let _ = writeln!(s, "  {what:<32} {:>9.1} {:>9.1}", p.p50, p.p99);
    }
    let ratio = |a: f64, b: f64| if b > 0.0 { a / b } else { f64::NAN };
    let _ = writeln!(
        s,
        "\nwall, all games: multi-process {:.3} s, in process {:.3} s ({:.1}x; {:.1} ms a game against {:.1} ms)",
        b.wall_s.multi_process,
        b.wall_s.in_process,
        ratio(b.wall_s.multi_process, b.wall_s.in_process),
        b.wall_s.multi_process * 1e3 / b.games as f64,
        b.wall_s.in_process * 1e3 / b.games as f64
    );
    let attach: Vec<String> = b
        .attach_ms
        .iter()
        .map(|(side, ms)| format!("{side} x {side} {ms:.1} ms"))
        .collect();
    if !attach.is_empty() {
        let _ = writeln!(
            s,
            "agent attach (start to terrain in hand, slower agent): {}",
            attach.join(", ")
        );
    }
    s
}
