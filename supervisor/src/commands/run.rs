//! `peg run`: one game (CONTRACT, "Commands").
//!
//! Every mode plays one process per role (`docs/processes.md`) unless
//! `--in-process` is given or `--snapshot` asks for the agents' mental
//! maps, which only an agent inside `peg` can hand over. Learning modes
//! load and save value files with `--values` here, in both layouts (agent
//! processes get their start values from `peg` and send back their learned
//! ones). Everything the game needs is built and checked before the first
//! tick, so bad input exits 2 with no output files; `--out` files are
//! encoded in memory and written together after the game.

use crate::output::write_all_atomically;
use crate::scenario_args::ScenarioArgs;
use anyhow::{Context, Result, bail};
use peg_supervisor::game::{self, GameOptions, GameReport};
use peg_supervisor::learning;
use peg_supervisor::result::GameResult;
use peg_supervisor::snapshot::{self, SnapshotObserver};
use peg_viz::Marker;
use peg_world::{Mode, Scenario, Terrain};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Duration;

#[derive(Debug, clap::Args)]
pub struct RunArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Game mode: single, single-learn, pe or pe-learn (overrides the scenario's).
    #[arg(long, value_name = "MODE")]
    pub mode: Option<Mode>,
    /// Run every agent inside this process (default: one process per role,
    /// over shared memory, with the same result; --snapshot always runs in
    /// process).
    #[arg(long)]
    pub in_process: bool,
    #[command(flatten)]
    pub layout: crate::layout_args::LayoutArgs,
    /// The transport between the processes: iceoryx2 shared memory (the
    /// default), Unix domain sockets (uds: no world process; restarts
    /// and `peg ctl` alike; same result) or zenoh over TCP (zenoh: as uds,
    /// agents may be on other hosts; --listen, docs/processes.md).
    #[arg(long, value_enum, value_name = "TRANSPORT")]
    pub transport: Option<RunTransport>,
    /// Keep a warm spare process per agent, started ahead, that takes the
    /// seat over when the agent's process dies or hangs: a restart without
    /// a process start (iceoryx2 only; docs/processes.md, "Warm spares").
    #[arg(long)]
    pub warm_spares: bool,
    /// With --transport zenoh: start no process for ROLE's agent
    /// (repeatable); a process on another host takes the seat (`peg-agent
    /// --game ID --role ROLE --transport zenoh --connect ENDPOINT
    /// --keep-seat`, printed when the game starts), and that host starts
    /// it again after a fault (docs/processes.md, "Remote seats").
    #[arg(long, value_name = "ROLE")]
    pub remote: Vec<peg_world::scenario::AgentRole>,
    /// How long a remote seat waits for its process, at the start and
    /// after each fault.
    #[arg(long, value_name = "MS", default_value_t = 60_000, allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u64>)]
    pub seat_wait_ms: u64,
    /// Folder for result.json, replay.jsonl and map.png.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the result object as JSON instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Learning modes: load the learners' value files from DIR (when they
    /// exist) and save them there after the game.
    #[arg(long, value_name = "DIR")]
    pub values: Option<PathBuf>,
    /// With --values: start from new random values even if files exist
    /// (they are replaced after the game).
    #[arg(long, requires = "values")]
    pub fresh: bool,
    /// Sleep this long between ticks, for watching a game.
    #[arg(long, value_name = "N", default_value_t = 0, allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u64>)]
    pub turn_delay_ms: u64,
    /// Per-turn decision deadline. In process a decision cannot be cut
    /// short: slower ones are logged, the move still counts.
    #[arg(long, value_name = "N", default_value_t = 2000, allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u64>)]
    pub deadline_ms: u64,
    /// The game id (names the shared-memory services and the control channel); a fresh one when absent.
    #[arg(long, value_name = "ID")]
    pub game: Option<String>,
    /// Write snapshot-TICK-ROLE.png into --out: every agent's mental maps
    /// at tick TICK (1 for the first; repeatable). An agent pausing at TICK
    /// shows its latest decision before it. The game then runs in process
    /// (the mental maps live in the agents).
    #[arg(long, value_name = "TICK", allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u32>)]
    pub snapshot: Vec<u32>,
    /// Add `reference` to the result: each agent's full-knowledge shortest
    /// and safest paths (as `peg plan`, docs/plan.md).
    #[arg(long)]
    pub reference: bool,
    /// Draw the game live in the terminal (in process; slow it down with
    /// --turn-delay-ms); q, Esc or Ctrl-C stops it (exit 130).
    #[arg(long)]
    pub watch: bool,
}

/// `--transport` of `peg run`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RunTransport {
    Iceoryx2,
    Uds,
    /// zenoh over TCP: agents on this host or others (--listen).
    Zenoh,
}

pub fn run(args: RunArgs) -> Result<ExitCode> {
    let r = args.scenario.resolve(args.mode)?;
    let scenario = r.scenario;
    if args.scenario.print_scenario {
        print!("{}", scenario.to_toml());
        return Ok(ExitCode::SUCCESS);
    }
    check_args(&args, &scenario)?;
    let transport = crate::layout_args::transport(args.transport);
    let game_id = crate::layout_args::game_id(args.game.as_deref())?;
    let remote = remote_seats(&args, &scenario)?;

    // Everything that can be wrong with the input is found here, before
    // the first tick: terrain, positions, fuzzy systems.
    let (terrain, digest, opts) = prepare(&args, &scenario, &r.label, game_id)?;
    let mut snapshots = SnapshotObserver::new(&args.snapshot, &scenario);
    // Snapshots are read from the agents' memory, so those games stay in process.
    // The live view (--watch) watches the in-process host.
    let multi = !args.in_process && args.snapshot.is_empty() && !args.watch;
    let mut watch = start_watch(args.watch, &terrain, &scenario, &r.label)?;
    let mut report = if multi {
        // The fuzzy systems are checked here too, so bad input exits 2
        // before any process starts.
        peg_supervisor::InProcess::new(&scenario, terrain.view(), &r.label)?;
        match crate::layout_args::play(
            &scenario,
            &terrain,
            &r.label,
            &opts,
            &args.layout,
            transport,
            &crate::layout_args::SeatOptions {
                warm_spares: args.warm_spares,
                remote,
            },
        )? {
            Some(report) => report,
            None => return Ok(ExitCode::from(130)),
        }
    } else {
        let mut both = crate::watch::Both(&mut snapshots, &mut watch);
        game::play(&scenario, &terrain, &r.label, &opts, &mut both)?
    };
    watch.finish();
    if args.reference {
        report.result.reference = Some(
            peg_supervisor::reference::game_references(&scenario, terrain.view())
                .with_context(|| r.label.clone())?,
        );
    }

    if let Some(dir) = &args.values {
        learning::save(&scenario, &digest, dir, &report.learners)?;
    }
    let result_json = serde_json::to_string_pretty(&report.result)? + "\n";
    let snapshot_names = match &args.out {
        Some(out) => write_out(
            out,
            &scenario,
            &terrain,
            &r.label,
            &report,
            &snapshots,
            &result_json,
        )?,
        None => Vec::new(),
    };
    print_report(
        args.json,
        args.out.as_deref(),
        &r.label,
        &report.result,
        &result_json,
        &snapshot_names,
    );
    Ok(ExitCode::SUCCESS)
}

/// The checks of the arguments against each other and the scenario, before
/// anything is built.
fn check_args(args: &RunArgs, scenario: &Scenario) -> Result<()> {
    if args.values.is_some() && !scenario.mode.learns() {
        bail!(
            "--values: value files belong to the learning modes (single-learn, pe-learn), \
             and mode `{}` does not learn",
            scenario.mode.name()
        );
    }
    if !args.snapshot.is_empty() && args.out.is_none() {
        bail!("--snapshot: needs --out DIR, the folder the pictures are written to");
    }
    if args.snapshot.contains(&0) {
        bail!("--snapshot: ticks count from 1 (the first tick); 0 is not a tick");
    }
    if args.deadline_ms == 0 {
        bail!("--deadline-ms: must be at least 1");
    }
    let in_process = args.in_process || !args.snapshot.is_empty() || args.watch;
    let stream = matches!(
        args.transport,
        Some(RunTransport::Uds | RunTransport::Zenoh)
    );
    let name = if args.transport == Some(RunTransport::Zenoh) {
        "zenoh"
    } else {
        "uds"
    };
    if args.warm_spares && (stream || in_process) {
        bail!(
            "--warm-spares: spares wait beside agent processes over iceoryx2; --transport \
             uds and zenoh have none, and --in-process, --snapshot and --watch run the game in process"
        );
    }
    if stream && (args.in_process || !args.snapshot.is_empty() || args.watch) {
        bail!(
            "--transport {name}: connects agent processes, but --in-process, --snapshot and \
             --watch run the game in process"
        );
    }
    crate::layout_args::check_listen(&args.layout, args.transport, 1)?;
    Ok(())
}

/// The remote seats `--remote` asks for, checked against the transport,
/// the scenario's agents and the command lines given.
fn remote_seats(
    args: &RunArgs,
    scenario: &Scenario,
) -> Result<peg_supervisor::processes::RemoteSeats> {
    if args.remote.is_empty() {
        return Ok(Default::default());
    }
    if args.transport != Some(RunTransport::Zenoh) {
        bail!(
            "--remote: a remote seat is joined over the network; give --transport zenoh (and \
             --listen on an address the agent's host reaches)"
        );
    }
    if args.seat_wait_ms == 0 {
        bail!("--seat-wait-ms: must be at least 1");
    }
    let agents: Vec<_> = scenario
        .game_agents()
        .map_err(|(field, why)| anyhow::anyhow!("{field}: {why}"))?
        .into_iter()
        .map(|a| a.role)
        .collect();
    let mut roles = Vec::new();
    for &role in &args.remote {
        let name = role.name();
        if !agents.contains(&role) {
            bail!(
                "--remote {name}: this game (mode {}) has no {name}",
                scenario.mode.name()
            );
        }
        let given = match role {
            peg_world::scenario::AgentRole::Rover => &args.layout.rover_cmd,
            peg_world::scenario::AgentRole::Evader => &args.layout.evader_cmd,
            peg_world::scenario::AgentRole::Pursuer => &args.layout.pursuer_cmd,
        };
        if given.is_some() {
            bail!(
                "--remote {name} and --{name}-cmd: the supervisor starts no process for a remote seat"
            );
        }
        if !roles.contains(&role) {
            roles.push(role);
        }
    }
    Ok(peg_supervisor::processes::RemoteSeats {
        roles,
        wait: Duration::from_millis(args.seat_wait_ms),
    })
}

/// The game's input, built before the first tick: the terrain, its digest
/// and the game's options (with the learners' start values, `--values`).
fn prepare(
    args: &RunArgs,
    scenario: &Scenario,
    label: &str,
    game_id: String,
) -> Result<(Terrain, String, GameOptions)> {
    let terrain = peg_world::build_terrain(scenario, label)?;
    let digest = terrain.view().digest();
    let learners = match &args.values {
        Some(dir) => learning::load(scenario, &digest, dir, args.fresh)?,
        None => Vec::new(),
    };
    let opts = GameOptions {
        record: args.out.is_some(),
        turn_delay: Duration::from_millis(args.turn_delay_ms),
        deadline: Some(Duration::from_millis(args.deadline_ms)),
        game: game_id,
        learners,
    };
    Ok((terrain, digest, opts))
}

/// The live view (`--watch`: `on`), or none.
fn start_watch<'t>(
    on: bool,
    terrain: &'t Terrain,
    scenario: &Scenario,
    label: &str,
) -> Result<crate::watch::Watch<'t>> {
    Ok(if on {
        crate::watch::Watch::start(
            terrain.view(),
            scenario,
            label,
            "--watch",
            "leave --watch out (--out DIR and `peg replay` show a game afterwards)",
        )?
    } else {
        crate::watch::Watch::off(terrain.view(), scenario, label)
    })
}

/// After the game, with `--out`: the result, the replay, the map and the
/// snapshot pictures, written together; the pictures' file names.
fn write_out(
    out: &Path,
    scenario: &Scenario,
    terrain: &Terrain,
    label: &str,
    report: &GameReport,
    snapshots: &SnapshotObserver,
    result_json: &str,
) -> Result<Vec<String>> {
    let replay = report
        .replay
        .as_ref()
        .context("a recorded game has a replay")?
        .to_jsonl();
    let png = peg_viz::encode_png(&map(scenario, terrain, report))?;
    let mut pictures = Vec::new();
    for t in snapshots.taken() {
        let p = snapshot::picture(t, scenario, terrain.view(), label);
        let bytes = peg_viz::encode_png(&peg_viz::snapshot::render(&p))?;
        pictures.push((snapshot::file_name(t), bytes));
    }
    let mut files: Vec<(&str, &[u8])> = vec![
        ("result.json", result_json.as_bytes()),
        ("replay.jsonl", &replay),
        ("map.png", &png),
    ];
    files.extend(pictures.iter().map(|(n, b)| (n.as_str(), b.as_slice())));
    write_all_atomically(out, &files)?;
    for t in snapshots.missing() {
        eprintln!(
            "note: --snapshot {t}: the game ended after {} tick{}; no picture for it",
            snapshots.played(),
            if snapshots.played() == 1 { "" } else { "s" }
        );
    }
    Ok(pictures.into_iter().map(|(n, _)| n).collect())
}

/// The game's end on stdout: the result as JSON (`--json`: `json`) or the
/// summary and the files written into `out`.
fn print_report(
    json: bool,
    out: Option<&Path>,
    label: &str,
    result: &GameResult,
    result_json: &str,
    snapshot_names: &[String],
) {
    if json {
        print!("{result_json}");
    } else {
        print!("{}", summary(label, result));
        if let Some(out) = out {
            println!(
                "wrote {}, {} and {}",
                out.join("result.json").display(),
                out.join("replay.jsonl").display(),
                out.join("map.png").display()
            );
            for n in snapshot_names {
                println!("wrote {}", out.join(n).display());
            }
        }
    }
}

/// A game id unique on this machine: process id and start time.
pub fn fresh_game_id() -> String {
    let t = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    format!("peg-{}-{}", std::process::id(), t.as_micros())
}

/// The human summary: outcome, ticks, per agent path, violations and decision times.
fn summary(label: &str, r: &GameResult) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{label}: mode {}, seed {}: {} after {} tick{}",
        r.mode,
        r.seed,
        r.outcome.name(),
        r.ticks,
        if r.ticks == 1 { "" } else { "s" }
    );
    for (role, a) in r.agents.iter() {
        let v = a.reference_violations;
        let _ = writeln!(
            s,
            "  {:<8} path {} moves ({:.1} cells), {} violations (referee: {}, {} chosen, {} forced), {} rejected moves, {}decision p50 {:.1} us, p99 {:.1} us",
            role.name(),
            a.path_length,
            a.euclidean_length,
            a.violations,
            v.total,
            v.chosen,
            v.forced,
            a.rejected_moves,
            if a.reached { "reached, " } else { "" },
            a.decision_us.p50,
            a.decision_us.p99
        );
        let plan = r.reference.as_ref().and_then(|p| p.get(role));
        match plan.map(|p| (p.shortest, p.safest)) {
            Some((Some(short), Some(safe))) => {
                let _ = writeln!(
                    s,
                    "  {:<8} reference: shortest {} moves ({} ticks at best), safest {} moves with {} violations",
                    "", short.moves, short.ticks, safe.moves, safe.violations
                );
            }
            Some(_) => {
                let _ = writeln!(s, "  {:<8} reference: the destination is unreachable", "");
            }
            None => {}
        }
    }
    if let Some(c) = &r.capture {
        let _ = writeln!(
            s,
            "  capture at tick {}: evader {}, pursuer {}",
            c.tick, c.evader, c.pursuer
        );
    }
    let _ = writeln!(s, "trajectory sha256 {}", r.trajectory_hash);
    s
}

/// `map.png`: the terrain with both paths, starts, destinations and the capture point.
fn map(
    scenario: &peg_world::Scenario,
    terrain: &peg_world::Terrain,
    report: &GameReport,
) -> image::RgbImage {
    let markers: Vec<Marker> = crate::commands::render::markers(scenario);
    let paths: Vec<(&str, &[peg_world::Cell])> = report
        .paths
        .iter()
        .map(|(role, p)| (role.name(), p.as_slice()))
        .collect();
    let r = &report.result;
    let title = format!(
        "{} ({}, seed {}): {} after {} ticks",
        r.scenario,
        r.mode,
        r.seed,
        r.outcome.name(),
        r.ticks
    );
    peg_viz::game::game_map_titled(
        terrain.view(),
        &markers,
        &paths,
        r.capture.map(|c| c.evader),
        &title,
    )
}
