//! `peg ctl`: acts on a running game through its control channel
//! (CONTRACT: `peg ctl [--game ID] status|restart ROLE|replace ROLE --cmd "..."`).
//! Restarts and replacements happen at the next tick boundary; the new
//! process continues from the agent's state after its last answer, and the
//! result and replay record it (`events`). `watch` draws a running
//! iceoryx2 game from its world's `state` service, read only.

use crate::watch::Watch;
use anyhow::{Context, Result, bail};
use peg_hosts::state::Committed;
use peg_hosts::watcher::StateWatcher;
use peg_supervisor::processes;
use peg_world::Scenario;
use peg_world::scenario::Origin;
use serde_json::json;
use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Debug, clap::Args)]
pub struct CtlArgs {
    /// The running game (its `peg run --game ID`). When absent, the only
    /// game running on this machine.
    #[arg(long, value_name = "ID")]
    pub game: Option<String>,
    #[command(subcommand)]
    pub action: Action,
}

#[derive(Debug, clap::Subcommand)]
pub enum Action {
    /// The game's tick and its processes with PIDs and states.
    Status {
        /// Print `{"game", "tick", "processes": [{"role", "pid", "state"}]}`.
        #[arg(long)]
        json: bool,
    },
    /// Restart an agent process at the next tick boundary, from its state
    /// after its last answer (the game goes on as if nothing happened).
    Restart {
        /// The agent's role: rover, evader or pursuer.
        role: String,
    },
    /// Replace an agent process by another command at the next tick
    /// boundary (e.g. `--cmd "peg-agent --policy greedy"`); the supervisor
    /// appends `--game ID --role ROLE --resume`, and the new process
    /// continues from the replaced one's state.
    Replace {
        /// The agent's role: rover, evader or pursuer.
        role: String,
        /// The program and its own options, one line (a bare `peg-agent`
        /// is the one beside `peg`).
        #[arg(long, value_name = "CMD")]
        cmd: String,
    },
    /// Draw the running game live from its world's committed states, read
    /// only: the game never waits for a watcher (iceoryx2 games).
    Watch {
        /// Print each state seen as a JSON line
        /// (`{"tick", "outcome", "agents": [{"role", "cell"}]}`) instead
        /// of drawing; ticks the watcher fell behind on are skipped.
        #[arg(long)]
        lines: bool,
    },
}

pub fn run(args: CtlArgs) -> Result<ExitCode> {
    let base = Path::new(peg_ipc::BASE_DIR);
    let game = match args.game {
        Some(g) => g,
        None => only_game(base)?,
    };
    match args.action {
        Action::Watch { lines } => watch(&game, base, lines),
        Action::Status { json } => {
            let v = request(&game, base, "status")?;
            if json {
                println!("{}", serde_json::to_string(&v)?);
            } else {
                println!(
                    "game {} at tick {}",
                    v["game"].as_str().unwrap_or(&game),
                    v["tick"]
                );
                for p in v["processes"].as_array().into_iter().flatten() {
                    println!(
                        "  {:<10} pid {:<8} {}",
                        p["role"].as_str().unwrap_or("?"),
                        p["pid"],
                        p["state"].as_str().unwrap_or("?")
                    );
                }
            }
            Ok(ExitCode::SUCCESS)
        }
        Action::Restart { role } => {
            request(&game, base, &format!("restart {role}"))?;
            println!("game {game}: the {role} restarts at the next tick");
            Ok(ExitCode::SUCCESS)
        }
        Action::Replace { role, cmd } => {
            if cmd.trim().is_empty() || cmd.contains(['\t', '\n']) {
                bail!("--cmd: expected a command line (program and its options, one line)");
            }
            request(&game, base, &format!("replace {role}\t{cmd}"))?;
            println!("game {game}: `{cmd}` takes the {role}'s seat at the next tick");
            Ok(ExitCode::SUCCESS)
        }
    }
}

/// How long `watch` waits for the game's terrain.
const WATCH_ATTACH: Duration = Duration::from_secs(10);
/// How often `watch` looks for a new state.
const WATCH_POLL: Duration = Duration::from_millis(5);
/// How long `watch` goes without a state before it asks whether the
/// game is still running.
const WATCH_QUIET: Duration = Duration::from_secs(1);

/// `peg ctl watch`: the game's states until it ends (or the user stops).
fn watch(game: &str, base: &Path, lines: bool) -> Result<ExitCode> {
    let status = request(game, base, "status")?;
    if let Some(t @ ("uds" | "zenoh")) = status["transport"].as_str() {
        let over = if t == "uds" { "Unix sockets" } else { "zenoh" };
        bail!(
            "game `{game}` runs over {over}: only an iceoryx2 game has a world \
             publishing its state (start it without --transport {t} to watch it)"
        );
    }
    let watcher = StateWatcher::open(game, Instant::now() + WATCH_ATTACH)?;
    let ended = follow(&watcher, game, base, lines);
    watcher.close();
    ended
}

/// The watching loop over an attached watcher.
fn follow(w: &StateWatcher, game: &str, base: &Path, lines: bool) -> Result<ExitCode> {
    let (view, text) = w.terrain()?;
    let label = format!("game `{game}`");
    let origin = Origin {
        label: format!("scenario of game `{game}`"),
        dir: "/".into(),
    };
    let scenario = Scenario::parse(text, &origin)?;
    let mut view = if lines {
        None
    } else {
        Some(Watch::start(
            view,
            &scenario,
            &label,
            "peg ctl watch",
            "print the states with --lines",
        )?)
    };
    let mut quiet = Instant::now();
    loop {
        if let Some(c) = w.newest()? {
            quiet = Instant::now();
            let stop = match &mut view {
                Some(v) => v.show(&c),
                None => {
                    print_line(&c);
                    false
                }
            };
            if c.outcome.is_some() {
                if let Some(v) = &mut view {
                    v.finish();
                }
                return Ok(ExitCode::SUCCESS);
            }
            if stop {
                return Ok(ExitCode::SUCCESS);
            }
        }
        if view.as_ref().is_some_and(Watch::stop_requested) {
            return Ok(ExitCode::SUCCESS);
        }
        if quiet.elapsed() >= WATCH_QUIET {
            if processes::ctl_request(game, base, "status").is_err() {
                drop(view);
                bail!("game `{game}` ended before its last state was seen");
            }
            quiet = Instant::now();
        }
        std::thread::sleep(WATCH_POLL);
    }
}

/// One state as a JSON line.
fn print_line(c: &Committed) {
    let agents: Vec<_> = c
        .cells
        .iter()
        .map(|(role, cell)| json!({"role": role.name(), "cell": [cell.x, cell.y]}))
        .collect();
    let line = json!({
        "tick": c.tick,
        "outcome": c.outcome.map(|o| o.name()),
        "agents": agents,
    });
    println!("{line}");
}

/// Sends one request to the game and fails on an error answer.
fn request(game: &str, base: &Path, line: &str) -> Result<serde_json::Value> {
    let answer = processes::ctl_request(game, base, line)
        .with_context(|| format!("game `{game}` is not running on this machine"))?;
    let v: serde_json::Value = serde_json::from_str(&answer)
        .with_context(|| format!("game `{game}` answered `{}`", answer.trim()))?;
    if let Some(e) = v.get("error") {
        bail!("game `{game}`: {e}");
    }
    Ok(v)
}

/// The id of the one game whose control socket answers, for `peg ctl`
/// without `--game`.
fn only_game(base: &Path) -> Result<String> {
    let mut games = Vec::new();
    // iceoryx2 domains under `base`, socket folders of `--transport uds`.
    let uds_base = std::path::Path::new(peg_ipc::uds::SOCKET_BASE);
    let folders = std::fs::read_dir(base).into_iter().flatten().flatten();
    let sockets = std::fs::read_dir(uds_base).into_iter().flatten().flatten();
    for e in folders.chain(sockets) {
        let dir = e.path();
        if !e.file_name().to_string_lossy().starts_with("peg-") || !dir.join("ctl.sock").exists() {
            continue;
        }
        if let Ok(g) = std::fs::read_to_string(dir.join("owner.game"))
            && processes::ctl_request(&g, base, "status").is_ok()
        {
            games.push(g);
        }
    }
    match games.len() {
        1 => Ok(games.pop().expect("one")),
        0 => bail!("no game is running on this machine (name one with --game ID)"),
        _ => bail!(
            "several games are running ({}): name one with --game ID",
            games.join(", ")
        ),
    }
}
