//! # peg-world
//!
//! Owns the world of a peg game: the grid geometry and conventions
//! (`SPEC §1`), the terrain layers (heights, regions, obstacles; `SPEC §2`),
//! scenario files and the built-in presets, the seeded terrain generator,
//! DEM import, regions derived from a DEM's slope and sea level,
//! reachability checks and full-knowledge reference paths (`plan`), the
//! seeded random streams every process derives from the game seed. The
//! world process (`peg-world`, the crate in `world/process`) publishes its
//! terrain; the messages it publishes are `peg-protocol`'s.
//!
//! The library must not decide anything an agent or the referee decides,
//! draw pictures, or know about processes and transports: it is the data
//! everyone agrees on.

pub mod dem;
pub mod geometry;
pub mod rng;
pub mod terrain;

pub use geometry::{Cell, Move};
pub use terrain::{Level, ObstacleType, Region, Terrain, TerrainView};
pub mod assemble;
pub mod derive;
pub mod generate;
pub mod plan;
pub mod presets;
pub mod reach;
pub mod scenario;

pub use assemble::{build_layers, build_terrain};
pub use scenario::{Mode, Scenario, ScenarioError};
