//! # peg-agent
//!
//! Owns the cognitive agent's decision (`SPEC §3-6`): perception of its
//! zones, the Mamdani fuzzy engine and the five systems (`fuzzy`), mental
//! maps and the OODA step. A decision is a pure function of an observation,
//! the agent's own memory and its random stream.
//!
//! It must not see the whole grid, referee a game, or know about processes
//! and transports.

pub mod fuzzy;
