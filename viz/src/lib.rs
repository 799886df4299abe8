//! # peg-viz
//!
//! Owns the pictures: terrain maps and 3D views (`peg render`), and later
//! game maps, animations and charts. Everything here turns world data into
//! RGB images in memory; writing files is the caller's job.
//!
//! It must not compute anything a game depends on.
