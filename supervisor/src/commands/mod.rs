//! One file per `peg` command: each parses its own arguments (clap) and
//! calls library code (`peg-game`, `peg-hosts`, `peg-lab`, `peg-viz`); the
//! arguments several commands share are in `scenario_args` and
//! `layout_args`, the atomic output folder in `output`.

pub mod bench;
pub mod ctl;
pub mod fis;
pub mod learn;
pub mod plan;
pub mod render;
pub mod replay;
pub mod run;
pub mod sweep;
