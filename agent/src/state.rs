//! The agent's whole state, for restarts (`docs/processes.md`, "Restarts"):
//! [`AgentState`] is everything a decision depends on besides the
//! configuration and the terrain (memory, the position of the FIS-input
//! stream, the pending learning step, the learner), and [`Delta`] is what
//! one decision changed. The agent process sends the delta with every move;
//! the supervisor applies it to its copy ([`AgentState::apply`]), so it
//! always holds the state after the agent's last answer, and hands the
//! whole state ([`AgentState::encode`]) to a restarted process.

use crate::agent::Memory;
use peg_learner::{Learner, Rates, State, values};
use peg_world::Cell;
use std::path::Path;

/// Everything an agent carries from one decision to the next.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct AgentState {
    pub memory: Memory,
    /// Word position of the agent's `Purpose::FisInputs` stream.
    pub rng_pos: u128,
    /// Learning: the step waiting for its next state `(s, a, r)`.
    pub pending: Option<(State, usize, f64)>,
    pub learner: Option<Learner>,
}

/// What one decision changed in an [`AgentState`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Delta {
    /// The cell the decision was made on (`Memory::arrive`).
    pub arrived: Cell,
    /// The learning update the decision completed: `(s, a, R(s, a), ρ)` after it.
    pub update: Option<(State, usize, f64, f64)>,
    /// Wetting: the window centred here was marked no-go (all but the destination).
    pub mark: Option<(Cell, Option<Cell>)>,
    /// After the decision.
    pub unwet: Option<Cell>,
    pub rng_pos: u128,
    pub pending: Option<(State, usize, f64)>,
}

impl Default for Delta {
    fn default() -> Delta {
        Delta {
            arrived: Cell::new(0, 0),
            update: None,
            mark: None,
            unwet: None,
            rng_pos: 0,
            pending: None,
        }
    }
}

/// A state that cannot be read.
#[derive(Debug, thiserror::Error)]
pub enum StateError {
    #[error("agent state: {0}")]
    Format(String),
    #[error(transparent)]
    Values(#[from] peg_learner::ValueFileError),
    #[error(transparent)]
    Name(#[from] values::NameTooLong),
}

const MAGIC: &[u8; 8] = b"PEGSTAT1";

impl AgentState {
    /// The state of a new agent starting from `learner`.
    pub fn initial(learner: Option<Learner>) -> AgentState {
        AgentState {
            learner,
            ..AgentState::default()
        }
    }

    /// Applies one decision's changes, in the order the agent made them.
    pub fn apply(&mut self, d: &Delta) {
        self.memory.arrive(d.arrived);
        if let (Some(l), Some((s, a, v, rho))) = (self.learner.as_mut(), d.update) {
            l.set_entry(s, a, v, rho);
        }
        if let Some((centre, dest)) = d.mark {
            self.memory.mark_no_go(centre, dest);
        }
        self.memory.unwet = d.unwet;
        self.rng_pos = d.rng_pos;
        self.pending = d.pending;
    }

    /// The state as bytes; the learner as a value file under `identity`.
    pub fn encode(&self, identity: &str, role: &str) -> Result<Vec<u8>, StateError> {
        let mut out = Vec::with_capacity(64 + 16 * self.memory.visits.len());
        out.extend_from_slice(MAGIC);
        let cell = |o: &mut Vec<u8>, c: Cell| {
            o.extend_from_slice(&c.x.to_le_bytes());
            o.extend_from_slice(&c.y.to_le_bytes());
        };
        let opt = |o: &mut Vec<u8>, c: Option<Cell>| {
            o.push(u8::from(c.is_some()));
            cell(o, c.unwrap_or(Cell::new(0, 0)));
        };
        let m = &self.memory;
        let mut visits: Vec<(&Cell, &u32)> = m.visits.iter().collect();
        visits.sort_by_key(|(c, _)| (c.x, c.y));
        out.extend_from_slice(&(visits.len() as u32).to_le_bytes());
        for (c, n) in visits {
            cell(&mut out, *c);
            out.extend_from_slice(&n.to_le_bytes());
        }
        out.extend_from_slice(&(m.trail.len() as u32).to_le_bytes());
        for c in &m.trail {
            cell(&mut out, *c);
        }
        let mut no_go: Vec<&Cell> = m.own_no_go.iter().collect();
        no_go.sort_by_key(|c| (c.x, c.y));
        out.extend_from_slice(&(no_go.len() as u32).to_le_bytes());
        for c in no_go {
            cell(&mut out, *c);
        }
        opt(&mut out, m.unwet);
        opt(&mut out, m.last);
        out.extend_from_slice(&self.rng_pos.to_le_bytes());
        let (s, a, r) = self.pending.unwrap_or((State::CLEAR, 0, 0.0));
        out.push(u8::from(self.pending.is_some()));
        out.extend_from_slice(&(s.index() as u16).to_le_bytes());
        out.push(a as u8);
        out.extend_from_slice(&r.to_bits().to_le_bytes());
        match &self.learner {
            Some(l) => {
                let file = values::encode(l, identity, role)?;
                out.extend_from_slice(&(file.len() as u32).to_le_bytes());
                out.extend_from_slice(&file);
            }
            None => out.extend_from_slice(&0u32.to_le_bytes()),
        }
        Ok(out)
    }

    /// Reads [`AgentState::encode`]'s bytes; a learner is checked against
    /// `role` and `rates` (the agent's own). Returns the value file's identity too.
    pub fn decode(
        bytes: &[u8],
        role: &str,
        rates: Option<Rates>,
    ) -> Result<(AgentState, String), StateError> {
        let mut r = Reader { b: bytes, at: 0 };
        if r.take(8)? != MAGIC {
            return Err(StateError::Format("not an agent state".into()));
        }
        let mut st = AgentState::default();
        for _ in 0..r.u32()? {
            let c = r.cell()?;
            let n = r.u32()?;
            st.memory.visits.insert(c, n);
        }
        for _ in 0..r.u32()? {
            let c = r.cell()?;
            st.memory.trail.push(c);
        }
        for _ in 0..r.u32()? {
            let c = r.cell()?;
            st.memory.own_no_go.insert(c);
        }
        st.memory.unwet = r.opt_cell()?;
        st.memory.last = r.opt_cell()?;
        st.rng_pos = u128::from_le_bytes(r.take(16)?.try_into().expect("16 bytes"));
        let has = r.take(1)?[0] != 0;
        let s = u16::from_le_bytes(r.take(2)?.try_into().expect("2 bytes"));
        let a = r.take(1)?[0] as usize;
        let rw = f64::from_bits(u64::from_le_bytes(r.take(8)?.try_into().expect("8 bytes")));
        if has {
            let s = State::from_index(s.into())
                .ok_or_else(|| StateError::Format(format!("pending state {s}")))?;
            st.pending = Some((s, a, rw));
        }
        let n = r.u32()? as usize;
        let mut identity = String::new();
        if n > 0 {
            let label = format!("state/{role}");
            let file = values::decode(r.take(n)?, Path::new(&label))?;
            identity = file.identity.clone();
            let rates = rates.ok_or_else(|| {
                StateError::Format("a learner for an agent that does not learn".into())
            })?;
            // The agent's own state: the coding is the one it saved.
            let coding = file.learner.coding();
            st.learner = Some(values::check(
                file,
                Path::new(&label),
                &identity,
                role,
                rates,
                coding,
            )?);
        }
        if r.at != bytes.len() {
            return Err(StateError::Format("trailing bytes".into()));
        }
        Ok((st, identity))
    }
}

struct Reader<'a> {
    b: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], StateError> {
        let end = self
            .at
            .checked_add(n)
            .filter(|e| *e <= self.b.len())
            .ok_or_else(|| StateError::Format("truncated".into()))?;
        let s = &self.b[self.at..end];
        self.at = end;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, StateError> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().expect("4")))
    }
    fn cell(&mut self) -> Result<Cell, StateError> {
        let x = self.u32()? as i32;
        let y = self.u32()? as i32;
        Ok(Cell::new(x, y))
    }
    fn opt_cell(&mut self) -> Result<Option<Cell>, StateError> {
        let has = self.take(1)?[0] != 0;
        let c = self.cell()?;
        Ok(has.then_some(c))
    }
}
