//! Playing the games: one game's runs in sequence, in process or on a
//! worker's agent processes, and the worker threads that play many (and
//! build terrains) in parallel.

use super::{Game, Sweep, SweepError, Terrains, scenario_message};
use peg_game::game::GameOptions;
use peg_game::result::GameResult;
use peg_hosts::processes::Layout;
use peg_world::Terrain;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

impl Sweep {
    /// Plays game `g` in `layout`: one game, or its runs in sequence with
    /// the learners carried in memory (as `peg learn`). Every run's
    /// result, in order.
    pub fn play(
        &self,
        g: &Game,
        terrains: &Terrains,
        layout: &mut Layout,
    ) -> Result<Vec<GameResult>, SweepError> {
        let s = self.scenario(g);
        let place = self.describe(g);
        let label = "its scenario";
        let built;
        let terrain: &Terrain = match terrains.shared.get(&Sweep::terrain_key(&s)) {
            Some(t) => t,
            None => {
                built = peg_world::build_terrain(&s, label).map_err(|e| SweepError::Game {
                    file: self.file.clone(),
                    place: place.clone(),
                    message: scenario_message(&e),
                })?;
                &built
            }
        };
        let reference = terrains
            .reference(&s, terrain.view())
            .map_err(|e| SweepError::Game {
                file: self.file.clone(),
                place: place.clone(),
                message: e.to_string(),
            })?;
        let mut learners = Vec::new();
        let mut out = Vec::new();
        for _ in 0..self.runs.unwrap_or(1) {
            let opts = GameOptions {
                learners,
                ..GameOptions::default()
            };
            let report =
                layout
                    .play(&s, terrain, label, &opts)
                    .map_err(|source| SweepError::Play {
                        file: self.file.clone(),
                        place: place.clone(),
                        source: Box::new(source),
                    })?;
            learners = report.learners;
            let mut result = report.result;
            result.reference = Some(reference.clone());
            out.push(result);
        }
        Ok(out)
    }
}

/// Runs `work` on every item on `threads` threads (a shared atomic index
/// hands out the items) and gives each result to `done` on this thread, in
/// completion order. When `done` returns false no further item is
/// started; the ones running finish and are dropped.
pub fn run_parallel<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    work: impl Fn(&T) -> R + Sync,
    done: impl FnMut(usize, R) -> bool,
) {
    run_parallel_with(items, threads, |_| (), |(), item| work(item), done);
}

/// [`run_parallel`] where each thread first makes its own state with
/// `init(thread)` (e.g. its agent processes), which `work` then uses.
pub fn run_parallel_with<T: Sync, R: Send, S>(
    items: &[T],
    threads: usize,
    init: impl Fn(usize) -> S + Sync,
    work: impl Fn(&mut S, &T) -> R + Sync,
    mut done: impl FnMut(usize, R) -> bool,
) {
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let threads = threads.clamp(1, items.len().max(1));
    std::thread::scope(|scope| {
        let (tx, rx) = std::sync::mpsc::channel::<(usize, R)>();
        for thread in 0..threads {
            let tx = tx.clone();
            let (next, stop, work, init) = (&next, &stop, &work, &init);
            scope.spawn(move || {
                let mut state = init(thread);
                while !stop.load(Ordering::Relaxed) {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(item) = items.get(i) else { break };
                    if tx.send((i, work(&mut state, item))).is_err() {
                        break;
                    }
                }
            });
        }
        drop(tx);
        for (i, r) in rx {
            if !done(i, r) {
                stop.store(true, Ordering::Relaxed);
                break;
            }
        }
    });
}
