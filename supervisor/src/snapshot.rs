//! `peg run --snapshot TICK`: pictures of an agent's mental maps at a tick
//! (`SPEC §6`, thesis figures 26 and 27).
//!
//! [`SnapshotObserver`] watches an in-process game: it turns the agents'
//! recording on a few ticks before each requested tick
//! (`Agent::set_recording`), keeps each agent's latest recorded decision,
//! and at a requested tick takes, for every agent, the decision it made at
//! that tick, or, when it is pausing, its latest one before. The
//! conversion into the neutral picture input of `peg_viz::snapshot`
//! happens here, so that `peg-viz` does not depend on the agent.

use crate::game::{InProcess, Observer};
use crate::referee::{Action, Tick};
use peg_agent::agent::PassSnapshot;
use peg_agent::perception::octant_bearing;
use peg_agent::{Intel, Snapshot, StepKind};
use peg_viz::snapshot::{
    CONTEXT_RADIUS, ContextCell, ContextPanel, MAP_CELLS, MapPanel, Offset, PassContent, PassMaps,
    PassRow, SnapshotPicture,
};
use peg_world::scenario::AgentRole;
use peg_world::{Cell, Scenario, TerrainView};

/// Recording starts this many ticks before a requested tick, so that an
/// agent pausing at it has its latest decision recorded (a move costs at
/// most 3 ticks, `SPEC §6.6`: the decision is at most 3 ticks old).
pub const LOOKBACK: u32 = 8;

const ROLES: [AgentRole; 3] = [AgentRole::Rover, AgentRole::Evader, AgentRole::Pursuer];

/// The systems each metarule fires (`SPEC §6.1`), for the picture's title.
const FIRES: [&str; 9] = [
    "FIS1, FIS3",
    "FIS1, FIS2, FIS3",
    "FIS1, FIS2",
    "FIS3",
    "FIS2, FIS3",
    "FIS2, FIS3",
    "FIS1, FIS3",
    "FIS1, FIS2, FIS3",
    "FIS1, FIS2",
];

/// One recorded decision.
#[derive(Debug, Clone)]
pub struct Decided {
    /// The tick it was made at.
    pub tick: u32,
    /// Where the agent stood when it decided.
    pub position: Cell,
    /// The agent's snapshot; `None` for an unwet step, which builds no maps.
    pub snapshot: Option<Snapshot>,
    /// What the referee told it.
    pub intel: Option<Intel>,
    /// What came of it.
    pub action: Action,
}

/// One requested picture: an agent at a tick.
#[derive(Debug, Clone)]
pub struct Taken {
    pub tick: u32,
    pub role: AgentRole,
    /// The agent did not decide at `tick` (pause or missed deadline).
    pub idle: Option<Action>,
    /// The decision shown; `None` when none was recorded.
    pub decision: Option<Decided>,
}

/// Watches a game for `--snapshot` ticks.
#[derive(Debug, Clone)]
pub struct SnapshotObserver {
    /// Requested ticks, ascending, without repeats.
    ticks: Vec<u32>,
    recording: bool,
    /// Each agent's cell at the end of the last tick (its cell when it decides).
    positions: Vec<(AgentRole, Cell)>,
    latest: Vec<(AgentRole, Decided)>,
    taken: Vec<Taken>,
    played: u32,
}

impl SnapshotObserver {
    /// An observer for `ticks` (1 for the first tick) of a game of `scenario`.
    pub fn new(ticks: &[u32], scenario: &Scenario) -> SnapshotObserver {
        let mut ticks = ticks.to_vec();
        ticks.sort_unstable();
        ticks.dedup();
        let positions = scenario
            .game_agents()
            .unwrap_or_default()
            .iter()
            .map(|a| (a.role, a.start))
            .collect();
        SnapshotObserver {
            ticks,
            recording: false,
            positions,
            latest: Vec::new(),
            taken: Vec::new(),
            played: 0,
        }
    }

    /// The pictures taken, in tick then role order.
    pub fn taken(&self) -> &[Taken] {
        &self.taken
    }

    /// Requested ticks the game did not reach.
    pub fn missing(&self) -> Vec<u32> {
        self.ticks
            .iter()
            .copied()
            .filter(|&t| t > self.played)
            .collect()
    }

    /// Ticks played (the last tick seen).
    pub fn played(&self) -> u32 {
        self.played
    }

    fn position(&self, role: AgentRole) -> Option<Cell> {
        self.positions
            .iter()
            .find(|(r, _)| *r == role)
            .map(|(_, c)| *c)
    }
}

impl Observer for SnapshotObserver {
    fn before_tick(&mut self, tick: u32, host: &mut InProcess<'_>) {
        let on = self
            .ticks
            .iter()
            .any(|&t| tick <= t && tick.saturating_add(LOOKBACK) >= t);
        if on != self.recording {
            for role in ROLES {
                if let Some(a) = host.agent_mut(role) {
                    a.set_recording(on);
                }
            }
            self.recording = on;
        }
    }

    fn after_tick(&mut self, tick: &Tick, host: &mut InProcess<'_>) {
        self.played = tick.tick;
        for a in tick.agents() {
            let idle = matches!(a.action, Action::Pause | Action::Missed);
            if !idle && self.recording {
                let d = Decided {
                    tick: tick.tick,
                    position: self.position(a.role).unwrap_or(a.position),
                    snapshot: host.agent_mut(a.role).and_then(|ag| ag.snapshot().cloned()),
                    intel: a.intel,
                    action: a.action,
                };
                self.latest.retain(|(r, _)| *r != a.role);
                self.latest.push((a.role, d));
            }
        }
        if self.ticks.binary_search(&tick.tick).is_ok() {
            for a in tick.agents() {
                let idle = matches!(a.action, Action::Pause | Action::Missed);
                self.taken.push(Taken {
                    tick: tick.tick,
                    role: a.role,
                    idle: idle.then_some(a.action),
                    decision: self
                        .latest
                        .iter()
                        .find(|(r, _)| *r == a.role)
                        .map(|(_, d)| d.clone()),
                });
            }
        }
        for a in tick.agents() {
            match self.positions.iter_mut().find(|(r, _)| *r == a.role) {
                Some((_, c)) => *c = a.position,
                None => self.positions.push((a.role, a.position)),
            }
        }
    }
}

/// The file name of a picture: `snapshot-TICK-ROLE.png`.
pub fn file_name(t: &Taken) -> String {
    format!("snapshot-{}-{}.png", t.tick, t.role.name())
}

/// The picture input for one taken snapshot. `label` names the scenario
/// (e.g. "preset `default`"), `view` is the game's terrain (for the
/// metazone panel).
pub fn picture(
    t: &Taken,
    scenario: &Scenario,
    view: TerrainView<'_>,
    label: &str,
) -> SnapshotPicture {
    let role = t.role.name();
    let agent = scenario
        .game_agents()
        .unwrap_or_default()
        .into_iter()
        .find(|a| a.role == t.role);
    let destination = agent.and_then(|a| a.destination);
    let idle_word = match t.idle {
        Some(Action::Missed) => "missed its deadline",
        _ => "pausing",
    };
    let Some(d) = &t.decision else {
        return undecided(t, scenario, label, idle_word);
    };
    let snap = d.snapshot.as_ref();
    let pos = snap.map_or(d.position, |s| s.position);
    let off = |c: Cell| -> Offset { (c.x - pos.x, c.y - pos.y) };
    let kind = snap.map_or_else(|| action_kind(d.action), |s| Some(s.kind));
    let kind_word = kind.map_or("no", StepKind::name);
    let metarule = metarule_text(snap);
    let when = match t.idle {
        None => String::new(),
        Some(_) => format!(" ({idle_word}: its decision of tick {})", d.tick),
    };
    let title = format!(
        "{role}, tick {}{when}: at {pos}, {metarule}, {kind_word} step",
        t.tick
    );

    // The final target and what the agent knew of its opponent.
    let opponent_role = match t.role {
        AgentRole::Evader => "pursuer",
        AgentRole::Pursuer => "evader",
        AgentRole::Rover => "",
    };
    let final_target = final_target(t.role, d, snap, destination);
    let intel_text = intel_text(d.intel, opponent_role);
    let target_arrow = target_arrow(final_target.map(off), d.intel);
    let target_text = target_text(t.role, final_target, d.intel, pos);
    let temp = snap.and_then(|s| s.temp_destination);
    let chosen = snap.and_then(|s| s.chosen).or_else(|| match d.action {
        Action::Moved { step, .. } => Some(pos.step(step)),
        Action::Rejected { target, .. } => Some(target),
        _ => None,
    });
    let outcome = outcome_text(&d.action, pos);
    let mut lines = vec![
        format!(
            "{label}, mode {}, seed {}  |  {target_text}  |  {intel_text}",
            scenario.mode.name(),
            scenario.seed
        ),
        format!(
            "temporary destination {}  |  chosen cell {}  |  {outcome}",
            temp.map_or("-".to_string(), |c| c.to_string()),
            chosen.map_or("-".to_string(), |c| c.to_string()),
        ),
    ];
    if t.idle.is_some() {
        lines.push(format!(
            "the {role} was {idle_word} at tick {}; shown: its latest decision, made at tick {} from {}",
            t.tick, d.tick, d.position
        ));
    }

    let ctx = PanelCtx {
        role: t.role,
        learns: scenario.mode.learns(),
        intel: d.intel,
    };
    let passes = match snap {
        None => no_maps(kind),
        Some(s) => passes(s, final_target, &ctx),
    };

    let opponent = match d.intel {
        Some(Intel::Sensed(c)) => Some((off(c), opponent_role.to_string())),
        _ => None,
    };
    SnapshotPicture {
        title,
        lines,
        role: role.into(),
        passes,
        temp: temp.map(off),
        chosen: chosen.map(off),
        opponent,
        context: Some(context(view, pos, target_arrow)),
    }
}

/// The picture of an agent that recorded no decision yet: its title and
/// the scenario line only.
fn undecided(t: &Taken, scenario: &Scenario, label: &str, idle_word: &str) -> SnapshotPicture {
    let role = t.role.name();
    SnapshotPicture {
        title: format!("{role}, tick {}: {idle_word}, no decision recorded", t.tick),
        lines: vec![format!(
            "{label}, mode {}, seed {}",
            scenario.mode.name(),
            scenario.seed
        )],
        role: role.into(),
        passes: Vec::new(),
        temp: None,
        chosen: None,
        opponent: None,
        context: None,
    }
}

/// The title's metarule: its number and what fires it.
fn metarule_text(snap: Option<&Snapshot>) -> String {
    snap.and_then(|s| s.metarule)
        .map_or("no metarule".to_string(), |m| {
            format!(
                "metarule {m} ({})",
                FIRES.get(m.wrapping_sub(1)).copied().unwrap_or("?")
            )
        })
}

/// The final target: the first pass's, else what the role aims at (the
/// sensed evader, its destination), else a greedy step's second pass's.
fn final_target(
    role: AgentRole,
    d: &Decided,
    snap: Option<&Snapshot>,
    destination: Option<Cell>,
) -> Option<Cell> {
    snap.and_then(|s| s.pass1.as_ref().map(|p| p.target))
        .or(match (role, d.intel) {
            (AgentRole::Pursuer, Some(Intel::Sensed(e))) => Some(e),
            (AgentRole::Pursuer, _) => None,
            _ => destination,
        })
        .or_else(|| {
            snap.filter(|s| s.kind == StepKind::Greedy)
                .and_then(|s| s.pass2.as_ref().map(|p| p.target))
        })
}

/// What the agent knew of its opponent, in words.
fn intel_text(intel: Option<Intel>, opponent_role: &str) -> String {
    match intel {
        None | Some(Intel::None) => "no opponent".to_string(),
        Some(Intel::Sensed(c)) => format!("{opponent_role} sensed at {c}"),
        Some(Intel::Octant { octant, age }) => format!(
            "{opponent_role} in octant {octant} ({:.0} deg), reported {age} decision{} ago",
            octant_bearing(octant),
            if age == 1 { "" } else { "s" }
        ),
    }
}

/// The context panel's arrow: to the final target (`target`, an offset
/// from the agent), else along a reported octant.
fn target_arrow(target: Option<Offset>, intel: Option<Intel>) -> Option<Offset> {
    target.or(match intel {
        Some(Intel::Octant { octant, .. }) => {
            let aim =
                Cell::new(0, 0).offset(peg_world::geometry::heading(octant_bearing(octant)) * 30.0);
            Some((aim.x, aim.y))
        }
        _ => None,
    })
}

/// The final target, in words.
fn target_text(
    role: AgentRole,
    final_target: Option<Cell>,
    intel: Option<Intel>,
    pos: Cell,
) -> String {
    match (role, final_target, intel) {
        (AgentRole::Pursuer, Some(c), Some(Intel::Octant { octant, .. })) => {
            format!("final target {c}: a point along the evader's octant {octant}")
        }
        (AgentRole::Pursuer, Some(c), _) => format!("final target {c}: the evader"),
        (AgentRole::Pursuer, None, _) => "final target: along the evader's octant".to_string(),
        (_, Some(c), _) => format!("final target {c}, {:.1} cells away", pos.distance(c)),
        (_, None, _) => "no final target".to_string(),
    }
}

/// What came of the decision, in words.
fn outcome_text(action: &Action, pos: Cell) -> String {
    match *action {
        Action::Moved { step, pause, .. } => format!(
            "moved {step:?} to {}{}",
            pos.step(step),
            if pause > 0 {
                format!(
                    ", then paused {pause} tick{}",
                    if pause == 1 { "" } else { "s" }
                )
            } else {
                String::new()
            }
        ),
        Action::NoMove { .. } => "no legal move and nothing to backtrack to: stayed".into(),
        Action::Rejected { target, reason, .. } => format!(
            "proposed {target}, rejected by the referee ({})",
            reason.describe()
        ),
        Action::Refused { reason } => {
            format!("answer refused by the referee ({})", reason.describe())
        }
        Action::Pause | Action::Missed => "no decision".into(),
    }
}

/// The maps panel of a decision with no snapshot: why there are none.
fn no_maps(kind: Option<StepKind>) -> Vec<PassRow> {
    vec![PassRow {
        heading: "No maps".into(),
        content: PassContent::Missing(match kind {
            Some(StepKind::Unwet) => "unwet step: backing out of a wetted window \
                 along its own path (SPEC 6.5); no maps are built"
                .into(),
            _ => "the agent recorded no maps for this decision".into(),
        }),
    }]
}

struct PanelCtx {
    role: AgentRole,
    learns: bool,
    intel: Option<Intel>,
}

fn action_kind(a: Action) -> Option<StepKind> {
    match a {
        Action::Moved { kind, .. } | Action::NoMove { kind } | Action::Rejected { kind, .. } => {
            Some(kind)
        }
        Action::Pause | Action::Missed | Action::Refused { .. } => None,
    }
}

/// The two rows of the picture: pass 1 and pass 2 (or the greedy step).
fn passes(s: &Snapshot, final_target: Option<Cell>, ctx: &PanelCtx) -> Vec<PassRow> {
    let at = |c: Option<Cell>| c.map_or("?".to_string(), |c| c.to_string());
    let off = |c: Cell| -> Offset { (c.x - s.position.x, c.y - s.position.y) };
    let greedy = s.pass1.is_none() && s.kind != StepKind::Fuzzy && s.metarule.is_none();
    let row1 = PassRow {
        heading: format!("Pass 1: target = final target {}", at(final_target)),
        content: match &s.pass1 {
            Some(p) => PassContent::Maps(pass_maps(p, off(p.target), false, false, ctx)),
            None if greedy => PassContent::Missing(
                "greedy step: no obstacle in the 9 x 9, so no fuzzy passes (SPEC 6.5)".into(),
            ),
            None => PassContent::Missing("pass 1 was not recorded".into()),
        },
    };
    let row2 = match &s.pass2 {
        Some(p) if greedy => PassRow {
            heading: format!(
                "Greedy step: target = final target {}, scored on the fused map",
                at(Some(p.target))
            ),
            content: PassContent::Maps(pass_maps(p, off(p.target), true, true, ctx)),
        },
        Some(p) => PassRow {
            heading: format!(
                "Pass 2: target = temporary destination {}, choice in the 3 x 3",
                p.target
            ),
            content: PassContent::Maps(pass_maps(p, off(p.target), true, false, ctx)),
        },
        None if greedy => PassRow {
            heading: "Greedy step".into(),
            content: PassContent::Missing(format!(
                "no maps: each neighbour is scored by its distance to the target {} (SPEC 6.5)",
                at(final_target)
            )),
        },
        None => PassRow {
            heading: "Pass 2".into(),
            content: PassContent::Missing(if s.temp_destination.is_none() {
                "no temporary destination (every cell of the 9 x 9 forbidden): backtrack (SPEC 6.4)"
                    .into()
            } else {
                "pass 2 was not recorded".into()
            }),
        },
    };
    vec![row1, row2]
}

/// The panels of one pass: the five maps and the fused one.
fn pass_maps(
    p: &PassSnapshot,
    target: Offset,
    second: bool,
    greedy: bool,
    ctx: &PanelCtx,
) -> PassMaps {
    let not_fired = "no fired system produced it (SPEC 6.1)";
    if greedy {
        // The agent keeps only the fused map of a greedy step.
        return PassMaps {
            panels: vec![MapPanel::present("fused", p.fused).with_note(
                "0.4 direction + 0.6 probability (FIS4), or probability alone (FIS5), \
                 SPEC 6.3; the agent keeps only this map for greedy steps",
            )],
            forbidden: p.forbidden,
            target,
            movement_zone: true,
            mark_chosen: true,
        };
    }
    let m = &p.maps;
    let map = |name: &str, v: Option<[f64; MAP_CELLS]>, why: &str| match v {
        Some(v) => MapPanel::present(name, v),
        None => MapPanel::absent(name, why),
    };
    let probability_why = match (ctx.role, ctx.intel) {
        (AgentRole::Evader, None | Some(Intel::None)) => "no pursuer intel",
        (AgentRole::Evader, _) => "FIS4/FIS5 did not fire",
        _ => "evader only (FIS4, FIS5)",
    };
    let probability_name = match ctx.intel {
        Some(Intel::Sensed(_)) if ctx.role == AgentRole::Evader => "probability FIS5",
        Some(Intel::Octant { .. }) if ctx.role == AgentRole::Evader => "probability FIS4",
        _ => "probability",
    };
    let learning_why = if ctx.learns {
        "not built for this step"
    } else {
        "learning modes only"
    };
    let fused_note = "weighted mean of the maps present, renormalised (SPEC 6.3)";
    PassMaps {
        panels: vec![
            map("direction", m.direction, not_fired),
            map("separation", m.separation, not_fired),
            map("climb", m.climb, not_fired),
            map(probability_name, m.probability, probability_why),
            map("learning", m.learning, learning_why),
            MapPanel::present("fused", p.fused).with_note(fused_note),
        ],
        forbidden: p.forbidden,
        target,
        movement_zone: second,
        mark_chosen: second,
    }
}

/// The metazone around `pos` as the picture's context panel.
fn context(view: TerrainView<'_>, pos: Cell, target: Option<Offset>) -> ContextPanel {
    let r = CONTEXT_RADIUS;
    let mut cells = Vec::with_capacity(((2 * r + 1) * (2 * r + 1)) as usize);
    for dy in -r..=r {
        for dx in -r..=r {
            let c = Cell::new(pos.x + dx, pos.y + dy);
            cells.push(if view.contains(c) {
                ContextCell {
                    on_grid: true,
                    height: view.height_at(c),
                    region: view.region(c),
                    obstacle: view.obstacle(c),
                }
            } else {
                ContextCell {
                    on_grid: false,
                    height: 0.0,
                    region: peg_world::Region::NoGo,
                    obstacle: None,
                }
            });
        }
    }
    ContextPanel { cells, target }
}
