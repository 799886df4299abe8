//! The learners' value files of a game (`SPEC §7`; CONTRACT `--values DIR`):
//! which values a game starts from and where they go after it.
//!
//! A file belongs to one scenario and one role. The scenario's identity is
//! its name, a digest of its resolved TOML with the seed and the learning
//! rates left out (a run with another seed or more runs is the same
//! scenario; a change of rates gets its own, more specific error), and the
//! terrain's digest (a generated terrain follows the seed when the
//! scenario does not fix `terrain.seed`).

use peg_learner::{Learner, Rates, values};
use peg_world::Scenario;
use peg_world::scenario::{AgentRole, LearningSettings};
use sha2::{Digest, Sha256};
use std::path::Path;

/// What a value file must have been saved for (see the module doc).
pub fn identity(s: &Scenario, terrain_digest: &str) -> String {
    let key = Scenario {
        seed: 0,
        learning: LearningSettings::default(),
        ..s.clone()
    };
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
        let l = values::load(&path, &id, a.role.name(), rates).map_err(LearningError::Load)?;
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
