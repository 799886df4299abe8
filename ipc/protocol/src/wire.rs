//! The observation and the decision as plain messages of the world's
//! shared-memory schema (`peg_protocol::shm`), for whichever host moves them
//! between processes. Pure conversions: no transport here.

use crate::shm::{
    self, MoveMsg, ObsMsg, SchemaError, delta_flag, intel_kind, move_kind, obs_kind, step_kind,
};
use peg_agent::Delta;
use peg_agent::{Intel, Observation, StepKind};
use peg_learner::State;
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

/// The NEXT message: game `game` of a process set begins on the same
/// processes; `terrain_changed`: its terrain is not the last game's.
pub fn next_msg(game: u32, terrain_changed: bool, seq: u64) -> ObsMsg {
    ObsMsg {
        seq,
        protocol: shm::PROTOCOL,
        kind: obs_kind::NEXT,
        tick: game,
        x: i32::from(terrain_changed),
        ..ObsMsg::default()
    }
}

/// The STOP message: the game is over, the agent exits.
pub fn stop_msg() -> ObsMsg {
    ObsMsg {
        protocol: shm::PROTOCOL,
        kind: obs_kind::STOP,
        seq: u64::MAX,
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
        StepKind::Planned => step_kind::PLANNED,
        StepKind::External => step_kind::EXTERNAL,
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
    delta: &Delta,
) -> MoveMsg {
    let target = step.map(|m| position.step(m));
    let t = target.unwrap_or(Cell::new(0, 0));
    let mut flags = 0;
    let (ps, pa, pr) = match delta.pending {
        Some(p) => {
            flags |= delta_flag::PENDING;
            p
        }
        None => (State::CLEAR, 0, 0.0),
    };
    let (us, ua, uv, urho) = match delta.update {
        Some(u) => {
            flags |= delta_flag::UPDATE;
            u
        }
        None => (State::CLEAR, 0, 0.0, 0.0),
    };
    let zero = Cell::new(0, 0);
    let (mark, mark_dest) = match delta.mark {
        Some((c, d)) => {
            flags |= delta_flag::MARK;
            if d.is_some() {
                flags |= delta_flag::MARK_DEST;
            }
            (c, d.unwrap_or(zero))
        }
        None => (zero, zero),
    };
    if delta.unwet.is_some() {
        flags |= delta_flag::UNWET;
    }
    let unwet = delta.unwet.unwrap_or(zero);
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
        rng_pos_lo: delta.rng_pos as u64,
        rng_pos_hi: (delta.rng_pos >> 64) as u64,
        pending_reward: pr,
        update_value: uv,
        update_rho: urho,
        mark_x: mark.x,
        mark_y: mark.y,
        mark_dest_x: mark_dest.x,
        mark_dest_y: mark_dest.y,
        unwet_x: unwet.x,
        unwet_y: unwet.y,
        pending_state: ps.index() as u16,
        update_state: us.index() as u16,
        pending_action: pa as u8,
        update_action: ua as u8,
        delta_flags: flags,
        _pad2: 0,
    }
}

/// The state delta a MOVE message carries; `arrived` is the cell of the
/// observation it answers.
pub fn delta(m: &MoveMsg, arrived: Cell) -> Result<Delta, SchemaError> {
    let f = m.delta_flags;
    let state = |field: &'static str, v: u16| {
        State::from_index(v.into()).ok_or(SchemaError::Field {
            field,
            value: i64::from(v),
        })
    };
    let action = |field: &'static str, v: u8| {
        if usize::from(v) < 8 {
            Ok(usize::from(v))
        } else {
            Err(SchemaError::Field {
                field,
                value: i64::from(v),
            })
        }
    };
    let pending = if f & delta_flag::PENDING != 0 {
        Some((
            state("pending_state", m.pending_state)?,
            action("pending_action", m.pending_action)?,
            m.pending_reward,
        ))
    } else {
        None
    };
    let update = if f & delta_flag::UPDATE != 0 {
        Some((
            state("update_state", m.update_state)?,
            action("update_action", m.update_action)?,
            m.update_value,
            m.update_rho,
        ))
    } else {
        None
    };
    Ok(Delta {
        arrived,
        update,
        mark: (f & delta_flag::MARK != 0).then(|| {
            (
                Cell::new(m.mark_x, m.mark_y),
                (f & delta_flag::MARK_DEST != 0).then(|| Cell::new(m.mark_dest_x, m.mark_dest_y)),
            )
        }),
        unwet: (f & delta_flag::UNWET != 0).then(|| Cell::new(m.unwet_x, m.unwet_y)),
        rng_pos: u128::from(m.rng_pos_lo) | (u128::from(m.rng_pos_hi) << 64),
        pending,
    })
}

/// The answer a MOVE message carries.
pub fn answer(m: &MoveMsg) -> Result<Answer, SchemaError> {
    shm::check_protocol(m.protocol)?;
    let kind = match m.step_kind {
        step_kind::GREEDY => StepKind::Greedy,
        step_kind::FUZZY => StepKind::Fuzzy,
        step_kind::BACKTRACK => StepKind::Backtrack,
        step_kind::UNWET => StepKind::Unwet,
        step_kind::PLANNED => StepKind::Planned,
        step_kind::EXTERNAL => StepKind::External,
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
            &Delta {
                arrived: Cell::new(5, 5),
                update: Some((State::from_index(7).unwrap(), 3, 0.25, -0.5)),
                mark: Some((Cell::new(1, 2), Some(Cell::new(3, 4)))),
                unwet: Some(Cell::new(-1, 9)),
                rng_pos: (7u128 << 64) | 99,
                pending: Some((State::from_index(300).unwrap(), 7, 1.5)),
            },
        );
        let d = delta(&m, Cell::new(5, 5)).unwrap();
        assert_eq!(d.rng_pos, (7u128 << 64) | 99);
        assert_eq!(
            d.update,
            Some((State::from_index(7).unwrap(), 3, 0.25, -0.5))
        );
        assert_eq!(d.mark, Some((Cell::new(1, 2), Some(Cell::new(3, 4)))));
        assert_eq!(d.unwet, Some(Cell::new(-1, 9)));
        assert_eq!(d.pending, Some((State::from_index(300).unwrap(), 7, 1.5)));
        let plain = move_msg(
            1,
            1,
            Cell::new(0, 0),
            None,
            StepKind::Greedy,
            0,
            false,
            0,
            &Delta::default(),
        );
        assert_eq!(delta(&plain, Cell::new(0, 0)).unwrap(), Delta::default());
        let a = answer(&m).unwrap();
        assert_eq!(a.target, Some(Cell::new(5, 5).step(Move::ALL[1])));
        assert_eq!(
            (a.kind, a.violations, a.delay_high, a.decision_ns),
            (StepKind::Fuzzy, 2, true, 77)
        );
        let mut bad = m;
        bad.protocol = 0;
        assert!(answer(&bad).is_err());
        for k in [
            StepKind::Greedy,
            StepKind::Fuzzy,
            StepKind::Backtrack,
            StepKind::Unwet,
            StepKind::Planned,
            StepKind::External,
        ] {
            let mut m = m;
            m.step_kind = step_code(k);
            assert_eq!(answer(&m).unwrap().kind, k);
        }
        let mut unknown = m;
        unknown.step_kind = 200;
        assert!(answer(&unknown).is_err());
    }
}
