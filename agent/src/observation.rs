//! What the referee tells an agent at a tick (`SPEC §8`), and what the
//! agent answers.

use peg_world::{Cell, Move};
use serde::{Deserialize, Serialize};

/// What an agent knows of its opponent this tick (`SPEC §8`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Intel {
    /// No opponent (single-agent games).
    None,
    /// The opponent is inside this agent's metazone: its exact cell.
    Sensed(Cell),
    /// The opponent's octant (0 = east, counter-clockwise in 45° steps) as
    /// last reported, `age` of this agent's decisions ago.
    Octant { octant: u8, age: u32 },
}

/// One tick's observation: all an agent learns from outside besides its
/// metazone window.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Observation {
    pub tick: u32,
    /// Where the referee has the agent now (after the last committed tick).
    pub position: Cell,
    /// Rover and evader: the final destination.
    pub destination: Option<Cell>,
    pub opponent: Intel,
}

/// How the chosen step came about.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StepKind {
    /// The greedy step with no obstacle in the percept zone (`SPEC §6.5`).
    Greedy,
    /// The two-pass fuzzy step (`SPEC §6.4`).
    Fuzzy,
    /// A step back along the agent's own path (`SPEC §6.4` 3, `§6.5`).
    Backtrack,
    /// Backtracking out of a wetted window (`SPEC §6.5`).
    Unwet,
    /// A step along the path the `dstar` policy planned (`docs/policies.md`).
    Planned,
    /// A move chosen outside peg's agents and handed to the referee as it
    /// is: a policy written in Python (`docs/python.md`).
    External,
}

impl StepKind {
    /// Its name, as the replay spells it (`greedy`, `fuzzy`, ...).
    pub const fn name(self) -> &'static str {
        match self {
            StepKind::Greedy => "greedy",
            StepKind::Fuzzy => "fuzzy",
            StepKind::Backtrack => "backtrack",
            StepKind::Unwet => "unwet",
            StepKind::Planned => "planned",
            StepKind::External => "external",
        }
    }
}

/// An agent's answer for one tick.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Decision {
    /// The move, or `None` when the agent has no legal move and nothing to
    /// backtrack to (the game may end `stuck`).
    pub step: Option<Move>,
    pub kind: StepKind,
    /// The temporary destination of pass 1, when the fuzzy step ran.
    pub temp_destination: Option<Cell>,
    /// Violations the move makes (`SPEC §6.6`): obstacles of the 9 x 9 whose
    /// separation radius contains the new cell.
    pub violations: u32,
    /// The larger time-delay output of the step is high (`SPEC §6.6`): the
    /// move costs one more tick.
    pub delay_high: bool,
}
