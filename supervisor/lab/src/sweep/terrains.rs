//! The terrains of a sweep's games: built (and so checked) before play,
//! kept where games share them, with the reference paths per terrain.

use super::{Game, Sweep, SweepError, run_parallel, scenario_message};
use peg_game::result::{PlanRecord, Roles};
use peg_world::{Scenario, ScenarioError, Terrain};
use std::collections::HashMap;
use std::sync::Arc;

impl Sweep {
    /// What the terrain of `s` depends on: two scenarios with equal keys
    /// build equal terrains (the generator's inputs and the cleared patches
    /// around the positions).
    pub(super) fn terrain_key(s: &Scenario) -> String {
        let spots: Vec<_> = s
            .game_agents()
            .unwrap_or_default()
            .iter()
            .map(|a| (a.start, a.destination))
            .collect();
        format!(
            "{}\n{} {}\n{spots:?}",
            toml::to_string(&s.terrain).unwrap_or_default(),
            s.terrain_seed(),
            s.obstacle_seed()
        )
    }

    /// Builds (and so checks) the terrain of every game in `games`, on
    /// `threads` threads. Terrains two or more games share are kept; the
    /// others are built again when their game is played, so memory stays
    /// small when every seed has its own terrain. Fails on the first game,
    /// in sweep order, whose terrain is refused — unless `skip`: then every
    /// refused terrain is kept in [`Terrains::refusal`] and its games are
    /// for the caller to leave out (`peg sweep --skip-unplayable`).
    pub fn prepare_terrains(
        &self,
        games: &[&Game],
        threads: usize,
        skip: bool,
    ) -> Result<Terrains, SweepError> {
        let mut users: HashMap<String, (usize, usize)> = HashMap::new();
        let mut distinct: Vec<(String, usize)> = Vec::new();
        for (i, g) in games.iter().enumerate() {
            let k = Sweep::terrain_key(&self.scenario(g));
            let e = users.entry(k.clone()).or_insert_with(|| {
                distinct.push((k, i));
                (i, 0)
            });
            e.1 += 1;
        }
        let mut built: Vec<Option<Result<Terrain, ScenarioError>>> =
            (0..distinct.len()).map(|_| None).collect();
        run_parallel(
            &distinct,
            threads,
            |(_, i)| peg_world::build_terrain(&self.scenario(games[*i]), "its scenario"),
            |i, r| {
                built[i] = Some(r);
                true
            },
        );
        let mut shared = HashMap::new();
        let mut refused = HashMap::new();
        for ((key, first), r) in distinct.iter().zip(built) {
            match r {
                Some(Ok(t)) if users.get(key).is_some_and(|u| u.1 > 1) => {
                    shared.insert(key.clone(), Arc::new(t));
                }
                Some(Err(e)) if skip => {
                    refused.insert(key.clone(), scenario_message(&e));
                }
                Some(Err(e)) => {
                    return Err(SweepError::Game {
                        file: self.file.clone(),
                        place: self.describe(games[*first]),
                        message: scenario_message(&e),
                    });
                }
                Some(Ok(_)) | None => {}
            }
        }
        Ok(Terrains {
            shared,
            refused,
            plans: Default::default(),
        })
    }
}

/// The terrains shared by several games of a sweep, and the reference
/// paths computed so far.
#[derive(Debug, Default)]
pub struct Terrains {
    pub(super) shared: HashMap<String, Arc<Terrain>>,
    /// By terrain key and reference radii: games that differ only in
    /// what the terrain does not depend on (policies, learning, intel)
    /// plan once.
    plans: std::sync::Mutex<HashMap<String, Roles<PlanRecord>>>,
    /// Terrains that could not be built (with `skip`), by terrain key: why.
    refused: HashMap<String, String>,
}

impl Terrains {
    /// Why game `g`'s terrain was refused, when it was (see
    /// [`Sweep::prepare_terrains`] with `skip`).
    pub fn refusal(&self, sweep: &Sweep, g: &Game) -> Option<&str> {
        if self.refused.is_empty() {
            return None;
        }
        self.refused
            .get(&Sweep::terrain_key(&sweep.scenario(g)))
            .map(String::as_str)
    }

    /// The reference paths of the agents of `s` on `view`, its terrain
    /// (`docs/plan.md`), computed once per terrain and radii.
    pub fn reference(
        &self,
        s: &Scenario,
        view: peg_world::TerrainView<'_>,
    ) -> Result<Roles<PlanRecord>, peg_agent::NetworkError> {
        let goals = peg_game::reference::goals(s)?;
        let key = format!("{}\n{goals:?}", Sweep::terrain_key(s));
        let plans = || {
            self.plans
                .lock()
                .unwrap_or_else(std::sync::PoisonError::into_inner)
        };
        if let Some(p) = plans().get(&key) {
            return Ok(p.clone());
        }
        let p = peg_game::reference::game_references(s, view)?;
        plans().insert(key, p.clone());
        Ok(p)
    }

    /// How many terrains are kept for sharing.
    pub fn shared(&self) -> usize {
        self.shared.len()
    }
}
