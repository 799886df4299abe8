//! `peg`: the command users run (CONTRACT, `docs/cli.md`: "Commands").

mod commands;
mod layout_args;
mod output;
mod scenario_args;
mod watch;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Debug, Parser)]
#[command(name = "peg", version, about = "Pursuit-evasion games on real terrain")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Run one game (modes single and pe; world and agents as processes, or --in-process) and print its result.
    Run(commands::run::RunArgs),
    /// Run the same game N times, each run learning from the previous one's values.
    Learn(commands::learn::LearnArgs),
    /// Decision latency, turn overhead and wall time, multi-process against in process.
    Bench(commands::bench::BenchArgs),
    /// Many in-process games over a grid of scenario settings and seeds, as CSV rows (resumable).
    Sweep(commands::sweep::SweepArgs),
    /// Full-knowledge reference paths of one agent: shortest, fastest, safest (docs/plan.md).
    Plan(commands::plan::PlanArgs),
    /// Terrain pictures only: terrain.png (2D map) and terrain3d.png (3D view).
    Render(commands::render::RenderArgs),
    /// Re-render a recorded game (map.png, distance.png, game.gif), check it, export MCAP.
    Replay(commands::replay::ReplayArgs),
    /// Act on a running game: status, restart an agent, replace an agent by another program.
    Ctl(commands::ctl::CtlArgs),
    /// Fuzzy inference systems: export the built-in ones, evaluate a .fis file.
    Fis(commands::fis::FisArgs),
}

fn main() -> ExitCode {
    // Die quietly when a reader of our stdout goes away (`peg ... | head`),
    // as Unix tools do, instead of panicking inside println!.
    #[cfg(unix)]
    // SAFETY: called first thing, before any thread exists; SIG_DFL is a
    // valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    peg_ipc::process::init_logs();
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Run(a) => commands::run::run(a),
        Command::Render(a) => commands::render::run(a),
        Command::Plan(a) => commands::plan::run(a),
        Command::Bench(a) => commands::bench::run(a),
        Command::Learn(a) => commands::learn::run(a),
        Command::Sweep(a) => commands::sweep::run(a),
        Command::Replay(a) => commands::replay::run(a),
        Command::Ctl(a) => commands::ctl::run(a),
        Command::Fis(a) => commands::fis::run(a),
    };
    match result {
        Ok(code) => code,
        Err(e) => {
            // CONTRACT: exit 1 when the game failed (an agent lost for good,
            // an agent process that kept dying, a remote seat nobody
            // took), 2 on bad input (files,
            // flags, scenario) — every other error that reaches here.
            eprintln!("error: {}", peg_ipc::process::message(e.as_ref()));
            let game_failed = e.chain().any(|c| {
                use peg_supervisor::{GameError, PlayerFault, processes::ProcessError};
                c.is::<PlayerFault>()
                    || matches!(c.downcast_ref::<GameError>(), Some(GameError::Agent { .. }))
                    || matches!(
                        c.downcast_ref::<ProcessError>(),
                        Some(
                            ProcessError::Game(GameError::Agent { .. } | GameError::Referee(_))
                                | ProcessError::SeatNotTaken { .. }
                        )
                    )
            });
            ExitCode::from(if game_failed { 1 } else { 2 })
        }
    }
}
