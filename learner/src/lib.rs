//! # peg-learner
//!
//! Will own R-learning (`SPEC §7`): the 301-state coding of the 5 x 5
//! window, the value table and average reward, the update rule and the
//! versioned, checksummed value files. It depends on no other peg crate, so
//! it can be tested on its own.
//!
//! It must not decide moves (the agent fuses its learning map) or run games.
//! The learner arrives with its own issue; this crate reserves its place in
//! the workspace layout of CONTRACT.md.
