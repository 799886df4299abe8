//! Scenario files (TOML) and their resolution (`SPEC §2`, `§8`, `§9`).
//!
//! A scenario file is a partial description laid over a base: the built-in
//! `default` scenario or a preset named by `base = "sim5"`. Every key is
//! optional in the file; unknown keys are errors. The resolved [`Scenario`]
//! is complete and prints back as TOML (`--print-scenario`), and that print
//! parses again to the same scenario.

use crate::derive::{DeriveSettings, RegionsFrom};
use crate::geometry::Cell;
use crate::presets;
use crate::terrain::Level;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub use decision::{
    Approach, Avoid, DecisionSettings, DstarCosts, Route, RouteScaling, SeparationWeights,
};

mod check;
mod decision;
mod defaults;
#[cfg(test)]
mod tests;

/// The four game modes (`SPEC §9`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Mode {
    Single,
    SingleLearn,
    Pe,
    PeLearn,
}

impl Mode {
    pub const fn name(self) -> &'static str {
        match self {
            Mode::Single => "single",
            Mode::SingleLearn => "single-learn",
            Mode::Pe => "pe",
            Mode::PeLearn => "pe-learn",
        }
    }

    /// Pursuit-evasion (evader and pursuer) rather than a single rover.
    pub const fn is_pursuit(self) -> bool {
        matches!(self, Mode::Pe | Mode::PeLearn)
    }

    pub const fn learns(self) -> bool {
        matches!(self, Mode::SingleLearn | Mode::PeLearn)
    }
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Mode, String> {
        match s {
            "single" => Ok(Mode::Single),
            "single-learn" => Ok(Mode::SingleLearn),
            "pe" => Ok(Mode::Pe),
            "pe-learn" => Ok(Mode::PeLearn),
            _ => Err(format!(
                "unknown mode `{s}`, expected single, single-learn, pe or pe-learn"
            )),
        }
    }
}

/// How an agent decides (`docs/policies.md`): the thesis's cognitive
/// fuzzy agent (`SPEC §4-6`) or one of two baselines that share its
/// perception (`SPEC §3`), observation and move protocol, so any of them can
/// replace any running agent. The scenario names it per agent
/// (`[agents.evader] policy = "greedy"`); `peg-agent --policy` overrides it.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Policy {
    /// The thesis agent (`SPEC §6`).
    #[default]
    Fuzzy,
    /// One step straight at the target, or away from a sensed pursuer.
    Greedy,
    /// D* Lite path planning over the cells seen so far (freespace assumption).
    Dstar,
}

impl Policy {
    pub const ALL: [Policy; 3] = [Policy::Fuzzy, Policy::Greedy, Policy::Dstar];

    pub const fn name(self) -> &'static str {
        match self {
            Policy::Fuzzy => "fuzzy",
            Policy::Greedy => "greedy",
            Policy::Dstar => "dstar",
        }
    }

    /// The default policy (`fuzzy`), for `skip_serializing_if`: scenarios
    /// that do not name a policy print as before.
    pub fn is_default(&self) -> bool {
        *self == Policy::default()
    }
}

impl std::fmt::Display for Policy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Policy {
    type Err = String;
    fn from_str(s: &str) -> Result<Policy, String> {
        Policy::ALL
            .into_iter()
            .find(|p| p.name() == s)
            .ok_or_else(|| format!("unknown policy `{s}`, expected fuzzy, greedy or dstar"))
    }
}

/// A complete scenario: everything a game needs besides the seed's draws.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Scenario {
    /// A name for summaries and result files.
    pub name: String,
    /// Only in files: the scenario this file is laid over (`default` when absent).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub base: Option<String>,
    pub mode: Mode,
    /// The game seed (`SPEC §1`): every random stream derives from it.
    pub seed: u64,
    /// The game ends in `timeout` after this many ticks (`SPEC §8`).
    pub max_ticks: u32,
    pub terrain: TerrainSpec,
    pub obstacles: ObstacleTypes,
    pub agents: Agents,
    pub intel: Intel,
    pub fis: FisSettings,
    pub decision: DecisionSettings,
    pub learning: LearningSettings,
}

/// R-learning rates (`SPEC §7`), used in the learning modes.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LearningSettings {
    /// Step size of the value update.
    pub alpha: f64,
    /// Step size of the average-reward update.
    pub beta: f64,
    /// Weight of the violation term in the immediate reward (1 in `SPEC §7`).
    /// Not in the thesis: with the thesis's 1, learning does not lower
    /// violations over runs here; docs/learning.md has what 2 does.
    pub violation_weight: f64,
    /// Weight of the learning map in pass 2's fusion (0.2 in `SPEC §6.3`).
    pub map_weight: f64,
    /// How the learner codes its state (`docs/learning.md`): the thesis's
    /// 301 states of the 5 x 5 (`SPEC §7`), or `radii`. Left out of the
    /// resolved TOML while it is the thesis's, so the keys of sweeps and
    /// the value files' scenario identities that predate it stay the same.
    #[serde(skip_serializing_if = "StateCoding::is_thesis")]
    pub state: StateCoding,
    /// Pass 2 drops a move whose learned value for this state lies more
    /// than this below the best open move's (`docs/model.md` Departures,
    /// "Learned veto"); 0 (the thesis: the learning map only) turns it
    /// off. Left out of the resolved TOML at 0, as `state` is.
    #[serde(skip_serializing_if = "is_zero")]
    pub veto: f64,
}

/// Whether a setting is 0 (its default), for `skip_serializing_if`.
fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

/// The learner's state coding (`learning.state`, `docs/learning.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum StateCoding {
    /// `SPEC §7`: the positions of at most two obstacles of the 5 x 5
    /// (301 states).
    #[default]
    Thesis,
    /// Which of the 8 moves, counted from the target's octant, step
    /// inside a separation radius of the agent's own pass (256 states;
    /// `docs/model.md` Departures, "Learning state").
    Radii,
}

impl StateCoding {
    /// The default, for `skip_serializing_if`.
    pub fn is_thesis(&self) -> bool {
        *self == StateCoding::Thesis
    }
}

impl Default for LearningSettings {
    fn default() -> Self {
        LearningSettings {
            alpha: 0.3,
            beta: 0.01,
            violation_weight: 1.0,
            map_weight: 0.2,
            state: StateCoding::Thesis,
            veto: 0.0,
        }
    }
}

/// Where the terrain comes from and its grid (`SPEC §2`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TerrainSpec {
    pub width: u32,
    pub height: u32,
    /// Seed of the generated heights and regions; the game seed when absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Seed of the obstacle placement alone; the terrain seed when absent.
    /// (Thesis simulations 1 and 3 differ only in their obstacle placement.)
    #[serde(skip_serializing_if = "Option::is_none")]
    pub obstacle_seed: Option<u64>,
    /// A DEM file for the heights (`.asc`, `.tif`, `.tiff`, `.png`), relative
    /// to the scenario file. Without a `regions` layer its regions are
    /// derived from its slope (see `regions_from`); obstacles are generated
    /// unless their layer is given.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dem: Option<PathBuf>,
    /// A layer of region codes (0 go, 4 slow-go, 8 no-go), same shape as the DEM.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub regions: Option<PathBuf>,
    /// Where the regions of a DEM without a `regions` layer come from:
    /// `slope` (derived, the default with a DEM) or `generator` (seeded
    /// blobs, the only source without a DEM).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub regions_from: Option<RegionsFrom>,
    /// A layer of obstacles (0 none; 1 or 9 type 1; 2 or 7 type 2), same shape as the DEM.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub obstacles: Option<PathBuf>,
    /// How files larger or smaller than the grid are fitted to it.
    pub fit: crate::dem::Fit,
    /// With `fit = "crop"`: the south-west corner of the window, in file
    /// cells (x east, y north); the centred window when absent.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub crop_origin: Option<[u32; 2]>,
    pub generator: GeneratorSettings,
    /// Thresholds and units of regions derived from a DEM.
    pub derive: DeriveSettings,
}

/// Where a terrain's regions come from, once the scenario is resolved.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RegionSource {
    /// The `terrain.regions` layer file.
    Layer,
    /// Derived from the DEM (`crate::derive`).
    Slope,
    /// The generator's blobs.
    Generator,
}

impl TerrainSpec {
    /// Where the regions come from: the layer if given, else `regions_from`,
    /// else slope with a DEM and the generator without.
    pub fn region_source(&self) -> RegionSource {
        match (&self.regions, self.regions_from, &self.dem) {
            (Some(_), _, _) => RegionSource::Layer,
            (None, Some(RegionsFrom::Slope), _) => RegionSource::Slope,
            (None, Some(RegionsFrom::Generator), _) | (None, None, None) => RegionSource::Generator,
            (None, None, Some(_)) => RegionSource::Slope,
        }
    }
}

/// Parameters of the generated terrain (`SPEC §2`, default terrain).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeneratorSettings {
    /// Size in cells of the largest relief features (the first fBm octave).
    pub feature_size: f64,
    /// Amplitude ratio between successive octaves (0.5 is classic fBm; higher is rougher).
    pub roughness: f64,
    /// Share of the grid that is no-go, in coherent blobs.
    pub no_go_fraction: f64,
    /// Share of the grid that is slow-go, in coherent blobs.
    pub slow_go_fraction: f64,
    /// Size in cells of the region blobs.
    pub blob_size: f64,
    /// Probability that a go or slow-go cell holds an obstacle.
    pub obstacle_density: f64,
    /// Share of obstacles that are of type 1.
    pub type1_fraction: f64,
    /// Cells within this Chebyshev radius of a start or destination are made
    /// go and obstacle-free, so that the named positions are always usable.
    pub clear_radius: u32,
}

/// Lethality and penetrability of one obstacle type (`SPEC §2`). Either
/// may be left out of a file: the base scenario's value stands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObstacleAttributes {
    pub lethality: Level,
    pub penetrability: Level,
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ObstacleTypes {
    pub type1: ObstacleAttributes,
    pub type2: ObstacleAttributes,
}

/// One agent's attributes and positions (`SPEC §2`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AgentSpec {
    pub armour: Level,
    pub camouflage: Level,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub start: Option<Cell>,
    /// Rover and evader: the destination. The pursuer has none.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub destination: Option<Cell>,
    /// How the agent decides; `fuzzy` (the thesis agent) when absent.
    #[serde(skip_serializing_if = "Policy::is_default")]
    pub policy: Policy,
}

/// The agents a scenario names. Single-agent modes use `rover`, or the
/// evader's spec when no rover is given; pursuit modes use evader and pursuer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Agents {
    #[serde(skip_serializing_if = "Option::is_none")]
    pub rover: Option<AgentSpec>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub evader: Option<AgentSpec>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub pursuer: Option<AgentSpec>,
}

/// Intel periods (`SPEC §8`), in the receiving agent's own decisions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Intel {
    /// The evader is told the pursuer's octant every this many of its decisions.
    pub evader_period: u32,
    /// The pursuer is told the evader's octant every this many of its decisions.
    pub pursuer_period: u32,
}

/// How percept inputs become FIS inputs (`SPEC §4.2`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum InputMode {
    /// A random value inside the class range (the thesis).
    Sampled,
    /// The crisp measurement, or the class centre.
    Crisp,
}

/// Output sampling of the defuzzifier (`SPEC §5.1`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Grid {
    /// `linspace(lo, hi, points)`, end points included.
    Matlab,
    /// fuzzylite's midpoint rule with `points` samples.
    Midpoint,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FisSettings {
    pub inputs: InputMode,
    pub grid: Grid,
    pub points: u32,
    /// A folder of `fis1.fis` .. `fis5.fis` overriding the built-in systems.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub dir: Option<PathBuf>,
}

/// Which agent of a game, as the referee and the results name them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum AgentRole {
    Rover,
    Evader,
    Pursuer,
}

impl AgentRole {
    pub const fn name(self) -> &'static str {
        match self {
            AgentRole::Rover => "rover",
            AgentRole::Evader => "evader",
            AgentRole::Pursuer => "pursuer",
        }
    }
}

/// A role by its [`AgentRole::name`] (the command-line flags naming one).
impl std::str::FromStr for AgentRole {
    type Err = String;

    fn from_str(s: &str) -> Result<AgentRole, String> {
        [AgentRole::Rover, AgentRole::Evader, AgentRole::Pursuer]
            .into_iter()
            .find(|r| r.name() == s)
            .ok_or_else(|| format!("`{s}`: expected rover, evader or pursuer"))
    }
}

/// An agent of a resolved game: role, attributes and checked positions.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct GameAgent {
    pub role: AgentRole,
    pub armour: Level,
    pub camouflage: Level,
    pub start: Cell,
    pub destination: Option<Cell>,
    pub policy: Policy,
}

/// Why a scenario cannot be used. Each message names the file and the field.
#[derive(Debug, thiserror::Error)]
pub enum ScenarioError {
    #[error("{file}: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    /// Syntax, wrong types and unknown keys: toml's message carries line and column.
    #[error("{file}: {message}")]
    Toml { file: String, message: String },
    #[error("{file}: `base = \"{name}\"`: no such scenario; built-in ones are {known}")]
    UnknownBase {
        file: String,
        name: String,
        known: String,
    },
    #[error("unknown preset `{name}`; built-in ones are {known}")]
    UnknownPreset { name: String, known: String },
    #[error("{file}: `{field}`: {message}")]
    Invalid {
        file: String,
        field: String,
        message: String,
    },
    #[error("{file}: terrain: {message}")]
    Terrain { file: String, message: String },
}

/// The base name of [`Scenario::blank`].
pub const BLANK: &str = "blank";

/// Where a scenario came from, for messages and for relative paths.
#[derive(Debug, Clone)]
pub struct Origin {
    /// The name used in messages: a path, or `preset sim5`.
    pub label: String,
    /// Folder that relative file names are resolved against.
    pub dir: PathBuf,
}

impl Origin {
    pub fn preset(name: &str) -> Origin {
        Origin {
            label: format!("preset `{name}`"),
            dir: PathBuf::from("."),
        }
    }
}

/// Lays the keys of `over` onto `base`, table by table (`SPEC §2`: a file
/// is a partial scenario over its base).
fn merge(base: &mut toml::Table, over: toml::Table) {
    for (k, v) in over {
        match (base.get_mut(&k), v) {
            (Some(toml::Value::Table(b)), toml::Value::Table(o)) => merge(b, o),
            (_, v) => {
                base.insert(k, v);
            }
        }
    }
}

impl Scenario {
    /// Parses scenario text laid over its base, then checks every field.
    pub fn parse(text: &str, origin: &Origin) -> Result<Scenario, ScenarioError> {
        let file = origin.label.clone();
        // First pass on the file alone: syntax, types and unknown keys are
        // reported with the line and column of *this* file.
        let own: Scenario = toml::from_str(text).map_err(|e| ScenarioError::Toml {
            file: file.clone(),
            message: e.to_string(),
        })?;
        let table: toml::Table = toml::from_str(text).map_err(|e| ScenarioError::Toml {
            file: file.clone(),
            message: e.to_string(),
        })?;
        let mut merged = match own.base.as_deref() {
            None | Some("default") => toml_table(&Scenario::default()),
            Some(BLANK) => toml_table(&Scenario::blank()),
            Some(name) => {
                let base = presets::preset(name).ok_or_else(|| ScenarioError::UnknownBase {
                    file: file.clone(),
                    name: name.to_string(),
                    known: format!("{BLANK}, {}", presets::names().join(", ")),
                })?;
                toml_table(&base)
            }
        };
        merge(&mut merged, table);
        merged.remove("base");
        let mut s: Scenario =
            merged
                .try_into()
                .map_err(|e: toml::de::Error| ScenarioError::Toml {
                    file: file.clone(),
                    message: e.to_string(),
                })?;
        // Files name paths relative to themselves.
        for p in s.paths_mut() {
            if p.is_relative() {
                *p = origin.dir.join(&*p);
            }
        }
        s.check(&file)?;
        Ok(s)
    }

    /// Every file name the scenario holds (DEM, layers, fis folder), to
    /// resolve or rewrite them in one place.
    pub fn paths_mut(&mut self) -> impl Iterator<Item = &mut PathBuf> {
        [
            &mut self.terrain.dem,
            &mut self.terrain.regions,
            &mut self.terrain.obstacles,
            &mut self.fis.dir,
        ]
        .into_iter()
        .flatten()
    }

    /// Reads and parses a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| ScenarioError::Io {
            file: file.clone(),
            source,
        })?;
        let dir = path
            .parent()
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        Scenario::parse(&text, &Origin { label: file, dir })
    }

    /// A built-in scenario by name (`default`, `sim1`..`sim10`).
    pub fn preset(name: &str) -> Result<Scenario, ScenarioError> {
        presets::preset(name).ok_or_else(|| ScenarioError::UnknownPreset {
            name: name.to_string(),
            known: presets::names().join(", "),
        })
    }

    /// The fully resolved scenario as TOML (`--print-scenario`). It names
    /// `base = "blank"`, so it stands alone: parsing it gives this scenario.
    pub fn to_toml(&self) -> String {
        let standalone = Scenario {
            base: Some(BLANK.to_string()),
            ..self.clone()
        };
        let mut table = toml_table(&standalone);
        // `[terrain.derive]` only matters with a DEM: without one, printed
        // scenarios (and the digests made of them: value files, sweep keys)
        // stay as they were before the table existed.
        if self.terrain.dem.is_none()
            && self.terrain.derive == DeriveSettings::default()
            && let Some(toml::Value::Table(t)) = table.get_mut("terrain")
        {
            t.remove("derive");
        }
        toml::to_string(&table).expect("a scenario always serialises")
    }

    /// The default settings with no agents: the base of the presets and of
    /// printed scenarios, which name all their agents.
    pub fn blank() -> Scenario {
        Scenario {
            agents: Agents::default(),
            ..Scenario::default()
        }
    }

    /// The terrain seed actually used.
    pub fn terrain_seed(&self) -> u64 {
        self.terrain.seed.unwrap_or(self.seed)
    }

    pub fn obstacle_seed(&self) -> u64 {
        self.terrain
            .obstacle_seed
            .unwrap_or_else(|| self.terrain_seed())
    }

    /// The agents that play in this scenario's mode, in role order.
    /// Single modes: the rover (or, when none is given, the evader's spec
    /// as a rover). Pursuit modes: evader, then pursuer.
    pub fn game_agents(&self) -> Result<Vec<GameAgent>, (String, String)> {
        let want: &[(AgentRole, Option<AgentSpec>)] = if self.mode.is_pursuit() {
            &[
                (AgentRole::Evader, self.agents.evader),
                (AgentRole::Pursuer, self.agents.pursuer),
            ]
        } else {
            // A rover that names no start or destination of its own
            // takes the evader's, so `[agents.rover] camouflage = "low"`
            // over the default scenario plays the default route.
            let rover = match (self.agents.rover, self.agents.evader) {
                (Some(r), Some(e)) => Some(AgentSpec {
                    start: r.start.or(e.start),
                    destination: r.destination.or(e.destination),
                    ..r
                }),
                (r, e) => r.or(e),
            };
            &[(AgentRole::Rover, rover)]
        };
        want.iter()
            .map(|&(role, spec)| {
                let field = format!("agents.{}", role.name());
                let spec = spec.ok_or_else(|| {
                    (
                        field.clone(),
                        format!(
                            "mode `{}` needs this agent, and the scenario has none",
                            self.mode.name()
                        ),
                    )
                })?;
                let start = spec
                    .start
                    .ok_or_else(|| (format!("{field}.start"), "missing".to_string()))?;
                let destination = match (role, spec.destination) {
                    (AgentRole::Pursuer, d) => d,
                    (_, Some(d)) => Some(d),
                    (_, None) => {
                        return Err((format!("{field}.destination"), "missing".to_string()));
                    }
                };
                if destination == Some(start) && role != AgentRole::Pursuer {
                    return Err((
                        format!("{field}.destination"),
                        format!(
                            "{start} is the agent's start; the destination must be another cell"
                        ),
                    ));
                }
                Ok(GameAgent {
                    role,
                    armour: spec.armour,
                    camouflage: spec.camouflage,
                    start,
                    destination,
                    policy: spec.policy,
                })
            })
            .collect()
    }
}

fn toml_table(s: &Scenario) -> toml::Table {
    toml::Table::try_from(s).expect("a scenario always serialises to a table")
}
