//! The learners' value files of a game (`SPEC §7`; CONTRACT `--values DIR`):
//! which values a game starts from and where they go after it.
//!
//! A file belongs to one scenario and one role. The scenario's identity is
//! its name, a digest of its resolved TOML with the seed, the learning
//! rates and the agents' policies left out (a run with another seed or
//! more runs, or against another opponent policy, is the same scenario; a
//! change of rates gets its own, more specific error), and the
//! terrain's digest (a generated terrain follows the seed when the
//! scenario does not fix `terrain.seed`).

use peg_learner::{Learner, Rates, values};
use peg_world::Scenario;
use peg_world::scenario::{AgentRole, LearningSettings};
use sha2::{Digest, Sha256};
use std::path::Path;

/// What a value file must have been saved for (see the module doc).
pub fn identity(s: &Scenario, terrain_digest: &str) -> String {
    let mut key = Scenario {
        seed: 0,
        learning: LearningSettings::default(),
        ..s.clone()
    };
    // Who plays a seat is not the scenario: values learned against a
    // fuzzy pursuer load against a greedy one (only the fuzzy agent
    // learns; the others carry values unchanged, docs/policies.md).
    for spec in [
        &mut key.agents.rover,
        &mut key.agents.evader,
        &mut key.agents.pursuer,
    ]
    .into_iter()
    .flatten()
    {
        spec.policy = Default::default();
    }
    let digest = Sha256::digest(key.to_toml().as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    format!("{} scenario:{hex} terrain:{terrain_digest}", s.name)
}

/// Why the values of a game could not be loaded or saved.
#[derive(Debug, thiserror::Error)]
pub enum LearningError {
    #[error("{0} (use --fresh to start over on purpose)")]
    Load(#[source] values::ValueFileError),
    #[error(transparent)]
    Save(values::ValueFileError),
    #[error("learning.alpha / learning.beta: {0}")]
    Rates(#[from] peg_learner::RatesError),
}

/// The saved learners of the roles that play `s`, read from `dir`: a role
/// whose file does not exist (or every role, with `fresh`) is left out and
/// starts from new random values. A damaged or mismatched file is an
/// error; nothing is written.
pub fn load(
    s: &Scenario,
    terrain_digest: &str,
    dir: &Path,
    fresh: bool,
) -> Result<Vec<(AgentRole, Learner)>, LearningError> {
    let rates = Rates::new(s.learning.alpha, s.learning.beta)?;
    let id = identity(s, terrain_digest);
    let mut out = Vec::new();
    for a in s.game_agents().unwrap_or_default() {
        let path = values::values_path(dir, a.role.name());
        if fresh || !path.exists() {
            continue;
        }
        let coding = peg_agent::learning::coding_of(s.learning.state);
        let l =
            values::load(&path, &id, a.role.name(), rates, coding).map_err(LearningError::Load)?;
        out.push((a.role, l));
    }
    Ok(out)
}

/// Saves every learner into `dir` (one atomic file per role).
pub fn save(
    s: &Scenario,
    terrain_digest: &str,
    dir: &Path,
    learners: &[(AgentRole, Learner)],
) -> Result<(), LearningError> {
    let id = identity(s, terrain_digest);
    for (role, l) in learners {
        values::save(&values::values_path(dir, role.name()), l, &id, role.name())
            .map_err(LearningError::Save)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use peg_world::scenario::Policy;

    #[test]
    fn the_identity_ignores_seed_rates_and_policies_but_not_the_rest() {
        let s = Scenario::preset("sim10").unwrap();
        let base = identity(&s, "t");
        let mut other = s.clone();
        other.seed += 7;
        other.learning.alpha = 0.5;
        if let Some(p) = other.agents.pursuer.as_mut() {
            p.policy = Policy::Greedy;
        }
        assert_eq!(identity(&other, "t"), base);
        let mut moved = s.clone();
        if let Some(e) = moved.agents.evader.as_mut() {
            e.start = Some(peg_world::Cell::new(21, 30));
        }
        assert_ne!(identity(&moved, "t"), base);
        assert_ne!(identity(&s, "another terrain"), base);
    }
}
