//! `peg._peg`: one game of peg held by a Python object, stepped one tick
//! at a time, with some seats played by peg's own agents and the others
//! by moves handed in from Python (docs/python.md).
//!
//! Owns: the game's terrain, referee and in-process agents, the
//! observation a Python seat gets (exactly the referee's observation plus
//! its 15 x 15 window) and the translation of a Python action into a
//! proposal. Must not: decide anything for a Python seat, change a rule
//! of the referee, or know about PettingZoo or Gymnasium (the Python
//! package `peg` does).

use peg_agent::{Intel, Observation, StepKind};
use peg_game::game::InProcess;
use peg_game::referee::{Action, PlayerFault, Players, Proposal, Referee};
use peg_world::scenario::{AgentRole, Mode, Policy};
use peg_world::{Cell, Move, Scenario, Terrain, TerrainView};
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBytes, PyDict};
use self_cell::self_cell;

/// Half the side of an agent's window: 15 x 15 cells (`SPEC §3`, the metazone).
const RADIUS: i32 = 7;
/// Cells on a side of the window.
const SIDE: usize = 2 * RADIUS as usize + 1;
/// The action that stays in place (0..8 are the moves, `Move::ALL` order).
const STAY: u8 = 8;

/// A game in progress: the referee and peg's agents, both over the terrain.
struct Live<'t> {
    view: TerrainView<'t>,
    referee: Referee<'t>,
    host: InProcess<'t>,
    /// The last observation each Python seat got, by role index.
    last: [Option<Observation>; 3],
}

self_cell!(
    struct Session {
        owner: Terrain,
        #[not_covariant]
        dependent: Live,
    }
);

/// The referee's players for one tick: peg's agents answer for their
/// seats, the Python seats' moves are handed over as they are.
struct Mixed<'a, 't> {
    host: &'a mut InProcess<'t>,
    external: &'a [(AgentRole, Option<Move>, bool)],
    /// Each seat's `delay_high` this tick, by role index.
    delay_high: [bool; 3],
}

impl Players for Mixed<'_, '_> {
    fn decide(&mut self, role: AgentRole, obs: &Observation) -> Result<Proposal, PlayerFault> {
        let p = match self.external.iter().find(|(r, _, _)| *r == role) {
            // No own violation count: the referee's reference count is the
            // one a Python seat has.
            Some(&(_, m, delay_high)) => Ok(Proposal {
                target: m.map(|m| obs.position.step(m)),
                kind: StepKind::External,
                violations: 0,
                delay_high,
            }),
            None => self.host.decide(role, obs),
        };
        if let Ok(p) = &p {
            self.delay_high[role_index(role)] = p.delay_high;
        }
        p
    }
}

fn role_of(name: &str) -> PyResult<AgentRole> {
    match name {
        "rover" => Ok(AgentRole::Rover),
        "evader" => Ok(AgentRole::Evader),
        "pursuer" => Ok(AgentRole::Pursuer),
        _ => Err(PyValueError::new_err(format!(
            "unknown agent `{name}`: expected `rover`, `evader` or `pursuer`"
        ))),
    }
}

fn role_index(r: AgentRole) -> usize {
    match r {
        AgentRole::Rover => 0,
        AgentRole::Evader => 1,
        AgentRole::Pursuer => 2,
    }
}

fn err(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// One game of peg, stepped from Python.
///
/// `Game(scenario=None, preset=None, mode=None, seed=None, max_ticks=None,
/// python=[...], policies={...})`: `scenario` is the path of a scenario
/// file (TOML), else the built-in `preset` (`default` when neither);
/// `python` names the seats whose moves come from Python; `policies`
/// gives peg's seats a policy (`fuzzy`, `greedy`, `dstar`).
#[pyclass(module = "peg._peg", unsendable)]
struct Game {
    scenario: Scenario,
    label: String,
    python: Vec<AgentRole>,
    session: Option<Session>,
}

#[pymethods]
impl Game {
    #[new]
    #[pyo3(signature = (scenario=None, preset=None, mode=None, seed=None, max_ticks=None, python=Vec::new(), policies=None))]
    fn new(
        scenario: Option<std::path::PathBuf>,
        preset: Option<&str>,
        mode: Option<&str>,
        seed: Option<u64>,
        max_ticks: Option<u32>,
        python: Vec<String>,
        policies: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Game> {
        let (mut s, label) = match (scenario, preset) {
            (Some(_), Some(_)) => {
                return Err(PyValueError::new_err(
                    "give a scenario or a preset, not both",
                ));
            }
            (Some(path), None) => (
                Scenario::load(&path).map_err(err)?,
                path.display().to_string(),
            ),
            (None, name) => {
                let name = name.unwrap_or("default");
                (
                    Scenario::preset(name).map_err(err)?,
                    format!("preset `{name}`"),
                )
            }
        };
        if let Some(m) = mode {
            s.mode = m.parse::<Mode>().map_err(err)?;
        }
        if let Some(seed) = seed {
            s.seed = seed;
        }
        if let Some(t) = max_ticks {
            if t == 0 {
                return Err(PyValueError::new_err("max_ticks must be at least 1"));
            }
            s.max_ticks = t;
        }
        if let Some(p) = policies {
            for (k, v) in p.iter() {
                let role = role_of(&k.extract::<String>()?)?;
                let policy: Policy = v.extract::<String>()?.parse().map_err(err)?;
                let spec = match role {
                    AgentRole::Rover => &mut s.agents.rover,
                    AgentRole::Evader => &mut s.agents.evader,
                    AgentRole::Pursuer => &mut s.agents.pursuer,
                };
                match spec {
                    Some(a) => a.policy = policy,
                    None => {
                        return Err(PyValueError::new_err(format!(
                            "policies: the scenario has no {}",
                            role.name()
                        )));
                    }
                }
            }
        }
        s.check(&label).map_err(err)?;
        let playing: Vec<AgentRole> = s
            .game_agents()
            .map_err(|(f, m)| err(format!("{f}: {m}")))?
            .iter()
            .map(|a| a.role)
            .collect();
        let mut seats = Vec::new();
        for name in python {
            let role = role_of(&name)?;
            if !playing.contains(&role) {
                return Err(PyValueError::new_err(format!(
                    "`{name}` does not play in mode `{}` (agents: {})",
                    s.mode.name(),
                    playing
                        .iter()
                        .map(|r| r.name())
                        .collect::<Vec<_>>()
                        .join(", ")
                )));
            }
            if !seats.contains(&role) {
                seats.push(role);
            }
        }
        Ok(Game {
            scenario: s,
            label,
            python: seats,
            session: None,
        })
    }

    /// Starts the game anew; `seed` replaces the scenario's (and, on the
    /// `default` scenario, draws a new terrain).
    #[pyo3(signature = (seed=None))]
    fn reset(&mut self, seed: Option<u64>) -> PyResult<()> {
        if let Some(seed) = seed {
            self.scenario.seed = seed;
        }
        let terrain = peg_world::build_terrain(&self.scenario, &self.label).map_err(err)?;
        let (scenario, label) = (&self.scenario, &self.label);
        let session = Session::try_new(terrain, |t| {
            let view = t.view();
            let referee = peg_game::game::referee_for(scenario, view, label).map_err(err)?;
            let host = InProcess::new(scenario, view, label).map_err(err)?;
            Ok::<_, PyErr>(Live {
                view,
                referee,
                host,
                last: [None; 3],
            })
        })?;
        self.session = Some(session);
        self.prepare()?;
        Ok(())
    }

    /// The agents of this game, in role order.
    fn agents(&self) -> PyResult<Vec<&'static str>> {
        let a = self
            .scenario
            .game_agents()
            .map_err(|(f, m)| err(format!("{f}: {m}")))?;
        Ok(a.iter().map(|a| a.role.name()).collect())
    }

    /// The seats played from Python.
    fn python_agents(&self) -> Vec<&'static str> {
        self.python.iter().map(|r| r.name()).collect()
    }

    /// `(width, height)` of the terrain.
    fn size(&self) -> PyResult<(u32, u32)> {
        let s = self.live()?;
        Ok(s.with_dependent(|_, l| (l.view.width(), l.view.height())))
    }

    /// What `role` knows now: the referee's observation of the coming
    /// tick and its 15 x 15 window. A dict: `heights` (bytes, 225 f32
    /// little-endian), `regions`, `obstacles` (bytes, 225 u8), rows from
    /// the south (`dy` = -7) to the north, each west to east; `position`
    /// `(x, y)`; `destination` `(dx, dy)` or None; `opponent` one of
    /// `("none",)`, `("sensed", dx, dy)`, `("octant", octant, age)`;
    /// `pausing` (True: this tick it pays the pace of its last move and
    /// its action is not asked); `tick`.
    fn observe<'py>(&self, py: Python<'py>, role: &str) -> PyResult<Bound<'py, PyDict>> {
        let role = role_of(role)?;
        let s = self.live()?;
        s.with_dependent(|_, l| {
            let obs = l.last[role_index(role)].ok_or_else(|| {
                PyValueError::new_err(format!(
                    "`{}` is not a Python seat of this game",
                    role.name()
                ))
            })?;
            let position = l.referee.position(role).unwrap_or(obs.position);
            let pausing = !l.referee.pending().iter().any(|(r, _)| *r == role);
            window_dict(py, l.view, &obs, position, pausing)
        })
    }

    /// Plays one tick. `actions` maps each Python seat that decides this
    /// tick to 0..8 (a move, `E, NE, N, NW, W, SW, S, SE`) or 8 (stay:
    /// no move, which ends a single game `stuck`, as for any agent), or to
    /// `(action, delay_high)` (`delay_high`: the move costs one more tick,
    /// as an agent's high time-delay output makes it); the actions of
    /// pausing seats may be left out and are ignored. Returns the tick's
    /// record: `tick`, `outcome` (None while the game goes on) and, per
    /// agent, `action` (`moved`, `pause`, `no_move`, `rejected`, ...),
    /// `move` (the action index of the move made, else None), `delay_high`
    /// (the move was slowed by its time-delay output), `position`,
    /// `reference_violations` of its move; `native_ns`, the time the
    /// referee's step took, peg's agents' decisions included.
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: &Bound<'py, PyDict>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let mut external = Vec::with_capacity(self.python.len());
        let pending: Vec<AgentRole> = self
            .live()?
            .with_dependent(|_, l| l.referee.pending().iter().map(|(r, _)| *r).collect());
        for (k, v) in actions.iter() {
            let name: String = k.extract()?;
            let role = role_of(&name)?;
            if !self.python.contains(&role) {
                return Err(PyValueError::new_err(format!(
                    "`{name}` is not a Python seat of this game"
                )));
            }
            // An int, or `(int, delay_high)`: a replayed agent's move with
            // the pace its own time-delay output gave it (`SPEC §6.6`).
            let (a, delay_high): (i64, bool) = match v.extract::<i64>() {
                Ok(a) => (a, false),
                Err(_) => v.extract().map_err(|_| {
                    PyValueError::new_err(format!(
                        "action of `{name}`: expected an int in 0..=8 (or `(int, delay_high)`)"
                    ))
                })?,
            };
            let m = match u8::try_from(a) {
                Ok(STAY) => None,
                Ok(i) if (i as usize) < Move::ALL.len() => Some(Move::ALL[i as usize]),
                _ => {
                    return Err(PyValueError::new_err(format!(
                        "action of `{name}`: {a} is outside the action space 0..=8"
                    )));
                }
            };
            external.push((role, m, delay_high));
        }
        for r in &self.python {
            if pending.contains(r) && !external.iter().any(|(e, _, _)| e == r) {
                return Err(PyValueError::new_err(format!(
                    "`{}` decides this tick: give its action",
                    r.name()
                )));
            }
        }
        let session = self.session.as_mut().ok_or_else(not_started)?;
        let tick = session.with_dependent_mut(|_, l| {
            if let Some(o) = l.referee.outcome() {
                return Err(PyRuntimeError::new_err(format!(
                    "the game is over ({}): call reset()",
                    o.name()
                )));
            }
            let mut players = Mixed {
                host: &mut l.host,
                external: &external,
                delay_high: [false; 3],
            };
            let started = std::time::Instant::now();
            let tick = l
                .referee
                .step(&mut players)
                .map_err(|e| PyRuntimeError::new_err(e.to_string()))?;
            Ok((tick, players.delay_high, started.elapsed()))
        })?;
        let (tick, delay_high, native) = tick;
        self.prepare()?;
        let d = PyDict::new(py);
        d.set_item("tick", tick.tick)?;
        d.set_item("native_ns", native.as_nanos() as u64)?;
        d.set_item("outcome", tick.outcome.map(|o| o.name()))?;
        let agents = PyDict::new(py);
        for a in tick.agents() {
            let rec = PyDict::new(py);
            let (name, refs, step) = match a.action {
                Action::Pause => ("pause", 0, None),
                Action::Missed => ("missed", 0, None),
                Action::NoMove { .. } => ("no_move", 0, None),
                Action::Refused { .. } => ("refused", 0, None),
                Action::Rejected { .. } => ("rejected", 0, None),
                Action::Moved {
                    reference, step, ..
                } => ("moved", reference.total, Some(step.index())),
            };
            rec.set_item("action", name)?;
            rec.set_item("move", step)?;
            rec.set_item(
                "delay_high",
                step.is_some() && delay_high[role_index(a.role)],
            )?;
            rec.set_item("position", (a.position.x, a.position.y))?;
            rec.set_item("reference_violations", refs)?;
            agents.set_item(a.role.name(), rec)?;
        }
        d.set_item("agents", agents)?;
        Ok(d)
    }

    /// How the game ended (`captured`, `reached`, `timeout`, `stuck`), or None.
    fn outcome(&self) -> PyResult<Option<&'static str>> {
        Ok(self
            .live()?
            .with_dependent(|_, l| l.referee.outcome().map(|o| o.name())))
    }

    /// Ticks played.
    fn tick(&self) -> PyResult<u32> {
        Ok(self.live()?.with_dependent(|_, l| l.referee.tick()))
    }

    /// Where `role` is now, `(x, y)`.
    fn position(&self, role: &str) -> PyResult<(i32, i32)> {
        let role = role_of(role)?;
        self.live()?.with_dependent(|_, l| {
            l.referee
                .position(role)
                .map(|c| (c.x, c.y))
                .ok_or_else(|| PyValueError::new_err(format!("`{}` does not play", role.name())))
        })
    }

    /// `trajectory_hash` of the ticks so far, as in `result.json`.
    fn trajectory_hash(&self) -> PyResult<String> {
        Ok(self
            .live()?
            .with_dependent(|_, l| l.referee.trajectory_hash()))
    }

    /// The map with each agent's cell and destination: `(rgb bytes,
    /// width, height)`, rows from the top of the picture.
    fn render<'py>(&self, py: Python<'py>) -> PyResult<(Bound<'py, PyBytes>, u32, u32)> {
        let img = self.live()?.with_dependent(|_, l| {
            let mut markers = Vec::new();
            for t in l.referee.tallies() {
                markers.push(peg_viz::Marker::new(
                    t.position,
                    peg_viz::MarkerKind::Start,
                    t.role.name(),
                ));
                if let Some(d) = t.destination {
                    markers.push(peg_viz::Marker::new(
                        d,
                        peg_viz::MarkerKind::Destination,
                        format!("{} destination", t.role.name()),
                    ));
                }
            }
            peg_viz::terrain_map(l.view, &markers)
        });
        let (w, h) = img.dimensions();
        Ok((PyBytes::new(py, img.as_raw()), w, h))
    }
}

impl Game {
    fn live(&self) -> PyResult<&Session> {
        self.session.as_ref().ok_or_else(not_started)
    }

    /// The next tick's observations, kept for the Python seats (a seat
    /// that pauses keeps its last one).
    fn prepare(&mut self) -> PyResult<()> {
        let python = &self.python;
        let session = self.session.as_mut().ok_or_else(not_started)?;
        session.with_dependent_mut(|_, l| {
            for (role, o) in l.referee.prepare() {
                if python.contains(role) {
                    l.last[role_index(*role)] = Some(*o);
                }
            }
        });
        Ok(())
    }
}

fn not_started() -> PyErr {
    PyRuntimeError::new_err("the game has not started: call reset() first")
}

/// The observation dict of [`Game::observe`].
fn window_dict<'py>(
    py: Python<'py>,
    view: TerrainView<'_>,
    obs: &Observation,
    position: Cell,
    pausing: bool,
) -> PyResult<Bound<'py, PyDict>> {
    let mut heights = Vec::with_capacity(SIDE * SIDE * 4);
    let mut regions = Vec::with_capacity(SIDE * SIDE);
    let mut obstacles = Vec::with_capacity(SIDE * SIDE);
    for dy in -RADIUS..=RADIUS {
        for dx in -RADIUS..=RADIUS {
            let c = Cell::new(position.x + dx, position.y + dy);
            heights.extend_from_slice(&view.height_at(c).to_le_bytes());
            regions.push(view.region(c).code());
            obstacles.push(view.index(c).map_or(0, |i| view.obstacles()[i]));
        }
    }
    let d = PyDict::new(py);
    d.set_item("heights", PyBytes::new(py, &heights))?;
    d.set_item("regions", PyBytes::new(py, &regions))?;
    d.set_item("obstacles", PyBytes::new(py, &obstacles))?;
    d.set_item("position", (position.x, position.y))?;
    d.set_item(
        "destination",
        obs.destination
            .map(|c| (c.x - position.x, c.y - position.y)),
    )?;
    let opponent = match obs.opponent {
        Intel::None => ("none".into_pyobject(py)?,).into_pyobject(py)?.into_any(),
        Intel::Sensed(c) => ("sensed", c.x - position.x, c.y - position.y)
            .into_pyobject(py)?
            .into_any(),
        Intel::Octant { octant, age } => ("octant", octant, age).into_pyobject(py)?.into_any(),
    };
    d.set_item("opponent", opponent)?;
    d.set_item("pausing", pausing)?;
    d.set_item("tick", obs.tick)?;
    Ok(d)
}

/// The native half of the `peg` Python package.
#[pymodule]
fn _peg(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Game>()?;
    m.add("WINDOW", SIDE)?;
    m.add("STAY", STAY)?;
    m.add(
        "MOVES",
        Move::ALL.iter().map(|m| m.delta()).collect::<Vec<_>>(),
    )?;
    Ok(())
}
