//! DEM import (`SPEC §2`, imported terrain). Being written.
