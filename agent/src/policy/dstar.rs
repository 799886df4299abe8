//! The `dstar` policy (`docs/policies.md`): D* Lite (Koenig and Likhachev,
//! "D* Lite", AAAI 2002; the optimised version, searching backwards from
//! the goal so that the agent's moves keep the search tree) over the
//! agent's known map (`crate::known`, with its costs: obstacles cost
//! [`PENALTY`] more within Chebyshev [`SEPARATION`], the planner's stand-in
//! for the separation radii of `SPEC §6.2`, which it cannot know before it
//! is there); or, with `decision.dstar_costs = "route"`, over the fuzzy
//! agent's route costs (`crate::route`: the reference radii, the route's
//! penalty scaled by the coverage of the known map), the replanner to
//! hold that agent against.
//!
//! Restarts (`docs/processes.md`, "Restarts"): a restored agent rebuilds
//! the known map from its `AgentState`. The move is then a pure function of
//! the known map, the agent's cell and the goal: the search runs until the
//! agent's cell is settled and every open key lies above it, so that every
//! neighbour on a least-cost path holds its exact cost-to-goal, and the
//! move is the neighbour of least step cost plus cost-to-goal, ties to the
//! first in the move order of `SPEC §1`. An incremental search and one from
//! scratch give the same move; the tests check it decision by decision, and
//! against a Dijkstra search of the same known map.

use super::greedy::{self, Heading};
use crate::agent::{Agent, AgentConfig};
use crate::known::{BLOCKED, INF, KnownMap, heuristic};
pub use crate::known::{DIAGONAL_COST, GO_COST, PENALTY, SEPARATION, SLOW_GO_COST};
use crate::network::Network;
use crate::observation::{Decision, Observation, StepKind};
use crate::route::Penalty;
use crate::window::Window;
use peg_world::scenario::DstarCosts;
use peg_world::{Cell, Move};
use std::cmp::Reverse;
use std::collections::BinaryHeap;

/// Room reserved in the open list; past [`OPEN_COMPACT`] entries, the
/// stale ones are dropped after a search.
const OPEN_CAPACITY: usize = 1 << 14;
const OPEN_COMPACT: usize = 1 << 16;
/// A reset bound for the key modifier `km`: far below overflow.
const KM_LIMIT: u32 = 1 << 30;

type Key = (u32, u32);

/// D* Lite over the known map, on dense per-cell arrays allocated at the
/// first decision (zeroed memory: pages are touched only where the agent
/// looks and searches). A search's cells are valid while their stamp is
/// the search's generation, so a new goal starts a new search in O(1).
/// The open list is a binary heap with lazy deletion: an entry is live
/// while its version is the cell's (odd versions are open).
#[derive(Debug)]
pub(crate) struct Planner {
    pub(crate) map: KnownMap,
    g: Vec<u32>,
    rhs: Vec<u32>,
    stamp: Vec<u32>,
    version: Vec<u32>,
    generation: u32,
    /// `(k1, k2, cell, version)`, least first; ties go to the lower cell index.
    open: BinaryHeap<Reverse<(u32, u32, u32, u32)>>,
    km: u32,
    goal: Option<Cell>,
    /// The agent's cell at the last search (D* Lite's `s_last`).
    last: Cell,
    /// `decision.dstar_costs = "route"`: the route's penalty curve, which
    /// sets the map's penalty from its coverage at every look.
    scaling: Option<Penalty>,
}

impl Default for Planner {
    /// No grid yet: [`Planner::look`] allocates at the first decision.
    fn default() -> Planner {
        Planner {
            map: KnownMap::default(),
            g: Vec::new(),
            rhs: Vec::new(),
            stamp: Vec::new(),
            version: Vec::new(),
            generation: 0,
            open: BinaryHeap::new(),
            km: 0,
            goal: None,
            last: Cell::new(0, 0),
            scaling: None,
        }
    }
}

impl Planner {
    /// A planner over the fuzzy agent's route costs: obstacles of type 1
    /// and 2 get the separation radii `radii`, each covering radius costs
    /// what `penalty` gives for the known map's coverage.
    pub(crate) fn with_costs(radii: [i32; 2], penalty: Penalty) -> Planner {
        Planner {
            map: KnownMap::with_costs(radii, penalty.base),
            scaling: Some(penalty),
            ..Planner::default()
        }
    }

    /// Allocates the arrays for the window's grid (once) and adds its
    /// metazone to the known map, or rebuilds the known map from `memory`
    /// (after a restore).
    pub(crate) fn look(&mut self, w: &Window<'_>, rebuild: Option<&crate::agent::Memory>) {
        if self.map.look(w, rebuild) {
            let n = self.map.len();
            *self = Planner {
                map: std::mem::take(&mut self.map),
                g: vec![0; n],
                rhs: vec![0; n],
                stamp: vec![0; n],
                version: vec![0; n],
                open: BinaryHeap::with_capacity(OPEN_CAPACITY),
                scaling: self.scaling,
                ..Planner::default()
            };
        }
        if rebuild.is_some() {
            // A rebuilt map invalidates the search.
            self.goal = None;
        }
        if let Some(curve) = self.scaling {
            let p = curve.at(self.map.coverage());
            if p != self.map.penalty() {
                // Every covered cell's cost changed: a new search, so the
                // move stays a function of the known map alone.
                self.map.set_penalty(p);
                self.goal = None;
            }
        }
    }

    /// The nearest cell of the grid (an aim point may lie beyond the edge).
    pub(crate) fn clamp(&self, c: Cell) -> Cell {
        self.map.clamp(c)
    }

    fn index(&self, c: Cell) -> Option<usize> {
        self.map.index(c)
    }

    fn cell(&self, i: usize) -> Cell {
        self.map.cell(i)
    }

    fn enter_cost(&self, i: usize) -> u32 {
        self.map.enter_cost(i)
    }

    fn step_cost(&self, m: Move, to: usize) -> u32 {
        self.map.step_cost(m, to)
    }

    fn g(&self, i: usize) -> u32 {
        if self.stamp[i] == self.generation {
            self.g[i]
        } else {
            INF
        }
    }

    fn rhs(&self, i: usize) -> u32 {
        if self.stamp[i] == self.generation {
            self.rhs[i]
        } else {
            INF
        }
    }

    /// Makes cell `i` part of this search (cost-to-goal unknown, not open).
    fn touch(&mut self, i: usize) {
        if self.stamp[i] != self.generation {
            self.stamp[i] = self.generation;
            self.g[i] = INF;
            self.rhs[i] = INF;
            self.version[i] = 0;
        }
    }

    fn key(&self, i: usize, start: Cell) -> Key {
        let m = self.g(i).min(self.rhs(i));
        if m == INF {
            return (INF, INF);
        }
        let k1 = m
            .saturating_add(heuristic(start, self.cell(i)))
            .saturating_add(self.km);
        (k1, m)
    }

    /// Puts (or moves) cell `i` in the open list with key `k`.
    fn push(&mut self, i: usize, k: Key) {
        let v = &mut self.version[i];
        *v = if *v % 2 == 1 {
            v.wrapping_add(2)
        } else {
            v.wrapping_add(1)
        };
        let v = *v;
        self.open.push(Reverse((k.0, k.1, i as u32, v)));
    }

    fn remove(&mut self, i: usize) {
        if self.version[i] % 2 == 1 {
            self.version[i] = self.version[i].wrapping_add(1);
        }
    }

    /// The least live entry of the open list, stale ones dropped.
    fn top(&mut self) -> Option<(Key, usize)> {
        while let Some(&Reverse((k1, k2, i, v))) = self.open.peek() {
            let i = i as usize;
            if self.stamp[i] == self.generation && self.version[i] == v {
                return Some(((k1, k2), i));
            }
            self.open.pop();
        }
        None
    }

    /// The one-step lookahead `rhs` of cell `i` (not the goal's, which is 0).
    fn lookahead(&mut self, i: usize) {
        let c = self.cell(i);
        if Some(c) == self.goal {
            return;
        }
        let mut best = INF;
        if self.map.known[i] != BLOCKED {
            for m in Move::ALL {
                let Some(j) = self.index(c.step(m)) else {
                    continue;
                };
                best = best.min(self.step_cost(m, j).saturating_add(self.g(j)));
            }
        }
        self.rhs[i] = best;
    }

    /// Cell `i` in the open list with its key if it is locally
    /// inconsistent, out of it otherwise.
    fn queue(&mut self, i: usize, start: Cell) {
        self.remove(i);
        if self.g[i] != self.rhs[i] {
            let k = self.key(i, start);
            self.push(i, k);
        }
    }

    /// D* Lite's UpdateVertex.
    fn update_vertex(&mut self, i: usize, start: Cell) {
        self.touch(i);
        self.lookahead(i);
        self.queue(i, start);
    }

    fn update_around(&mut self, i: usize, start: Cell) {
        let c = self.cell(i);
        for m in Move::ALL {
            if let Some(j) = self.index(c.step(m)) {
                self.update_vertex(j, start);
            }
        }
    }

    /// Expands cell `u` (optimised D* Lite, Koenig and Likhachev 2002,
    /// fig. 4): a lowered cost-to-goal lowers the neighbours' lookahead
    /// directly; a raised one recomputes only the neighbours that relied
    /// on the old value.
    fn expand(&mut self, u: usize, start: Cell) {
        let cu = self.cell(u);
        if self.g[u] > self.rhs[u] {
            self.g[u] = self.rhs[u];
            let gu = self.g[u];
            for m in Move::ALL {
                let Some(s) = self.index(cu.step(m)) else {
                    continue;
                };
                self.touch(s);
                if Some(self.cell(s)) != self.goal && self.map.known[s] != BLOCKED {
                    // The move from s to u is diagonal when m is.
                    let via = self.step_cost(m, u).saturating_add(gu);
                    if via < self.rhs[s] {
                        self.rhs[s] = via;
                        self.queue(s, start);
                    }
                }
            }
        } else {
            let old = self.g[u];
            self.g[u] = INF;
            for m in Move::ALL {
                let Some(s) = self.index(cu.step(m)) else {
                    continue;
                };
                self.touch(s);
                if self.rhs[s] == self.step_cost(m, u).saturating_add(old) {
                    self.lookahead(s);
                    self.queue(s, start);
                }
            }
            self.lookahead(u);
            self.queue(u, start);
        }
    }

    /// A new search towards `goal` from `start`.
    fn reset(&mut self, goal: Cell, start: Cell) {
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.fill(0);
            self.generation = 1;
        }
        self.open.clear();
        self.km = 0;
        self.last = start;
        self.goal = Some(goal);
        if let Some(gi) = self.index(goal) {
            self.touch(gi);
            self.rhs[gi] = 0;
            let k = self.key(gi, start);
            self.push(gi, k);
        }
    }

    /// Cell `i` holds its exact cost-to-goal: it is locally consistent and
    /// the least key of the open list is above its own in the first part
    /// (Lifelong Planning A*: a consistent cell whose key is below every
    /// open key is exact; so is every cell whose exact key is, which takes
    /// in every neighbour of the agent on a least-cost path).
    fn settled(&self, i: usize, top: Option<Key>, start: Cell) -> bool {
        self.g(i) == self.rhs(i) && top.is_none_or(|t| t.0 > self.key(i, start).0)
    }

    /// D* Lite's ComputeShortestPath, until every cell of `targets` is
    /// settled: with the agent's cell alone, every neighbour on a
    /// least-cost path holds its exact cost too, which fixes the move
    /// whatever the search's history.
    fn compute(&mut self, start: Cell, targets: &[usize]) {
        // A bound that a correct search never reaches (each cell is
        // expanded at most twice per search), against an endless loop.
        let mut budget = 8 * self.map.len() + 1024;
        while budget > 0 {
            budget -= 1;
            let top = self.top();
            let top_key = top.map(|(k, _)| k);
            if targets.iter().all(|&t| self.settled(t, top_key, start)) {
                return;
            }
            let Some((k_old, u)) = top else { return };
            let k_new = self.key(u, start);
            if k_old < k_new {
                self.push(u, k_new);
                continue;
            }
            self.open.pop();
            self.remove(u);
            self.expand(u, start);
        }
    }

    /// The candidate neighbour of least step cost plus cost-to-goal, ties
    /// to the first in the move order, and that sum.
    fn best(&self, start: Cell, candidates: &[usize]) -> Option<(u32, Move)> {
        let mut best: Option<(u32, Move)> = None;
        for &j in candidates {
            let Some(m) = start.move_to(self.cell(j)) else {
                continue;
            };
            let cost = self.step_cost(m, j).saturating_add(self.g(j));
            if cost != INF && best.is_none_or(|(b, _)| cost < b) {
                best = Some((cost, m));
            }
        }
        best
    }

    /// The planned move from `start` towards `goal`, if the known map has a
    /// path: the neighbour `may_enter` allows with the least step cost plus
    /// cost-to-goal, ties to the first in the move order.
    pub(crate) fn next(
        &mut self,
        start: Cell,
        goal: Cell,
        may_enter: impl Fn(Cell) -> bool,
    ) -> Option<Move> {
        let s = self.prepare(start, goal)?;
        // The agent's cell, then the neighbours it may step onto.
        let mut cells = [s; 9];
        let mut n = 1;
        for m in Move::ALL {
            let c = start.step(m);
            if let Some(j) = self.index(c)
                && self.enter_cost(j) != INF
                && may_enter(c)
            {
                cells[n] = j;
                n += 1;
            }
        }
        self.compute(start, &cells[..1]);
        self.compact();
        let best = self.best(start, &cells[1..n]);
        if best.is_some_and(|(cost, _)| cost == self.g(s)) {
            return best.map(|(_, m)| m);
        }
        // No least-cost neighbour may be entered (visited past the loop
        // limit): the others' exact costs decide, so settle them all.
        self.compute(start, &cells[..n]);
        self.best(start, &cells[1..n]).map(|(_, m)| m)
    }

    /// Drops stale open entries once the list has grown large.
    fn compact(&mut self) {
        if self.open.len() > OPEN_COMPACT {
            let (stamp, version, generation) = (&self.stamp, &self.version, self.generation);
            self.open.retain(|&Reverse((_, _, i, v))| {
                stamp[i as usize] == generation && version[i as usize] == v
            });
        }
    }

    /// The bookkeeping before a search from `start`: a new search for a
    /// new goal, else D* Lite's key shift and the changed costs. The
    /// agent's cell index, `None` off the grid or on the goal.
    fn prepare(&mut self, start: Cell, goal: Cell) -> Option<usize> {
        let s = self.index(start)?;
        self.index(goal)?;
        if start == goal {
            return None;
        }
        if self.goal != Some(goal) || self.km >= KM_LIMIT {
            self.reset(goal, start);
        } else {
            // D* Lite: the agent moved (keys shift by the heuristic
            // between its cells), then the costs that changed.
            if start != self.last {
                self.km = self.km.saturating_add(heuristic(self.last, start));
                self.last = start;
            }
            // A cell outside this search has no cost-to-goal that others
            // rely on; one without a cost-to-goal (g infinite) is relied
            // on by none of its neighbours.
            let changed = self.map.take_changed();
            for &v in &changed {
                if self.stamp[v] != self.generation {
                    continue;
                }
                if self.g[v] != INF {
                    self.update_around(v, start);
                }
                if self.map.known[v] == BLOCKED {
                    self.update_vertex(v, start);
                }
            }
            self.map.give_back(changed);
        }
        self.map.clear_changed();
        Some(s)
    }
}

/// An agent that follows D* Lite over its known map.
#[derive(Debug)]
pub struct Dstar {
    agent: Agent,
    planner: Box<Planner>,
    /// Restored: rebuild the known map from memory at the next decision.
    rebuild: bool,
}

impl Dstar {
    pub fn new(cfg: AgentConfig, net: Network) -> Dstar {
        let planner = match cfg.decision.dstar_costs {
            DstarCosts::Near => Box::default(),
            DstarCosts::Route => Box::new(Planner::with_costs(
                crate::reference::radii_for(&cfg, &net),
                Penalty::of(&cfg.decision),
            )),
        };
        Dstar {
            agent: Agent::new(cfg, net),
            planner,
            rebuild: false,
        }
    }

    pub(crate) fn agent(&self) -> &Agent {
        &self.agent
    }

    pub(crate) fn agent_mut(&mut self) -> &mut Agent {
        &mut self.agent
    }

    /// After [`Agent::restore`]: the known map is rebuilt from the
    /// restored memory at the next decision, which has the terrain at hand.
    pub(crate) fn restored(&mut self) {
        self.rebuild = true;
    }

    /// One decision (`docs/policies.md`): look, update the known map,
    /// plan; the evader flees a sensed pursuer with the greedy step; no path
    /// in the known map (the goal walled off) falls back to the greedy step
    /// too. Violations as the fuzzy agent counts them (`SPEC §6.6`).
    pub fn decide(&mut self, obs: &Observation, w: &Window<'_>) -> Decision {
        let pos = obs.position;
        self.agent.begin_plain(pos);
        // After a restore, every cell decided on, this one included (just
        // arrived); the dstar policy marks nothing no-go.
        let rebuild = std::mem::take(&mut self.rebuild).then(|| self.agent.memory());
        self.planner.look(w, rebuild);
        let target = self.agent.final_target(obs);
        let heading = Heading::of(self.agent.config().role, obs.opponent, target);
        let planned = match heading {
            Heading::Away(_) => None,
            Heading::Toward(t) => {
                let goal = self.planner.clamp(t);
                let agent = &self.agent;
                self.planner.next(pos, goal, |c| agent.may_enter(w, c))
            }
        };
        let (step, kind) = match planned {
            Some(m) => (Some(m), StepKind::Planned),
            None => (greedy::step(&self.agent, pos, heading, w), StepKind::Greedy),
        };
        self.agent.end_plain(obs, target, w, step, kind)
    }

    #[cfg(test)]
    pub(crate) fn planner(&self) -> &Planner {
        &self.planner
    }
}
