//! `peg bench`: decision latency per agent, turn time and overhead, and
//! wall time, multi-process against in process on the same games, over
//! iceoryx2, Unix sockets or both side by side (CONTRACT: the Bench
//! object; `peg_supervisor::bench` does the work).

use crate::output::write_all_atomically;
use crate::scenario_args::ScenarioArgs;
use anyhow::{Result, bail};
use peg_supervisor::Transport as Tr;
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
    /// zenoh over TCP on loopback.
    Zenoh,
    /// iceoryx2 and uds.
    Both,
    /// iceoryx2, uds and zenoh.
    All,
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
    #[arg(long, value_name = "N", default_value_t = 20, allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u64>)]
    pub games: u64,
    /// The transport between the processes: iceoryx2 shared memory, Unix
    /// domain sockets, or both on the same games, side by side.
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
    /// Also play one short game (50 ticks) of the default scenario on an
    /// N x N terrain per side and transport, on new processes, and report
    /// its start-up, attach, decision p50, each process's memory and the
    /// shared memory it holds (e.g. 300,3000,10000).
    #[arg(long, value_name = "N,...", value_delimiter = ',')]
    pub terrain_size: Vec<u32>,
    /// Play every multi-process game on new processes, as `peg run` does
    /// (default: each transport's games on one set of processes that stay,
    /// a next game being a reset; docs/processes.md).
    #[arg(long)]
    pub fresh_processes: bool,
    /// Per-turn decision deadline of the multi-process games.
    #[arg(long, value_name = "N", default_value_t = 2000, allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u64>)]
    pub deadline_ms: u64,
    #[command(flatten)]
    pub layout: crate::layout_args::LayoutArgs,
}

pub fn run(args: BenchArgs) -> Result<ExitCode> {
    if args.games == 0 {
        bail!("--games: must be at least 1");
    }
    if args.deadline_ms == 0 {
        bail!("--deadline-ms: must be at least 1");
    }
    if let Err(e) = bench::sizes::check_sides(&args.terrain_size) {
        bail!("--terrain-size: {e}");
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
    if args.layout.listen.is_some() {
        anyhow::bail!(
            "--listen: peg bench's zenoh games listen on free loopback ports of their own"
        );
    }
    let opts = BenchOptions {
        games: args.games,
        attach_sides: args.attach_sides.clone(),
        transports: match args.transport {
            Transport::Iceoryx2 => vec![Tr::Iceoryx2],
            Transport::Uds => vec![Tr::Uds],
            Transport::Zenoh => vec![Tr::Zenoh],
            Transport::Both => vec![Tr::Iceoryx2, Tr::Uds],
            Transport::All => vec![Tr::Iceoryx2, Tr::Uds, Tr::Zenoh],
        },
        launch: args
            .layout
            .launch(&prefix, Duration::from_millis(args.deadline_ms))?,
        fresh_processes: args.fresh_processes,
        terrain_sides: args.terrain_size.clone(),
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
    let over = match &report.transports {
        Some(t) => t.keys().cloned().collect::<Vec<_>>().join(" and "),
        None => report.transport.clone(),
    };
    let subtitle = format!(
        "{label}, {} games, {} turns, {over}",
        report.games, report.turns
    );
    let draw = |title: &str, x_label: &str, groups: Vec<(String, Vec<f64>)>| {
        let refs: Vec<(&str, &[f64])> = groups
            .iter()
            .map(|(n, v)| (n.as_str(), v.as_slice()))
            .collect();
        peg_viz::chart::latency_histogram(title, &subtitle, x_label, &refs)
    };
    let decisions = t
        .decisions
        .iter()
        .map(|(role, tm)| (role.name().to_string(), bench::samples_us(tm)))
        .collect();
    let mut turns = vec![(
        "turn, in process".to_string(),
        bench::samples_us(&t.turn.in_process),
    )];
    for (tr, turn, overhead) in &t.transports {
        let name = tr.name();
        turns.push((format!("turn, {name}"), bench::samples_us(turn)));
        turns.push((format!("overhead, {name}"), bench::samples_us(overhead)));
    }
    [
        draw(
            "peg bench: decision latency inside the agent (us)",
            "decision time (us)",
            decisions,
        ),
        draw(
            "peg bench: turn time and per-turn overhead (us)",
            "time per turn (us)",
            turns,
        ),
    ]
}

/// The human table.
fn table(b: &BenchReport, label: &str) -> String {
    let mut s = String::new();
    let last = b.seed.wrapping_add(b.games - 1);
    let transports = match &b.transports {
        Some(t) => format!(
            "transports {} (figures below the table: {})",
            t.keys().cloned().collect::<Vec<_>>().join(" and "),
            b.transport
        ),
        None => format!("transport {}", b.transport),
    };
    let _ = writeln!(
        s,
        "peg bench: {label}, {} game{} (seeds {}..={last}), {} turns, {transports}; \
         trajectories equal in every layout",
        b.games,
        if b.games == 1 { "" } else { "s" },
        b.seed,
        b.turns,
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
            "agent attach (its own work, start of attach to terrain view ready, slower agent): {}",
            attach.join(", ")
        );
    }
    if let Some(t) = &b.transports {
        side_by_side(&mut s, t);
    }
    if let Some(sizes) = &b.sizes {
        by_size(&mut s, sizes);
    }
    s
}

/// `--terrain-size`: one line per side and transport.
fn by_size(
    s: &mut String,
    sizes: &std::collections::BTreeMap<
        String,
        std::collections::BTreeMap<String, bench::sizes::SizeBench>,
    >,
) {
    let _ = writeln!(
        s,
        "\nterrain sizes (one 50-tick game each)   terrain  start-up  attach  decision p50    memory RSS/PSS/private (MB)         shm (MB)"
    );
    let mut sides: Vec<&String> = sizes.keys().collect();
    sides.sort_by_key(|k| k.parse::<u64>().unwrap_or(u64::MAX));
    for side in sides {
        for (t, b) in &sizes[side] {
            let dec: Vec<String> = b
                .decision_p50_us
                .iter()
                .map(|(r, v)| format!("{r} {v:.1} us"))
                .collect();
            let mem: Vec<String> = b
                .memory_mb
                .iter()
                .map(|(r, m)| format!("{r} {:.0}/{:.0}/{:.0}", m.rss, m.pss, m.private))
                .collect();
            let shm = b.shm_mb.map_or("-".to_string(), |m| {
                format!("{:.1} mapped, {:.1} resident", m.mapped, m.resident)
            });
            let _ = writeln!(
                s,
                "  {side:>6} x {side:<6} {t:<9} {:>8.0} ms {:>6.1} ms {:>6.1} ms  {}  {}  {shm}",
                b.terrain_ms,
                b.startup_ms,
                b.attach_ms,
                dec.join(", "),
                mem.join(", ")
            );
        }
    }
}

/// The transports' figures side by side, each against iceoryx2.
fn side_by_side(s: &mut String, t: &std::collections::BTreeMap<String, bench::TransportBench>) {
    let names: Vec<&String> = t.keys().collect();
    let _ = write!(s, "\n{:<34}", "transports, same games");
    for n in &names {
        let _ = write!(s, " {n:>10}");
    }
    let _ = writeln!(s, "   ratio to iceoryx2");
    let mut sides: Vec<&String> = t.values().flat_map(|x| x.attach_ms.keys()).collect();
    sides.sort_by_key(|k| k.parse::<u64>().unwrap_or(u64::MAX));
    sides.dedup();
    let row = |f: &dyn Fn(&bench::TransportBench) -> f64| -> Vec<f64> {
        names.iter().map(|n| f(&t[*n])).collect()
    };
    let mut rows = vec![
        (
            "overhead p50 (us)".to_string(),
            row(&|x| x.ipc_overhead_us.p50),
        ),
        (
            "overhead p99 (us)".to_string(),
            row(&|x| x.ipc_overhead_us.p99),
        ),
        ("turn p50 (us)".to_string(), row(&|x| x.turn_us.p50)),
        ("turn p99 (us)".to_string(), row(&|x| x.turn_us.p99)),
        (
            "start-up, new processes (ms)".to_string(),
            row(&|x| x.startup_ms),
        ),
        (
            "next game, kept processes (ms)".to_string(),
            row(&|x| x.next_game_ms.unwrap_or(f64::NAN)),
        ),
        ("wall, all games (s)".to_string(), row(&|x| x.wall_s)),
    ];
    for side in sides {
        let at = |x: &bench::TransportBench| x.attach_ms.get(side).copied().unwrap_or(f64::NAN);
        rows.push((format!("attach {side} x {side} (ms)"), row(&at)));
    }
    let base = names.iter().position(|n| *n == "iceoryx2").unwrap_or(0);
    for (what, values) in &rows {
        let _ = write!(s, "  {what:<32}");
        for v in values {
            let _ = write!(s, " {v:>10.1}");
        }
        let ratios: Vec<String> = names
            .iter()
            .zip(values)
            .enumerate()
            .filter(|(k, _)| *k != base)
            .map(|(_, (n, v))| {
                if values[base] > 0.0 {
                    format!("{n} {:.1}x", v / values[base])
                } else {
                    format!("{n} -")
                }
            })
            .collect();
        let _ = writeln!(s, "   {}", ratios.join(", "));
    }
}
