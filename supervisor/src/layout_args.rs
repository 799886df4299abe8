//! `peg run`'s process-layout options (CONTRACT: `--in-process`,
//! `--world-cmd`, `--rover-cmd`, `--evader-cmd`, `--pursuer-cmd`) and the
//! multi-process game they start (`peg_supervisor::processes`).

use anyhow::{Context, Result};
use peg_supervisor::Transport;
use peg_supervisor::game::{GameOptions, GameReport};
use peg_supervisor::processes::{self, Commands, Launch, ProcessError};
use peg_world::{Scenario, Terrain};
use std::time::Duration;

/// The transport `--transport` names (iceoryx2 when absent).
pub fn transport(t: Option<crate::commands::run::RunTransport>) -> Transport {
    match t {
        Some(crate::commands::run::RunTransport::Uds) => Transport::Uds,
        Some(crate::commands::run::RunTransport::Zenoh) => Transport::Zenoh,
        _ => Transport::Iceoryx2,
    }
}

/// `--listen` names the endpoint of one zenoh link: it needs `--transport
/// zenoh`, and one job (two links cannot listen on one endpoint).
pub fn check_listen(
    layout: &LayoutArgs,
    transport: Option<crate::commands::run::RunTransport>,
    jobs: usize,
) -> Result<()> {
    if layout.listen.is_some() {
        anyhow::ensure!(
            transport == Some(crate::commands::run::RunTransport::Zenoh),
            "--listen: the endpoint of a zenoh game; give --transport zenoh too"
        );
        anyhow::ensure!(
            jobs == 1,
            "--listen: one endpoint serves one job; give --jobs 1, or leave --listen out (each job then listens on a free loopback port)"
        );
    }
    Ok(())
}

/// The game id `--game` gives, checked, or a fresh one.
pub fn game_id(given: Option<&str>) -> Result<String> {
    match given {
        Some(g) => {
            peg_ipc::check_game_id(g).context("--game")?;
            Ok(g.to_string())
        }
        None => Ok(crate::commands::run::fresh_game_id()),
    }
}

#[derive(Debug, Clone, clap::Args)]
pub struct LayoutArgs {
    /// The world process's command line (default: `peg-world` beside `peg`);
    /// `--game ID --scenario FILE` is appended.
    #[arg(long, value_name = "CMD")]
    pub world_cmd: Option<String>,
    /// The rover's command line (default: `peg-agent` beside `peg`);
    /// `--game ID --role rover` is appended.
    #[arg(long, value_name = "CMD")]
    pub rover_cmd: Option<String>,
    /// The evader's command line (default: `peg-agent` beside `peg`).
    #[arg(long, value_name = "CMD")]
    pub evader_cmd: Option<String>,
    /// The pursuer's command line (default: `peg-agent` beside `peg`).
    #[arg(long, value_name = "CMD")]
    pub pursuer_cmd: Option<String>,
    /// Longest wait for the world's terrain and each agent's hello.
    #[arg(long, value_name = "MS", default_value_t = 10_000, hide = true)]
    pub attach_timeout_ms: u64,
    /// How long the supervisor spins before blocking on the agents' answers.
    #[arg(long, value_name = "US", default_value_t = 200, hide = true)]
    pub spin_us: u64,
    /// Restart an agent process that dies at most this often (per agent);
    /// one more crash ends the game with an error.
    #[arg(long, value_name = "N", default_value_t = 3, allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u32>)]
    pub max_restarts: u32,
    /// Wait this long before restarting a crashed agent, doubled with each
    /// of its crashes (capped at 5 s).
    #[arg(long, value_name = "MS", default_value_t = 0, allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u64>)]
    pub restart_backoff_ms: u64,
    /// Take an agent that missed this many deadlines in a row for hung:
    /// kill it and restart it from its state (0: never).
    #[arg(long, value_name = "N", default_value_t = 3, allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u32>)]
    pub max_missed: u32,
    /// With --transport zenoh: the endpoint the supervisor listens on for
    /// its agents, tcp/HOST:PORT (default: a free port on 127.0.0.1).
    #[arg(long, value_name = "tcp/HOST:PORT", value_parser = parse_endpoint)]
    pub listen: Option<String>,
}

fn parse_endpoint(s: &str) -> Result<String, String> {
    peg_net::check_endpoint(s).map_err(|e| e.to_string())?;
    Ok(s.to_string())
}

impl LayoutArgs {
    pub fn launch(&self, game: &str, deadline: Duration) -> Result<Launch> {
        let exe = std::env::current_exe().context("finding the peg executable")?;
        let dir = exe.parent().context("the folder of the peg executable")?;
        let mut commands = Commands::beside(dir);
        for (flag, over, slot) in [
            ("--world-cmd", &self.world_cmd, &mut commands.world),
            ("--rover-cmd", &self.rover_cmd, &mut commands.rover),
            ("--evader-cmd", &self.evader_cmd, &mut commands.evader),
            ("--pursuer-cmd", &self.pursuer_cmd, &mut commands.pursuer),
        ] {
            if let Some(line) = over {
                let words = Commands::split(line);
                anyhow::ensure!(!words.is_empty(), "{flag}: the command line is empty");
                *slot = words;
            }
        }
        Ok(Launch {
            game: game.to_string(),
            commands,
            attach_timeout: Duration::from_millis(self.attach_timeout_ms.max(1)),
            deadline,
            spin: Duration::from_micros(self.spin_us),
            base: peg_ipc::BASE_DIR.into(),
            restart: processes::RestartPolicy {
                max_restarts: self.max_restarts,
                backoff: Duration::from_millis(self.restart_backoff_ms),
                max_missed: self.max_missed,
                warm_spares: false,
            },
            listen: self.listen.clone(),
            remote: Default::default(),
        })
    }
}

/// How `peg run` fills the seats beyond the command lines.
#[derive(Debug, Clone, Default)]
pub struct SeatOptions {
    /// `--warm-spares`.
    pub warm_spares: bool,
    /// `--remote` and `--seat-wait-ms`.
    pub remote: processes::RemoteSeats,
}

/// Plays the game one process per role over `transport`. `None` when
/// SIGINT/SIGTERM stopped it (the processes are stopped and the services
/// or sockets removed).
pub fn play(
    scenario: &Scenario,
    terrain: &Terrain,
    label: &str,
    opts: &GameOptions,
    layout: &LayoutArgs,
    transport: Transport,
    seats: &SeatOptions,
) -> Result<Option<GameReport>> {
    peg_ipc::install_stop_signals();
    let deadline = opts.deadline.unwrap_or(Duration::from_secs(2));
    let mut launch = layout.launch(&opts.game, deadline)?;
    launch.restart.warm_spares = seats.warm_spares;
    let remote = &seats.remote;
    if !remote.roles.is_empty() {
        // The far host needs the endpoint: chosen here when not given.
        let endpoint = match &launch.listen {
            Some(e) => e.clone(),
            None => peg_net::free_loopback_endpoint()?,
        };
        let link_args = processes::ZenohLink::seat_args(&endpoint);
        for &role in &remote.roles {
            eprintln!(
                "peg: the {} seat is remote; waiting up to {} s for it. On the agent's host run:\n  {}",
                role.name(),
                remote.wait.as_secs_f64(),
                processes::remote_agent_command(&opts.game, role, &link_args)
            );
        }
        launch.listen = Some(endpoint);
        launch.remote = remote.clone();
    }
    match peg_supervisor::processes::play(transport, scenario, terrain, label, opts, &launch) {
        Ok((report, stats)) => {
            let o = stats.overhead.summary();
            tracing::info!(
                overhead_p50_us = o.p50,
                overhead_p99_us = o.p99,
                transport = transport.name(),
                "turn overhead"
            );
            Ok(Some(report))
        }
        Err(ProcessError::Interrupted) => {
            eprintln!(
                "peg: interrupted; game `{}` stopped and cleaned up",
                opts.game
            );
            Ok(None)
        }
        Err(e) => Err(e.into()),
    }
}
