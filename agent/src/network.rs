//! The network of the five fuzzy systems (`SPEC §5`, `§6.1`): loaded from
//! the shipped `.fis` files or a user's folder, compiled once, with the
//! goal-steer outputs defuzzified on the circle.

use crate::fuzzy::{EvalOptions, Evaluator, Fis, FisError, NoFire, Sampling, systems};
use peg_world::scenario::{FisSettings, Grid};
use std::path::{Path, PathBuf};

/// Input and output names each system must have, in order (`SPEC §5.3`).
const SHAPES: [(&[&str], &[&str]); 5] = [
    (
        &[
            "camouflage",
            "obstacle_altitude",
            "trafficability",
            "target_direction",
        ],
        &["climb", "time_delay_region", "goal_steer"],
    ),
    (
        &["armour", "obstacle_distance", "penetrability", "lethality"],
        &["separation", "time_delay_obstacle", "probability_trap"],
    ),
    (
        &[
            "obstacle_direction",
            "obstacle_distance",
            "clutter",
            "target_direction",
        ],
        &["separation", "probability_trap", "goal_steer"],
    ),
    (
        &["pursuer_direction", "target_direction", "camouflage"],
        &["goal_steer"],
    ),
    (&["pursuer_direction"], &["goal_steer"]),
];

/// Why the fuzzy systems could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum NetworkError {
    #[error("{file}: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}: {source}")]
    Fis {
        file: String,
        #[source]
        source: FisError,
    },
    #[error("{file}: expected {what} {expected:?}, found {found:?}")]
    Shape {
        file: String,
        what: &'static str,
        expected: Vec<String>,
        found: Vec<String>,
    },
}

/// The five compiled systems, `fis[0]` = FIS1.
#[derive(Clone)]
pub struct Network {
    /// Shared, so that a clone (every agent built from one load: the
    /// agents of a sweep's games, each game of processes that stay) costs
    /// nothing: cloning the five compiled systems took about 1 ms of a
    /// next game's 3 (docs/performance.md, "The world woken per tick").
    /// Evaluation only reads them (its scratch space is per thread).
    fis: std::sync::Arc<[Evaluator; 5]>,
}

impl std::fmt::Debug for Network {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_list()
            .entries(self.fis.iter().map(|e| e.fis().name.as_str()))
            .finish()
    }
}

impl Network {
    /// The built-in systems with the sampling of `settings`, or the files
    /// `fis1.fis`..`fis5.fis` of `settings.dir` when it is set. The
    /// built-in ones are compiled once per process and sampling, then
    /// shared ([`Network`] is a shared handle): a load took some 2.4 ms,
    /// about a third of an in-process game of the default scenario with
    /// its two agents, each game of a sweep loading them again. A user's
    /// files are read at every load, so that an edited file is seen.
    pub fn load(settings: &FisSettings) -> Result<Network, NetworkError> {
        type Compiled = Vec<((Grid, u32), Network)>;
        static BUILT_IN: std::sync::Mutex<Compiled> = std::sync::Mutex::new(Vec::new());
        if settings.dir.is_some() {
            return Network::compile(settings);
        }
        let key = (settings.grid, settings.points);
        // A panic elsewhere while the list was held leaves it whole: it is
        // only ever pushed to.
        let mut built = BUILT_IN.lock().unwrap_or_else(|e| e.into_inner());
        if let Some((_, net)) = built.iter().find(|(k, _)| *k == key) {
            return Ok(net.clone());
        }
        let net = Network::compile(settings)?;
        built.push((key, net.clone()));
        Ok(net)
    }

    /// Every system of `settings` parsed and compiled.
    fn compile(settings: &FisSettings) -> Result<Network, NetworkError> {
        let mut out = Vec::with_capacity(5);
        for n in 1..=5 {
            out.push(load_system(settings, n)?);
        }
        let Ok(fis) = <[Evaluator; 5]>::try_from(out) else {
            unreachable!("five shapes give five systems")
        };
        Ok(Network {
            fis: std::sync::Arc::new(fis),
        })
    }

    /// System `n` (1..=5).
    pub fn system(&self, n: usize) -> &Evaluator {
        &self.fis[n - 1]
    }
}

/// System `n` (1..=5) alone, as [`Network::load`] compiles it: the
/// built-in one or `fis{n}.fis` of `settings.dir`, with its shape checked.
pub fn load_system(settings: &FisSettings, n: usize) -> Result<Evaluator, NetworkError> {
    let sampling = match (settings.grid, settings.points) {
        (Grid::Matlab, 101) => Sampling::Matlab101,
        (Grid::Matlab, p) => Sampling::Matlab(p as usize),
        (Grid::Midpoint, p) => Sampling::Midpoint(p as usize),
    };
    let (inputs, outputs) = SHAPES[n - 1];
    let (fis, file) = match &settings.dir {
        Some(dir) => {
            let path: PathBuf = dir.join(format!("fis{n}.fis"));
            (read(&path)?, path.display().to_string())
        }
        None => (systems::shipped(n), format!("built-in fis{n}.fis")),
    };
    check_shape(&fis, &file, inputs, outputs)?;
    let mut opts = EvalOptions {
        sampling,
        no_fire: NoFire::Midpoint,
        ..EvalOptions::matlab()
    };
    if let Some(steer) = systems::goal_steer_output(&fis) {
        opts = opts.with_circular(steer);
    }
    Evaluator::new(&fis, opts).map_err(|source| NetworkError::Fis { file, source })
}

fn read(path: &Path) -> Result<Fis, NetworkError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|source| NetworkError::Io {
        file: file.clone(),
        source,
    })?;
    crate::fuzzy::parse_fis_bytes(&bytes).map_err(|source| NetworkError::Fis { file, source })
}

fn check_shape(
    fis: &Fis,
    file: &str,
    inputs: &[&str],
    outputs: &[&str],
) -> Result<(), NetworkError> {
    let names = |v: &[crate::fuzzy::Variable]| v.iter().map(|x| x.name.clone()).collect::<Vec<_>>();
    let want = |v: &[&str]| v.iter().map(|s| s.to_string()).collect::<Vec<_>>();
    if names(&fis.inputs) != want(inputs) {
        return Err(NetworkError::Shape {
            file: file.into(),
            what: "inputs",
            expected: want(inputs),
            found: names(&fis.inputs),
        });
    }
    if names(&fis.outputs) != want(outputs) {
        return Err(NetworkError::Shape {
            file: file.into(),
            what: "outputs",
            expected: want(outputs),
            found: names(&fis.outputs),
        });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shipped_systems_have_the_expected_shapes() {
        let n = Network::load(&FisSettings::default()).unwrap();
        assert_eq!(n.system(3).fis().rules.len(), 2601);
    }

    #[test]
    fn built_in_systems_are_compiled_once_per_sampling_and_user_files_read_each_time() {
        let default = FisSettings::default();
        let (a, b) = (
            Network::load(&default).unwrap(),
            Network::load(&default).unwrap(),
        );
        assert!(
            std::sync::Arc::ptr_eq(&a.fis, &b.fis),
            "one compilation shared"
        );
        let coarse = FisSettings {
            points: 51,
            ..FisSettings::default()
        };
        let c = Network::load(&coarse).unwrap();
        assert!(!std::sync::Arc::ptr_eq(&a.fis, &c.fis), "another sampling");
        // A user's folder: an edited file is seen at the next load.
        let dir = tempfile::tempdir().unwrap();
        for i in 1..=5 {
            std::fs::write(
                dir.path().join(format!("fis{i}.fis")),
                systems::shipped_text(i),
            )
            .unwrap();
        }
        let own = FisSettings {
            dir: Some(dir.path().to_path_buf()),
            ..FisSettings::default()
        };
        let first = Network::load(&own).unwrap();
        assert_eq!(
            first.system(2).fis().rules.len(),
            b.system(2).fis().rules.len()
        );
        std::fs::write(dir.path().join("fis2.fis"), systems::shipped_text(1)).unwrap();
        assert!(Network::load(&own).is_err(), "the edited file was read");
    }

    #[test]
    fn a_user_folder_with_a_wrong_system_is_named() {
        let dir = tempfile::tempdir().unwrap();
        for i in 1..=5 {
            let text = systems::shipped_text(if i == 2 { 1 } else { i });
            std::fs::write(dir.path().join(format!("fis{i}.fis")), text).unwrap();
        }
        let s = FisSettings {
            dir: Some(dir.path().to_path_buf()),
            ..FisSettings::default()
        };
        let e = Network::load(&s).unwrap_err().to_string();
        assert!(
            e.contains("fis2.fis") && e.contains("expected inputs"),
            "{e}"
        );
    }
}
