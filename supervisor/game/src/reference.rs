//! Full-knowledge references of a game's agents (`peg plan`, `peg run
//! --reference`, the sweep's reference columns; `docs/plan.md`): for an
//! agent with a destination, its reference radii (`peg_agent::reference`)
//! and the shortest, fastest and safest paths on the whole grid
//! (`peg_world::plan`).

use crate::result::{PlanRecord, Roles, SafestRecord, ShortestRecord};
use peg_agent::NetworkError;
use peg_world::plan::{self, Plan, Radii};
use peg_world::scenario::AgentRole;
use peg_world::{Cell, Scenario, TerrainView};

/// One agent's reference: where it goes, its radii and the paths (`None`
/// when the destination cannot be reached).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Reference {
    pub role: AgentRole,
    pub start: Cell,
    pub destination: Cell,
    pub radii: Radii,
    pub plan: Option<Plan>,
}

impl Reference {
    /// The record of the result object and `peg plan --json`.
    pub fn record(&self) -> PlanRecord {
        PlanRecord {
            reachable: self.plan.is_some(),
            shortest: self.plan.as_ref().map(|p| ShortestRecord {
                moves: p.shortest.moves,
                ticks: p.fastest.ticks,
                path_ticks: p.shortest.ticks,
                violations: p.shortest.violations,
            }),
            safest: self.plan.as_ref().map(|p| SafestRecord {
                moves: p.safest.moves,
                violations: p.safest.violations,
                ticks: p.safest.ticks,
            }),
            radii: self.radii,
        }
    }
}

/// Why a reference cannot be computed.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceError {
    #[error(transparent)]
    Network(#[from] NetworkError),
    #[error("--role {role}: {message}")]
    Role { role: String, message: String },
}

/// The agents of `s`'s mode that have a destination, each with its
/// reference radii, in role order.
pub fn goals(s: &Scenario) -> Result<Vec<(AgentRole, Cell, Cell, Radii)>, NetworkError> {
    let radii = peg_agent::reference::scenario_radii(s)?;
    Ok(s.game_agents()
        .unwrap_or_default()
        .into_iter()
        .filter_map(|a| {
            let r = radii.iter().find(|(role, _)| *role == a.role)?.1;
            Some((a.role, a.start, a.destination?, r))
        })
        .collect())
}

/// The reference of `role` on `view` (the terrain of `s`). A role the mode
/// does not play, or the pursuer (whose goal is the evader), is an error
/// naming the roles that have one.
pub fn reference(
    s: &Scenario,
    view: TerrainView<'_>,
    role: AgentRole,
) -> Result<Reference, ReferenceError> {
    let all = goals(s)?;
    let Some(&(role, start, destination, radii)) = all.iter().find(|g| g.0 == role) else {
        let names: Vec<&str> = all.iter().map(|g| g.0.name()).collect();
        let why = if role == AgentRole::Pursuer {
            "the pursuer has no destination (its goal is the evader)".to_string()
        } else {
            format!(
                "the {} does not play in mode `{}`",
                role.name(),
                s.mode.name()
            )
        };
        return Err(ReferenceError::Role {
            role: role.name().into(),
            message: format!(
                "{why}; this scenario's agents with a destination: {}",
                names.join(", ")
            ),
        });
    };
    Ok(Reference {
        role,
        start,
        destination,
        radii,
        plan: plan::plan(view, start, destination, radii),
    })
}

/// The references of every agent of `s` with a destination, for the
/// result object's `reference`.
pub fn game_references(
    s: &Scenario,
    view: TerrainView<'_>,
) -> Result<Roles<PlanRecord>, NetworkError> {
    let mut out = Roles::default();
    for (role, start, destination, radii) in goals(s)? {
        let r = Reference {
            role,
            start,
            destination,
            radii,
            plan: plan::plan(view, start, destination, radii),
        };
        out.set(role, r.record());
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::referee::{
        PlayerFault, Players, Proposal, Referee, ReferenceTally, reference_count,
    };
    use peg_agent::{Observation, StepKind};
    use peg_world::Mode;

    /// A player that walks a given path, one cell per decision.
    struct Walker<'p>(std::slice::Iter<'p, Cell>);

    impl Players for Walker<'_> {
        fn decide(&mut self, _: AgentRole, _: &Observation) -> Result<Proposal, PlayerFault> {
            Ok(Proposal {
                target: self.0.next().copied(),
                kind: StepKind::Planned,
                violations: 0,
                delay_high: false,
            })
        }
    }

    /// The safest path's violations, recounted by the referee walking it.
    #[test]
    fn the_referee_charges_the_safest_path_its_planned_violations() {
        let s = Scenario {
            mode: Mode::Single,
            ..Scenario::default()
        };
        let t = peg_world::build_terrain(&s, "default").unwrap();
        let r = reference(&s, t.view(), AgentRole::Rover).unwrap();
        let p = r.plan.clone().expect("the default route is reachable");
        for path in [&p.safest, &p.shortest, &p.fastest] {
            let mut counted = 0;
            let mut tally = ReferenceTally::default();
            for w in path.cells.windows(2) {
                let c = reference_count(t.view(), r.radii, w[0], w[1]);
                counted += c.total;
                tally.add(c);
            }
            assert_eq!(counted, path.violations);
            let mut referee = Referee::new(&s, t.view()).unwrap();
            let mut walker = Walker(path.cells[1..].iter());
            while referee.outcome().is_none() {
                referee.step(&mut walker).unwrap();
            }
            let rover = referee.tallies().next().unwrap();
            assert!(rover.reached);
            assert_eq!(rover.radii, r.radii);
            assert_eq!(rover.reference, tally);
            assert_eq!(rover.reference.total, path.violations);
            assert_eq!(rover.path_length, path.moves);
            assert_eq!(referee.tick(), path.ticks, "the pace is the planned one");
        }
        assert!(p.safest.violations <= p.shortest.violations);
        assert!(p.shortest.moves <= p.safest.moves);
        assert!(p.fastest.ticks <= p.shortest.ticks);
    }

    #[test]
    fn the_pursuer_has_no_reference() {
        let s = Scenario::default();
        let t = peg_world::build_terrain(&s, "default").unwrap();
        let e = reference(&s, t.view(), AgentRole::Pursuer)
            .unwrap_err()
            .to_string();
        assert!(e.contains("no destination") && e.contains("evader"), "{e}");
        let e = reference(&s, t.view(), AgentRole::Rover)
            .unwrap_err()
            .to_string();
        assert!(e.contains("does not play in mode `pe`"), "{e}");
        let all = game_references(&s, t.view()).unwrap();
        assert!(all.evader.is_some_and(|r| r.reachable) && all.pursuer.is_none());
    }
}
