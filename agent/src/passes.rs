//! The decide phase (`SPEC §6.3-6.5`): the evader's probability map from
//! its intel on the pursuer, the two passes over the fused mental maps
//! (pass 1 on the metazone's percept, pass 2 on the candidates of the
//! 3 x 3 with the bad, forbidden and in-radius cells dropped), and the
//! greedy step when no obstacle is in the 9 x 9. What calls them, and the
//! agent's memory, is `crate::agent`; this module only scores and picks.

use crate::agent::{
    Agent, AgentConfig, Aim, BAD_SCORE, FORBIDDEN_SCORE, ObstacleOut, PassSnapshot, Snapshot, TIE,
    circular_mean,
};
use crate::maps::{self, CELLS, Map, Maps, PursuerMix};
use crate::network::Network;
use crate::observation::{Decision, Intel, Observation, StepKind};
use crate::perception::{Inputs, Percept};
use crate::phases::{Phase, PhaseClock};
use crate::window::{PERCEPT_RADIUS, Window};
use peg_world::scenario::{AgentRole, Approach, SeparationWeights};
use peg_world::{Cell, Move, ObstacleType};

/// What both passes of a decision read of the window (`SPEC §4`): the
/// metarule and the systems it fires, the percept zone's measures, and
/// the heights of the 9 x 9.
#[derive(Debug, Clone, Copy)]
pub(crate) struct PassInputs {
    pub(crate) rule: usize,
    pub(crate) fire: [bool; 3],
    pub(crate) percept: Percept,
    pub(crate) heights: [f32; CELLS],
}

/// The rule one choice breaks ties by (`SPEC §6.4`), with what is the same
/// for every cell it scores computed once.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Ties {
    /// The evader that senses the pursuer: farthest from it.
    AwayFrom(Cell),
    /// The pursuer without a sighting: the smallest angle off the bearing
    /// (the second field) from the agent's cell (the first) to its target.
    Toward(Cell, f64),
    /// Everyone else: nearest to the target.
    Near(Cell),
}

impl Ties {
    /// Lower is better among cells of equal utility.
    #[inline]
    pub(crate) fn cost(self, c: Cell) -> f64 {
        match self {
            Ties::AwayFrom(p) => -c.distance(p),
            Ties::Toward(pos, target) => {
                let d = crate::maps::bearing_from(pos, c) - target;
                peg_world::geometry::wrap_degrees(d).abs()
            }
            Ties::Near(t) => c.distance(t),
        }
    }
}

impl Agent {
    /// How one choice among the cells around `pos` breaks ties
    /// (`SPEC §6.4`).
    pub(crate) fn ties(&self, pos: Cell, aim: Aim) -> Ties {
        match (self.cfg.role, aim.sensed) {
            (AgentRole::Evader, Some(p)) => Ties::AwayFrom(p),
            // Nearest to the evader's direction: its bearing, once a choice.
            (AgentRole::Pursuer, None) => Ties::Toward(pos, pos.bearing_to(aim.target)),
            _ => Ties::Near(aim.target),
        }
    }

    /// The pursuer mix and probability map of an evader with intel (`SPEC §6.3`).
    pub(crate) fn probability(
        &mut self,
        pos: Cell,
        target: Cell,
        opponent: Intel,
    ) -> (PursuerMix, Option<Map>) {
        if self.cfg.role != AgentRole::Evader {
            return (PursuerMix::None, None);
        }
        let mode = self.cfg.inputs;
        let mut inputs = Inputs {
            mode,
            rng: &mut self.rng,
        };
        let (mix, steer) = match opponent {
            Intel::None => return (PursuerMix::None, None),
            Intel::Sensed(p) => {
                let x = [inputs.direction(pos.bearing_to(p))];
                let mut out = [0.0];
                let r = self.net.system(5).evaluate(&x, &mut out);
                self.clock.lap(Phase::Fis5);
                (PursuerMix::Inside, r.fired(0).then_some(out[0]))
            }
            Intel::Octant { octant, .. } => {
                let x = [
                    inputs.octant(octant),
                    inputs.direction(pos.bearing_to(target)),
                    inputs.attribute(self.cfg.camouflage),
                ];
                let mut out = [0.0];
                let r = self.net.system(4).evaluate(&x, &mut out);
                self.clock.lap(Phase::Fis4);
                (PursuerMix::Outside, r.fired(0).then_some(out[0]))
            }
        };
        match steer {
            Some(phi) => {
                let mut m = [0.0; CELLS];
                maps::add_direction(&mut m, phi);
                self.clock.lap(Phase::Maps);
                (mix, Some(m))
            }
            None => (PursuerMix::None, None),
        }
    }

    /// The greedy step with no obstacle in the 9 x 9 (`SPEC §6.5`).
    pub(crate) fn greedy(
        &mut self,
        pos: Cell,
        aim: Aim,
        w: &Window<'_>,
        snap: Option<&mut Snapshot>,
    ) -> Decision {
        let (mix, prob) = self.probability(pos, aim.target, aim.opponent);
        // SPEC §6.5: the evader with pursuer intel scores neighbours on the
        // fused direction/probability map instead of plain distance.
        let maps = prob.map(|p| {
            let mut d = [0.0; CELLS];
            maps::add_direction(&mut d, pos.bearing_to(aim.target));
            Maps {
                direction: Some(d),
                probability: Some(p),
                ..Maps::default()
            }
        });
        let fused = maps
            .as_ref()
            .map(|m| m.fuse(mix, self.cfg.learning_tuning.map_weight));
        if let (Some(s), Some(m), Some(f)) = (snap, maps, fused) {
            s.pass2 = Some(PassSnapshot {
                maps: m,
                fused: f,
                forbidden: self.forbidden_mask(pos, w),
                target: aim.target,
            });
        }
        let ties = self.ties(pos, aim);
        let mut best: Option<(f64, f64, Move)> = None;
        for m in Move::ALL {
            let n = pos.step(m);
            let score = if self.forbidden(w, n) {
                FORBIDDEN_SCORE
            } else if self.bad(n) {
                BAD_SCORE
            } else {
                match &fused {
                    Some(f) => 1.0 - f[maps::index_of(pos, n).expect("neighbour")],
                    None => n.distance(aim.target),
                }
            };
            let tie = ties.cost(n);
            let better = match best {
                None => true,
                Some((s, t, _)) => score < s - TIE || (score <= s + TIE && tie < t - TIE),
            };
            if better {
                best = Some((score, tie, m));
            }
        }
        self.clock.lap(Phase::Choice);
        match best {
            Some((s, _, m)) if s < BAD_SCORE => Decision {
                step: Some(m),
                kind: StepKind::Greedy,
                temp_destination: None,
                violations: 0,
                delay_high: false,
            },
            _ => self.backtrack(pos, w, None),
        }
    }

    pub(crate) fn forbidden_mask(&self, pos: Cell, w: &Window<'_>) -> [bool; CELLS] {
        let mut f = [false; CELLS];
        for (i, c) in w.cells(PERCEPT_RADIUS).enumerate() {
            f[i] = c == pos || self.forbidden(w, c);
        }
        f
    }

    /// The two passes with obstacles in the 9 x 9 (`SPEC §6.4`).
    pub(crate) fn fuzzy(
        &mut self,
        pos: Cell,
        aim: Aim,
        obs: &Observation,
        w: &Window<'_>,
        mut snap: Option<&mut Snapshot>,
    ) -> Decision {
        let view = self.pass_inputs(w);
        self.clock.lap(Phase::Perception);
        let rule = view.rule;
        let forbidden = self.forbidden_mask(pos, w);
        self.clock.lap(Phase::Choice);
        if let Some(s) = snap.as_deref_mut() {
            s.metarule = Some(rule);
        }

        // Pass 1: the best cell of the 9 x 9 becomes the temporary destination.
        let (maps1, mix1) = self.pass((pos, aim.target), obs.opponent, &view, w, false);
        let fused1 = maps1.fuse(mix1, self.cfg.learning_tuning.map_weight);
        self.clock.lap(Phase::Fusion);
        let temp = self.temp_destination(pos, aim, &fused1, &forbidden, w);
        self.clock.lap(Phase::Choice);
        if let Some(s) = snap.as_deref_mut() {
            s.pass1 = Some(PassSnapshot {
                maps: maps1,
                fused: fused1,
                forbidden,
                target: aim.target,
            });
        }
        let Some(temp) = temp else {
            return self.backtrack(pos, w, None);
        };

        // Pass 2: the same with the temporary destination as target, on the 3 x 3.
        let aim2 = Aim {
            target: temp,
            ..aim
        };
        let (mut maps2, mix2) = self.pass((pos, temp), obs.opponent, &view, w, true);
        if self.radii_coding() {
            // The `radii` state is pass 2's radii around `pos`.
            self.here = Some(self.radii_state(pos));
            self.learn_arrival();
        }
        // SPEC §6.2-6.3: with learning, pass 2 adds the learner's ranks of
        // the 8 moves as a fourth map, and the weights change.
        if let Some(ranks) = self.here.and_then(|h| self.learning_ranks(h)) {
            let mut m = [0.0; CELLS];
            for mv in Move::ALL {
                let (dx, dy) = mv.delta();
                m[maps::index(dx, dy).expect("neighbour")] = ranks[mv.index()];
            }
            maps2.learning = Some(m);
        }
        self.clock.lap(Phase::Learning);
        let fused2 = maps2.fuse(mix2, self.cfg.learning_tuning.map_weight);
        self.clock.lap(Phase::Fusion);
        // Probe: pass 2's fused map without the learning map.
        let probe_plain = (self.probe.is_some() && maps2.learning.is_some()).then(|| {
            let plain = Maps {
                learning: None,
                ..maps2.clone()
            };
            plain.fuse(mix2, self.cfg.learning_tuning.map_weight)
        });
        let delay = self
            .scratch
            .outs
            .iter()
            .map(|o| o.delay)
            .fold(0.0f64, f64::max);
        if let Some(s) = snap {
            s.pass2 = Some(PassSnapshot {
                maps: maps2,
                fused: fused2,
                forbidden,
                target: temp,
            });
        }
        let best = self.pass2_choice(pos, aim2, &fused2, mix2, obs, w);
        self.clock.lap(Phase::Choice);
        if let Some(plain) = probe_plain {
            let without = self.pass2_choice(pos, aim2, &plain, mix2, obs, w);
            let tied = without.is_some_and(|m| {
                let u = |m: Move| plain[maps::index_of(pos, pos.step(m)).expect("neighbour")];
                Move::ALL.iter().any(|&n| {
                    n != m && !self.forbidden(w, pos.step(n)) && (u(n) - u(m)).abs() <= TIE
                })
            });
            self.probe_pass2(best, without, tied);
        }
        match best {
            Some(m) => Decision {
                step: Some(m),
                kind: StepKind::Fuzzy,
                temp_destination: Some(temp),
                violations: self.violations(pos.step(m)),
                delay_high: delay >= self.cfg.decision.high_delay,
            },
            None => self.backtrack(pos, w, Some(temp)),
        }
    }

    /// Pass 1's temporary destination (`SPEC §6.4`): the best cell of the
    /// 9 x 9 on the fused map that is not forbidden, ties by the role's rule.
    fn temp_destination(
        &self,
        pos: Cell,
        aim: Aim,
        fused1: &Map,
        forbidden: &[bool; CELLS],
        w: &Window<'_>,
    ) -> Option<Cell> {
        let ties = self.ties(pos, aim);
        let mut temp: Option<(f64, f64, Cell)> = None;
        for (i, c) in w.cells(PERCEPT_RADIUS).enumerate() {
            if forbidden[i] {
                continue;
            }
            let (u, t) = (fused1[i], ties.cost(c));
            if temp.is_none_or(|(bu, bt, _)| u > bu + TIE || (u >= bu - TIE && t < bt - TIE)) {
                temp = Some((u, t, c));
            }
        }
        temp.map(|(_, _, c)| c)
    }

    /// Pass 2's move (`SPEC §6.4`): the best candidate of the 3 x 3 on the
    /// fused map, the bad ones dropped unless every open one is, and those
    /// inside a radius (`decision.avoid`) unless every remaining one is or
    /// the destination is near; `None` when no candidate is open.
    fn pass2_choice(
        &self,
        pos: Cell,
        aim2: Aim,
        fused2: &Map,
        mix2: PursuerMix,
        obs: &Observation,
        w: &Window<'_>,
    ) -> Option<Move> {
        let candidates = Move::ALL.map(|m| pos.step(m));
        let open = |c: &Cell| !self.forbidden(w, *c);
        let all_bad = candidates.iter().filter(|c| open(c)).all(|c| self.bad(*c));
        let unsafe_ = |c: &Cell| self.inside_radius(*c);
        // A destination inside a radius can only be reached through radii:
        // near it (in the 9 x 9) nothing is dropped for lying in one. With
        // `approach = "radius"` only when it does lie in one the window
        // shows (docs/model.md, "Approach").
        let approaching = obs.destination.is_some_and(|d| {
            pos.chebyshev(d) <= PERCEPT_RADIUS
                && (self.cfg.decision.approach == Approach::Open || self.in_seen_radius(w, d))
        });
        let all_unsafe = approaching
            || candidates
                .iter()
                .filter(|c| open(c) && (all_bad || !self.bad(**c)))
                .all(unsafe_);
        // The route's next cell gets `decision.route_bonus` (docs/model.md,
        // "Route bonus"), unless the evader has intel on its pursuer: then
        // the probability map is its evasion and no route overrides it.
        let (route_next, route_bonus) = match (&self.route, mix2) {
            (Some(r), PursuerMix::None) => (r.next, self.cfg.decision.route_bonus),
            _ => (None, 0.0),
        };
        let eligible =
            |c: &Cell| open(c) && (all_bad || !self.bad(*c)) && (all_unsafe || !unsafe_(c));
        let vetoed = self.learned_veto(pos, &eligible);
        let ties = self.ties(pos, aim2);
        let mut best: Option<(f64, f64, Move)> = None;
        for m in Move::ALL {
            let c = pos.step(m);
            if !eligible(&c) || vetoed[m.index()] {
                continue;
            }
            let i = maps::index_of(pos, c).expect("neighbour");
            let bonus = if Some(c) == route_next {
                route_bonus
            } else {
                0.0
            };
            let (u, t) = (fused2[i] + bonus, ties.cost(c));
            if best.is_none_or(|(bu, bt, _)| u > bu + TIE || (u >= bu - TIE && t < bt - TIE)) {
                best = Some((u, t, m));
            }
        }
        best.map(|(_, _, m)| m)
    }

    /// The moves pass 2 drops for their learned value (`learning.veto`,
    /// docs/model.md Departures, "Learned veto"): a move into a radius of
    /// this decision's own pass whose value in its state lies more than the
    /// margin below the best eligible move's. None without learning or with
    /// the margin 0; never the best move, so a candidate always remains.
    fn learned_veto(&self, pos: Cell, eligible: &impl Fn(&Cell) -> bool) -> [bool; 8] {
        let margin = self.cfg.learning_tuning.veto;
        let mut vetoed = [false; 8];
        let Some(values) = (margin > 0.0)
            .then(|| self.here.and_then(|h| self.learned_values(h)))
            .flatten()
        else {
            return vetoed;
        };
        let best = Move::ALL
            .iter()
            .filter(|m| eligible(&pos.step(**m)))
            .map(|m| values[m.index()])
            .fold(f64::NEG_INFINITY, f64::max);
        for m in Move::ALL {
            vetoed[m.index()] =
                values[m.index()] < best - margin && self.violations(pos.step(m)) > 0;
        }
        vetoed
    }

    /// One pass (`SPEC §6.4`) towards `target`: the metarule's systems
    /// fired for every obstacle of the 9 x 9, then the maps built from
    /// their outputs. Leaves the per-obstacle outputs and separation radii
    /// in the scratch buffers.
    pub(crate) fn pass(
        &mut self,
        (pos, target): (Cell, Cell),
        opponent: Intel,
        view: &PassInputs,
        w: &Window<'_>,
        delay: bool,
    ) -> (Maps, PursuerMix) {
        self.fire_systems((pos, target), view, w, delay);
        let mut result = self.build_maps(pos, &view.heights, w);
        self.clock.lap(Phase::Maps);
        let (mix, prob) = self.probability(pos, target, opponent);
        result.probability = prob;
        (result, mix)
    }

    /// The outputs of the fired systems for every obstacle of the 9 x 9
    /// towards `target` into `scratch.outs` (`SPEC §4.2`, `§6.1`).
    fn fire_systems(
        &mut self,
        (pos, target): (Cell, Cell),
        view: &PassInputs,
        w: &Window<'_>,
        delay: bool,
    ) {
        let firing = Firing {
            net: &self.net,
            cfg: &self.cfg,
            pos,
            h_agent: w.height(pos),
            target_bearing: pos.bearing_to(target),
            view,
            w,
            clock: &self.clock,
            delay,
        };
        let mut inputs = Inputs {
            mode: self.cfg.inputs,
            rng: &mut self.rng,
        };
        self.scratch.outs.clear();
        for &(cell, kind) in &self.scratch.obstacles {
            let o = firing.outputs(&mut inputs, cell, kind);
            self.scratch.outs.push(o);
        }
    }

    /// The direction, separation and climb maps from the outputs in
    /// `scratch.outs` (`SPEC §6.2`), the separation radii into the scratch.
    fn build_maps(&mut self, pos: Cell, heights: &[f32; CELLS], w: &Window<'_>) -> Maps {
        let cfg = &self.cfg;
        let mut result = Maps::default();
        let (mut dir, mut nd) = ([0.0; CELLS], 0);
        let (mut climb, mut nc) = ([0.0; CELLS], 0);
        self.scratch.circles.clear();
        self.scratch.radii.clear();
        for o in &self.scratch.outs {
            if let Some(phi) = o.steer {
                maps::add_direction(&mut dir, phi);
                nd += 1;
            }
            if let Some(s) = o.separation {
                let r = maps::separation_radius(s);
                self.scratch
                    .circles
                    .push(((o.cell.x - pos.x, o.cell.y - pos.y), r));
                self.scratch.radii.push((o.cell, r));
            }
            if let Some(cl) = o.climb {
                maps::add_climb(&mut climb, heights, w.height(o.cell), cl);
                nc += 1;
            }
        }
        if nd > 0 {
            maps::scale(&mut dir, nd);
            result.direction = Some(dir);
        }
        if !self.scratch.circles.is_empty() {
            let any = cfg.decision.separation == SeparationWeights::Any;
            result.separation = Some(maps::separation(&self.scratch.circles, any));
        }
        if nc > 0 {
            maps::scale(&mut climb, nc);
            result.climb = Some(climb);
        }
        result
    }
}

/// What one pass fires the systems with, the same for every obstacle.
struct Firing<'a> {
    net: &'a Network,
    cfg: &'a AgentConfig,
    pos: Cell,
    h_agent: f32,
    target_bearing: f64,
    view: &'a PassInputs,
    w: &'a Window<'a>,
    clock: &'a PhaseClock,
    /// Whether the delay outputs are read (pass 2's decision only).
    delay: bool,
}

/// The outputs of FIS1-FIS3 the agent reads, as [`Evaluator::evaluate_only`]
/// masks: climb and goal steer (FIS1), separation (FIS2), separation and
/// goal steer (FIS3), and the two time delays where `delay`. The
/// probability of a trap (FIS2, FIS3) feeds no map (`SPEC §6.2`), and a
/// delay only pass 2's decision, so they are not defuzzified where unread.
///
/// [`Evaluator::evaluate_only`]: crate::fuzzy::Evaluator::evaluate_only
fn read_outputs(system: usize, delay: bool) -> u64 {
    let delay = u64::from(delay) << 1;
    match system {
        1 => 0b101 | delay,
        2 => 0b001 | delay,
        _ => 0b101,
    }
}

impl Firing<'_> {
    /// The fired systems' outputs for the obstacle at `cell` (`SPEC §4.2`,
    /// `§6.1`): the inputs drawn in the systems' order, two systems'
    /// outputs of one kind averaged (angles on the circle).
    fn outputs(&self, inputs: &mut Inputs<'_>, cell: Cell, kind: ObstacleType) -> ObstacleOut {
        let attrs = match kind {
            ObstacleType::Type1 => self.cfg.obstacles.type1,
            ObstacleType::Type2 => self.cfg.obstacles.type2,
        };
        let dist = self.pos.distance(cell);
        let mut o = ObstacleOut {
            cell,
            steer: None,
            separation: None,
            climb: None,
            delay: 0.0,
        };
        let (mut steers, mut seps) = ([0.0f64; 2], [0.0f64; 2]);
        let (mut ns, mut nsep) = (0, 0);
        if self.view.fire[0] {
            let x = [
                inputs.attribute(self.cfg.camouflage),
                inputs.altitude(self.h_agent, self.w.height(cell)),
                inputs.trafficability(self.view.percept.traffic),
                inputs.direction(self.target_bearing),
            ];
            let mut y = [0.0; 3];
            let r = self
                .net
                .system(1)
                .evaluate_only(&x, &mut y, read_outputs(1, self.delay));
            self.clock.lap(Phase::fis(1));
            if r.fired(0) {
                o.climb = Some(y[0]);
            }
            if self.delay && r.fired(1) {
                o.delay = o.delay.max(y[1]);
            }
            if r.fired(2) {
                steers[ns] = y[2];
                ns += 1;
            }
        }
        if self.view.fire[1] {
            let x = [
                inputs.attribute(self.cfg.armour),
                dist,
                inputs.attribute(attrs.penetrability),
                inputs.attribute(attrs.lethality),
            ];
            let mut y = [0.0; 3];
            let r = self
                .net
                .system(2)
                .evaluate_only(&x, &mut y, read_outputs(2, self.delay));
            self.clock.lap(Phase::fis(2));
            if r.fired(0) {
                seps[nsep] = y[0];
                nsep += 1;
            }
            if self.delay && r.fired(1) {
                o.delay = o.delay.max(y[1]);
            }
        }
        if self.view.fire[2] {
            let x = [
                self.pos.bearing_to(cell),
                dist,
                inputs.clutter(self.view.percept.clutter),
                inputs.direction(self.target_bearing),
            ];
            let mut y = [0.0; 3];
            let r = self
                .net
                .system(3)
                .evaluate_only(&x, &mut y, read_outputs(3, self.delay));
            self.clock.lap(Phase::fis(3));
            if r.fired(0) {
                seps[nsep] = y[0];
                nsep += 1;
            }
            if r.fired(2) {
                steers[ns] = y[2];
                ns += 1;
            }
        }
        // SPEC §6.1: two systems giving the same output are averaged,
        // angles on the circle.
        o.steer = match ns {
            0 => None,
            1 => Some(steers[0]),
            _ => Some(circular_mean(steers[0], steers[1])),
        };
        o.separation = (nsep > 0).then(|| seps[..nsep].iter().sum::<f64>() / nsep as f64);
        o
    }
}
