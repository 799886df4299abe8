//! The agents' decision settings (`[decision]` of a scenario, `SPEC §4.1`,
//! `§6.5`, `§6.6`, and peg's departures in `docs/model.md`): what each key
//! means and its default. Parsing and range checks are the scenario's.

use serde::{Deserialize, Serialize};

/// Settings of the agents' decision (`SPEC §4.1`, `§6.5`, `§6.6`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DecisionSettings {
    /// Metazone clutter is high when it holds more obstacles than this (`SPEC §4.1`).
    pub clutter_threshold: u32,
    /// A cell visited more than this many times is bad (`SPEC §6.5`, loops).
    pub bad_visits: u32,
    /// A cell visited more than this many times is no longer chosen at all,
    /// so that an agent caught in a loop that wetting cannot see (a pocket
    /// of fewer than `wetting_cells` free cells, all bad) backtracks
    /// instead of stepping between the same cells for ever. Not in the
    /// thesis; 0 turns it off.
    pub loop_limit: u32,
    /// Handle wetting (`SPEC §6.5`); the thesis runs simulation 4 with and without.
    pub wetting: bool,
    /// Wetting: more than this many distinct visited cells in the 9 x 9.
    pub wetting_cells: u32,
    /// Pace: a time-delay output at or above this adds a tick (`SPEC §6.6`).
    pub high_delay: f64,
    /// What the fuzzy agent's passes aim at (`docs/model.md`, "Route").
    pub route: Route,
    /// `route = "memory"`: the extra cost, in tenths of a go tick, of
    /// entering a cell per obstacle whose reference radius covers it.
    pub route_penalty: u32,
    /// Whether that penalty falls as the known ground fills with radii
    /// (`docs/model.md`, "Dense clutter").
    pub route_scaling: RouteScaling,
    /// `route_scaling = "coverage"`: how steeply it falls, the power of
    /// the uncovered share (`docs/model.md`, "Route penalty").
    pub route_exponent: u32,
    /// `route = "memory"`: the utility pass 2 adds to the route's next
    /// cell when the agent has no intel on a pursuer; 0 turns it off.
    pub route_bonus: f64,
    /// How the separation map weighs the circles that cover a cell.
    pub separation: SeparationWeights,
    /// Which pass-2 candidates inside a separation radius are dropped.
    pub avoid: Avoid,
    /// Near the destination (in the 9 x 9): whether pass 2 still drops
    /// candidates inside a radius (`docs/model.md`, "Approach").
    pub approach: Approach,
    /// The `dstar` policy's costs (`docs/policies.md`): its stand-in for
    /// the radii, or the fuzzy agent's route costs. Left out of the
    /// resolved TOML at its default, so the keys of sweeps and the value
    /// files' scenario identities that predate it stay the same.
    #[serde(skip_serializing_if = "DstarCosts::is_near")]
    pub dstar_costs: DstarCosts,
}

/// What the `dstar` policy charges for a known obstacle
/// (`decision.dstar_costs`, `docs/policies.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DstarCosts {
    /// One go tick per known obstacle within Chebyshev 1: a stand-in for
    /// the radii, which a planner cannot know before it is there.
    #[default]
    Near,
    /// The fuzzy agent's route costs: the reference radii of the agent's
    /// attributes, `route_penalty` per covering radius, scaled as
    /// `route_scaling` and `route_exponent` say.
    Route,
}

impl DstarCosts {
    /// The default, for `skip_serializing_if`.
    pub fn is_near(&self) -> bool {
        *self == DstarCosts::Near
    }
}

/// What pass 2 drops for lying inside a radius once the destination is in
/// the agent's 9 x 9 (`docs/model.md`, "Approach").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Approach {
    /// Nothing: the destination may lie inside a radius, reached only
    /// through radii (the agent before the change).
    Open,
    /// Nothing only when the destination does lie inside a radius of an
    /// obstacle the window shows; else the same as everywhere.
    #[default]
    Radius,
}

/// How the separation map weighs overlapping circles (`docs/model.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum SeparationWeights {
    /// Each circle weighs 1/n of the n obstacles in view (the first specification).
    Share,
    /// A cell inside any circle is worth nothing.
    #[default]
    Any,
}

/// Pass-2 candidates dropped for lying inside a separation radius, unless
/// every candidate does (`docs/model.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Avoid {
    /// None (the first specification).
    None,
    /// Inside the reference radius of an obstacle (the agent's attributes).
    Reference,
    /// Inside a radius the fired systems gave (the agent's own).
    Own,
    /// Inside a reference radius, except the next cell of the agent's
    /// route (`decision.route = "memory"`), which crosses a radius only
    /// where going around costs more (`docs/model.md`).
    #[default]
    Route,
}

/// How the route's penalty per radius follows the clutter the agent has
/// seen (`docs/model.md`, "Dense clutter").
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RouteScaling {
    /// `route_penalty` whatever the clutter.
    Fixed,
    /// Scaled down once more than 30 % of the known enterable cells lie
    /// inside some radius, where going around every radius no longer pays.
    #[default]
    Coverage,
}

/// What the fuzzy agent's two passes and greedy step aim at.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Route {
    /// The final target itself, in a straight line (the thesis; the first
    /// specification of peg).
    Straight,
    /// The point where a least-cost path over the agent's own memory of the
    /// cells it has seen leaves its 9 x 9 (`docs/model.md`, "Route").
    #[default]
    Memory,
}

impl Default for DecisionSettings {
    fn default() -> Self {
        DecisionSettings {
            clutter_threshold: 8,
            bad_visits: 3,
            loop_limit: 12,
            wetting: true,
            wetting_cells: 23,
            high_delay: 6.5,
            route: Route::Memory,
            route_penalty: 1200,
            route_scaling: RouteScaling::Coverage,
            route_exponent: 4,
            route_bonus: 0.2,
            separation: SeparationWeights::Any,
            avoid: Avoid::Route,
            approach: Approach::Radius,
            dstar_costs: DstarCosts::Near,
        }
    }
}
