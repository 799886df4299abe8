//! Where the agent's own violations happen under learning (docs/learning.md,
//! "Where violations happen"): plays `peg learn`'s runs in process with
//! each fuzzy agent's probe on (`peg_agent::learning::Probe`, which never
//! changes a decision) and prints the counters per run and role.
//!
//! ```sh
//! cargo run --release -p peg-supervisor --example learn_probe -- \
//!     sim5 1001 1100 3 learning.state=radii learning.map_weight=0.3
//! ```
//! Arguments: preset, first seed, last seed, runs, then `key=value`
//! settings of `[learning]` (`state`, `violation_weight`, `map_weight`, `veto`).

use anyhow::{Context, Result, bail};
use peg_agent::learning::Probe;
use peg_supervisor::game::{self, GameOptions, InProcess, Observer};
use peg_supervisor::referee::Tick;
use peg_world::Scenario;
use peg_world::scenario::{AgentRole, Mode, StateCoding};
use std::collections::BTreeMap;

const ROLES: [AgentRole; 3] = [AgentRole::Rover, AgentRole::Evader, AgentRole::Pursuer];

/// Switches every fuzzy agent's probe on before tick 1 and keeps its last
/// counters after each tick.
#[derive(Default)]
struct Probes(BTreeMap<&'static str, Probe>);

impl Observer for Probes {
    fn before_tick(&mut self, tick: u32, host: &mut InProcess<'_>) {
        if tick == 1 {
            for role in ROLES {
                if let Some(a) = host.agent_mut(role) {
                    a.set_probe(true);
                }
            }
        }
    }
    fn after_tick(&mut self, _tick: &Tick, host: &mut InProcess<'_>) {
        for role in ROLES {
            if let Some(p) = host.agent_mut(role).and_then(|a| a.probe()) {
                self.0.insert(role.name(), p);
            }
        }
    }
}

fn add(sum: &mut Probe, p: &Probe) {
    sum.moves += p.moves;
    sum.violating += p.violating;
    sum.violating_state0 += p.violating_state0;
    sum.violating_outside += p.violating_outside;
    sum.violating_avoidable += p.violating_avoidable;
    sum.moves_state0 += p.moves_state0;
    sum.pass2 += p.pass2;
    sum.pass2_changed += p.pass2_changed;
    sum.pass2_tied += p.pass2_tied;
    sum.pass2_tied_changed += p.pass2_tied_changed;
}

fn main() -> Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 4 {
        bail!("usage: learn_probe PRESET FROM TO RUNS [key=value ...]");
    }
    let mut s = Scenario::preset(&args[0]).context("preset")?;
    let (from, to, runs): (u64, u64, u32) = (args[1].parse()?, args[2].parse()?, args[3].parse()?);
    for kv in &args[4..] {
        let (k, v) = kv.split_once('=').context("key=value")?;
        match k {
            "learning.state" => {
                s.learning.state = match v {
                    "thesis" => StateCoding::Thesis,
                    "radii" => StateCoding::Radii,
                    _ => bail!("learning.state: {v}"),
                }
            }
            "learning.violation_weight" => s.learning.violation_weight = v.parse()?,
            "learning.map_weight" => s.learning.map_weight = v.parse()?,
            "learning.veto" => s.learning.veto = v.parse()?,
            _ => bail!("unknown key {k}"),
        }
    }
    s.mode = match s.mode {
        Mode::Single | Mode::SingleLearn => Mode::SingleLearn,
        Mode::Pe | Mode::PeLearn => Mode::PeLearn,
    };
    let mut sums: BTreeMap<(u32, &'static str), Probe> = BTreeMap::new();
    for seed in from..=to {
        let s = Scenario { seed, ..s.clone() };
        let terrain = peg_world::build_terrain(&s, &args[0])?;
        let mut learners = Vec::new();
        for run in 1..=runs {
            let opts = GameOptions {
                learners,
                ..GameOptions::default()
            };
            let mut probes = Probes::default();
            let report = game::play(&s, &terrain, &args[0], &opts, &mut probes)?;
            learners = report.learners;
            for (role, p) in &probes.0 {
                add(sums.entry((run, role)).or_default(), p);
            }
        }
    }
    let pct = |a: u32, b: u32| 100.0 * f64::from(a) / f64::from(b.max(1));
    println!(
        "| run | agent | own violating moves | in thesis state 0 | violated obstacle outside the 5 x 5 | avoidable | moves in state 0 | pass 2 decisions | learning map changed the choice | tied without the map | ... and changed |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|---|");
    for ((run, role), p) in &sums {
        println!(
            "| {run} | {role} | {} ({:.1} % of {} moves) | {:.0} % | {:.0} % | {:.0} % | {:.0} % | {} | {:.1} % | {:.1} % | {:.1} % |",
            p.violating,
            pct(p.violating, p.moves),
            p.moves,
            pct(p.violating_state0, p.violating),
            pct(p.violating_outside, p.violating),
            pct(p.violating_avoidable, p.violating),
            pct(p.moves_state0, p.moves),
            p.pass2,
            pct(p.pass2_changed, p.pass2),
            pct(p.pass2_tied, p.pass2),
            pct(p.pass2_tied_changed, p.pass2),
        );
    }
    Ok(())
}
