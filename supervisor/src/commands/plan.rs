//! `peg plan`: the full-knowledge reference of one agent (`docs/plan.md`):
//! shortest, fastest and safest paths on the resolved terrain, or that the
//! destination cannot be reached (exit 1).

use crate::output::write_all_atomically;
use crate::scenario_args::ScenarioArgs;
use anyhow::{Result, bail};
use peg_supervisor::reference::{self, Reference};
use peg_supervisor::result::PlanRecord;
use peg_viz::{Marker, MarkerKind};
use peg_world::scenario::AgentRole;
use peg_world::{Cell, Mode};
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct PlanArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Game mode (overrides the scenario's); it decides which agents play,
    /// and so which start and destination patches the generator clears.
    #[arg(long, value_name = "MODE")]
    pub mode: Option<Mode>,
    /// The agent to plan for: rover (single modes) or evader (pursuit
    /// modes); default: the scenario mode's. A rover in a pursuit scenario
    /// plans its single game, an evader in a single scenario its pursuit
    /// game. The pursuer has no destination.
    #[arg(long, value_enum, value_name = "ROLE")]
    pub role: Option<RoleArg>,
    /// Print the reference as JSON instead of the summary.
    #[arg(long)]
    pub json: bool,
    /// Folder for plan.png: both paths drawn on the terrain map.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// `--role` of `peg plan`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum RoleArg {
    Rover,
    Evader,
    Pursuer,
}

impl RoleArg {
    fn role(self) -> AgentRole {
        match self {
            RoleArg::Rover => AgentRole::Rover,
            RoleArg::Evader => AgentRole::Evader,
            RoleArg::Pursuer => AgentRole::Pursuer,
        }
    }
}

/// The single or pursuit counterpart of `mode` that `role` plays in.
fn mode_for(mode: Mode, role: AgentRole) -> Mode {
    match (role, mode) {
        (AgentRole::Rover, Mode::Pe) => Mode::Single,
        (AgentRole::Rover, Mode::PeLearn) => Mode::SingleLearn,
        (AgentRole::Evader | AgentRole::Pursuer, Mode::Single) => Mode::Pe,
        (AgentRole::Evader | AgentRole::Pursuer, Mode::SingleLearn) => Mode::PeLearn,
        (_, m) => m,
    }
}

/// `peg plan --json`: the record with what it is about.
#[derive(Debug, Serialize)]
struct PlanJson<'a> {
    role: &'a str,
    mode: &'a str,
    seed: u64,
    start: Cell,
    destination: Cell,
    #[serde(flatten)]
    record: PlanRecord,
    /// The fewest ticks, with the moves of that path.
    fastest: Option<Fastest>,
    terrain_sha256: String,
}

#[derive(Debug, Serialize)]
struct Fastest {
    moves: u32,
    ticks: u32,
}

pub fn run(args: PlanArgs) -> Result<ExitCode> {
    let mut r = args.scenario.resolve(args.mode)?;
    if args.scenario.print_scenario {
        print!("{}", r.scenario.to_toml());
        return Ok(ExitCode::SUCCESS);
    }
    let role = match args.role {
        Some(a) => a.role(),
        None if r.scenario.mode.is_pursuit() => AgentRole::Evader,
        None => AgentRole::Rover,
    };
    let mode = mode_for(r.scenario.mode, role);
    if mode != r.scenario.mode {
        r.scenario.mode = mode;
        r.scenario.check(&r.label).map_err(|e| {
            anyhow::anyhow!(
                "--role {}: plays in mode `{}`: {e}",
                role.name(),
                mode.name()
            )
        })?;
    }
    let s = &r.scenario;
    // Not `build_terrain`: a destination cut off is this command's answer
    // (exit 1), not bad input.
    let terrain = peg_world::build_layers(s, &r.label)?;
    let started = std::time::Instant::now();
    let reference = match reference::reference(s, terrain.view(), role) {
        Ok(x) => x,
        Err(e @ reference::ReferenceError::Role { .. }) => bail!("{e}"),
        Err(e) => bail!("{}: {e}", r.label),
    };
    tracing::info!(elapsed_ms = started.elapsed().as_millis() as u64, "planned");
    let record = reference.record();
    if let Some(dir) = &args.out
        && let Some(plan) = &reference.plan
    {
        let png = peg_viz::encode_png(&picture(&r.label, s, &terrain, &reference, plan))?;
        write_all_atomically(dir, &[("plan.png", &png)])?;
    }
    if args.json {
        let j = PlanJson {
            role: role.name(),
            mode: s.mode.name(),
            seed: s.seed,
            start: reference.start,
            destination: reference.destination,
            record,
            fastest: reference.plan.as_ref().map(|p| Fastest {
                moves: p.fastest.moves,
                ticks: p.fastest.ticks,
            }),
            terrain_sha256: terrain.view().digest(),
        };
        println!("{}", serde_json::to_string_pretty(&j)?);
    } else {
        print!("{}", summary(&r.label, s, &reference));
        if let (Some(dir), Some(_)) = (&args.out, &reference.plan) {
            println!("wrote {}", dir.join("plan.png").display());
        }
    }
    if reference.plan.is_none() {
        if args.out.is_some() {
            eprintln!("note: --out: no path to draw; nothing written");
        }
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}

fn summary(label: &str, s: &peg_world::Scenario, r: &Reference) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{label}: mode {}, seed {}: {} from {} to {}",
        s.mode.name(),
        s.seed,
        r.role.name(),
        r.start,
        r.destination
    );
    let _ = writeln!(
        out,
        "  reference radii: type 1 {} cells, type 2 {} cells (Chebyshev)",
        r.radii[0], r.radii[1]
    );
    match &r.plan {
        None => {
            let _ = writeln!(
                out,
                "  unreachable: no path of Moore moves over go and slow-go cells without obstacles"
            );
        }
        Some(p) => {
            let _ = writeln!(
                out,
                "  shortest: {} moves, {} ticks, {} violations",
                p.shortest.moves, p.shortest.ticks, p.shortest.violations
            );
            let _ = writeln!(
                out,
                "  fastest:  {} moves, {} ticks, {} violations",
                p.fastest.moves, p.fastest.ticks, p.fastest.violations
            );
            let _ = writeln!(
                out,
                "  safest:   {} moves, {} ticks, {} violations",
                p.safest.moves, p.safest.ticks, p.safest.violations
            );
        }
    }
    out
}

/// `plan.png`: the terrain map with the shortest and safest paths.
fn picture(
    label: &str,
    s: &peg_world::Scenario,
    terrain: &peg_world::Terrain,
    r: &Reference,
    plan: &peg_world::plan::Plan,
) -> image::RgbImage {
    let who = r.role.name();
    let markers = vec![
        Marker::new(r.start, MarkerKind::Start, who),
        Marker::new(
            r.destination,
            MarkerKind::Destination,
            format!("{who} destination"),
        ),
    ];
    let (shortest, safest) = (format!("shortest ({who})"), format!("safest ({who})"));
    let paths: Vec<(&str, &[Cell])> = vec![
        (shortest.as_str(), plan.shortest.cells.as_slice()),
        (safest.as_str(), plan.safest.cells.as_slice()),
    ];
    // Short enough for the title line; the legend gives the moves.
    let title = format!(
        "{label}, seed {}: violations shortest {}, safest {}",
        s.seed, plan.shortest.violations, plan.safest.violations
    );
    peg_viz::game::game_map_titled(terrain.view(), &markers, &paths, None, &title)
}
