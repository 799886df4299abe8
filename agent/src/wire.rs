//! The observation and the decision as plain messages of the world's
//! shared-memory schema (`peg_world::shm`), for whichever host moves them
//! between processes. Pure conversions: no transport here.

use crate::observation::{Intel, Observation, StepKind};
use peg_world::shm::{
    self, MoveMsg, ObsMsg, SchemaError, intel_kind, move_kind, obs_kind, step_kind,
};
use peg_world::{Cell, Move};

/// The message carrying `obs`, request number `seq`.
pub fn obs_msg(obs: &Observation, seq: u64) -> ObsMsg {
    let (intel, octant, opp, age) = match obs.opponent {
        Intel::None => (intel_kind::NONE, 0, Cell::new(0, 0), 0),
        Intel::Sensed(c) => (intel_kind::SENSED, 0, c, 0),
        Intel::Octant { octant, age } => (intel_kind::OCTANT, octant, Cell::new(0, 0), age),
    };
    let dest = obs.destination.unwrap_or(Cell::new(0, 0));
    ObsMsg {
        seq,
        protocol: shm::PROTOCOL,
        kind: obs_kind::DECIDE,
        tick: obs.tick,
        x: obs.position.x,
        y: obs.position.y,
        has_destination: u8::from(obs.destination.is_some()),
        intel,
        octant,
        _pad: 0,
        dest_x: dest.x,
        dest_y: dest.y,
        opp_x: opp.x,
        opp_y: opp.y,
        age,
    }
}

/// The FINISH message (learning modes): the game is over with the agent
/// on `position` after tick `tick`; request number `seq`.
pub fn finish_msg(tick: u32, position: Cell, seq: u64) -> ObsMsg {
    ObsMsg {
        seq,
        protocol: shm::PROTOCOL,
        kind: obs_kind::FINISH,
        tick,
        x: position.x,
        y: position.y,
        ..ObsMsg::default()
    }
}

/// The observation a DECIDE message carries.
pub fn observation(m: &ObsMsg) -> Result<Observation, SchemaError> {
    shm::check_protocol(m.protocol)?;
    let opponent = match m.intel {
        intel_kind::NONE => Intel::None,
        intel_kind::SENSED => Intel::Sensed(Cell::new(m.opp_x, m.opp_y)),
        intel_kind::OCTANT if m.octant < 8 => Intel::Octant {
            octant: m.octant,
            age: m.age,
        },
        intel_kind::OCTANT => {
            return Err(SchemaError::Field {
                field: "octant",
                value: i64::from(m.octant),
            });
        }
        v => {
            return Err(SchemaError::Field {
                field: "intel",
                value: i64::from(v),
            });
        }
    };
    Ok(Observation {
        tick: m.tick,
        position: Cell::new(m.x, m.y),
        destination: (m.has_destination != 0).then(|| Cell::new(m.dest_x, m.dest_y)),
        opponent,
    })
}

fn step_code(k: StepKind) -> u8 {
    match k {
        StepKind::Greedy => step_kind::GREEDY,
        StepKind::Fuzzy => step_kind::FUZZY,
        StepKind::Backtrack => step_kind::BACKTRACK,
        StepKind::Unwet => step_kind::UNWET,
    }
}

/// What an agent proposes, as the referee needs it: the raw target cell
/// (untrusted), how the step came about, violations and the delay flag.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Answer {
    pub target: Option<Cell>,
    pub kind: StepKind,
    pub violations: u32,
    pub delay_high: bool,
    pub decision_ns: u64,
}

/// The MOVE message answering request `seq` at `position` with `step`.
#[allow(clippy::too_many_arguments)]
pub fn move_msg(
    seq: u64,
    tick: u32,
    position: Cell,
    step: Option<Move>,
    kind: StepKind,
    violations: u32,
    delay_high: bool,
    decision_ns: u64,
) -> MoveMsg {
    let target = step.map(|m| position.step(m));
    let t = target.unwrap_or(Cell::new(0, 0));
    MoveMsg {
        seq,
        decision_ns,
        protocol: shm::PROTOCOL,
        kind: move_kind::MOVE,
        tick,
        pid: std::process::id(),
        has_target: u8::from(target.is_some()),
        step_kind: step_code(kind),
        delay_high: u8::from(delay_high),
        _pad: 0,
        target_x: t.x,
        target_y: t.y,
        violations,
        version: shm::version_bytes(env!("CARGO_PKG_VERSION")),
    }
}

/// The answer a MOVE message carries.
pub fn answer(m: &MoveMsg) -> Result<Answer, SchemaError> {
    shm::check_protocol(m.protocol)?;
    let kind = match m.step_kind {
        step_kind::GREEDY => StepKind::Greedy,
        step_kind::FUZZY => StepKind::Fuzzy,
        step_kind::BACKTRACK => StepKind::Backtrack,
        step_kind::UNWET => StepKind::Unwet,
        v => {
            return Err(SchemaError::Field {
                field: "step_kind",
                value: i64::from(v),
            });
        }
    };
    Ok(Answer {
        target: (m.has_target != 0).then(|| Cell::new(m.target_x, m.target_y)),
        kind,
        violations: m.violations,
        delay_high: m.delay_high != 0,
        decision_ns: m.decision_ns,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn observations_round_trip() {
        for opponent in [
            Intel::None,
            Intel::Sensed(Cell::new(-3, 40)),
            Intel::Octant { octant: 7, age: 3 },
        ] {
            for destination in [None, Some(Cell::new(9, 8))] {
                let o = Observation {
                    tick: 12,
                    position: Cell::new(5, 6),
                    destination,
                    opponent,
                };
                assert_eq!(observation(&obs_msg(&o, 4)).unwrap(), o);
            }
        }
    }

    #[test]
    fn answers_round_trip() {
        let m = move_msg(
            3,
            1,
            Cell::new(5, 5),
            Some(Move::ALL[1]),
            StepKind::Fuzzy,
            2,
            true,
            77,
        );
        let a = answer(&m).unwrap();
        assert_eq!(a.target, Some(Cell::new(5, 5).step(Move::ALL[1])));
        assert_eq!(
            (a.kind, a.violations, a.delay_high, a.decision_ns),
            (StepKind::Fuzzy, 2, true, 77)
        );
        let mut bad = m;
        bad.protocol = 0;
        assert!(answer(&bad).is_err());
    }
}
