//! # peg-agent
//!
//! Owns the cognitive agent's decision (`SPEC §3-6`): perception of its
//! zones, the Mamdani fuzzy engine and the five systems (`fuzzy`), mental
//! maps and the OODA step; the other policies an agent can play
//! (`policy`: `greedy`, `dstar`); and the fixed reference radii the
//! referee counts an agent's violations with (`reference`). A decision is
//! a pure function of an observation, the agent's own memory and its
//! random stream.
//!
//! It must not see the whole grid, referee a game, or know about processes
//! and transports.

pub mod agent;
pub mod fuzzy;
pub(crate) mod known;
pub mod learning;
pub mod maps;
pub mod network;
pub mod observation;
mod passes;
pub mod perception;
pub mod phases;
pub mod policy;
pub mod reference;
pub mod route;
pub mod state;
pub mod window;

pub use agent::{Agent, AgentConfig, Memory, Snapshot};
pub use network::{Network, NetworkError};
pub use observation::{Decision, Intel, Observation, StepKind};
pub use policy::{Player, Policy};
pub use state::{AgentState, Delta, StateError};
pub use window::Window;
