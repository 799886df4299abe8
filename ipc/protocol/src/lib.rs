//! # peg-protocol
//!
//! Owns what peg's processes say to each other, whatever carries it:
//! - `shm`: the shared-memory schema (the `#[repr(C)]` payloads with their
//!   versioned iceoryx2 type names, the service names, each service opened
//!   with its QoS on a `peg-ipc` node, and the terrain sample's byte
//!   layout);
//! - `uds`: the same turn protocol as serde messages over Unix sockets
//!   (bincode), the terrain sent in the shared-memory byte layout;
//! - `wire`: pure conversions between the agent's observation and decision
//!   and those messages.
//!
//! It must not hold a port, a socket or a process (those are `peg-ipc`'s
//! and the hosts'), nor decide or referee anything: the model crates
//! (`peg-world`, `peg-agent`, `peg-learner`) know nothing of it.

pub mod shm;
pub mod uds;
pub mod wire;
