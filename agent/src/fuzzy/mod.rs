//! Mamdani fuzzy inference (`SPEC §5`). Being written.
