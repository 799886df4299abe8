//! Watching a running iceoryx2 game from another process, read only
//! (`peg ctl watch`, `docs/processes.md` "Watching a game"): the terrain
//! and scenario from the world's terrain sample, viewed in place, and the
//! committed game state of every tick from the world's `state` service.
//!
//! Nobody waits for a watcher. The world publishes each state once and
//! goes on; the `state` service keeps the newest sample for a late
//! subscriber (history 1) and overwrites the oldest one in a slow
//! watcher's buffer (iceoryx2's safe overflow), so a watcher that falls
//! behind, or is stopped, skips ticks and never holds the game.

use crate::state::Committed;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use peg_ipc::{Domain, IpcError, Waited, wait_for};
use peg_protocol::shm::{self, GameState, SchemaError, TerrainHeader, services, world_event};
use peg_world::TerrainView;
use std::time::{Duration, Instant};

/// Why a game could not be watched.
#[derive(Debug, thiserror::Error)]
pub enum WatchError {
    #[error(transparent)]
    Ipc(#[from] IpcError),
    #[error("game `{game}`: {source}")]
    Schema {
        game: String,
        #[source]
        source: SchemaError,
    },
    #[error("game `{game}`: a state with the unknown outcome code {code}")]
    Outcome { game: String, code: u32 },
    #[error("game `{game}`: no terrain from its world within {ms} ms (is it an iceoryx2 game?)")]
    NoTerrain { game: String, ms: u128 },
}

/// A read-only view of one running game.
pub struct StateWatcher {
    domain: Domain,
    // Ports before the node: iceoryx2 wants them dropped first.
    terrain: Sample<ipc::Service, [shm::TerrainWord], TerrainHeader>,
    state: Subscriber<ipc::Service, GameState, ()>,
    _node: Node<ipc::Service>,
}

impl StateWatcher {
    /// Attaches to game `game`: subscribes to its `state`, then asks its
    /// world for the terrain and waits for it until `deadline`.
    pub fn open(game: &str, deadline: Instant) -> Result<StateWatcher, WatchError> {
        let domain = Domain::new(game)?;
        let iox =
            |what: &str, e: &dyn std::fmt::Debug| IpcError::iox(format!("game {game}: {what}"), e);
        let node = domain.node(&format!("watch-{}", std::process::id()))?;
        let state = services::state(&node, &domain)?
            .subscriber_builder()
            .create()
            .map_err(|e| iox("state subscriber", &e))?;
        let terrain = services::terrain(&node, &domain)?
            .subscriber_builder()
            .create()
            .map_err(|e| iox("terrain subscriber", &e))?;
        let ready = services::listener(&node, &domain, shm::TERRAIN)?;
        let world = services::notifier(&node, &domain, shm::WORLD_EVENTS)?;
        let started = Instant::now();
        let sample = loop {
            // The world hands its history (the terrain) to new
            // subscribers when asked, as it does for an agent.
            world
                .notify_with_custom_event_id(EventId::new(world_event::ATTACH))
                .map_err(|e| iox("attach request", &e))?;
            let slice = (Instant::now() + Duration::from_millis(100)).min(deadline);
            let here = || terrain.has_samples().unwrap_or(false);
            match wait_for(&ready, slice, Duration::ZERO, here, || false)? {
                Waited::Ready => {
                    if let Some(s) = terrain.receive().map_err(|e| iox("terrain", &e))? {
                        break s;
                    }
                }
                Waited::Stopped => {
                    return Err(IpcError::iox(format!("game {game}"), "stopped").into());
                }
                Waited::TimedOut if Instant::now() >= deadline => {
                    return Err(WatchError::NoTerrain {
                        game: game.to_string(),
                        ms: started.elapsed().as_millis(),
                    });
                }
                Waited::TimedOut => {}
            }
        };
        let w = StateWatcher {
            domain,
            terrain: sample,
            state,
            _node: node,
        };
        w.terrain()?;
        Ok(w)
    }

    /// The game's terrain and its resolved scenario (TOML), in place.
    pub fn terrain(&self) -> Result<(TerrainView<'_>, &str), WatchError> {
        shm::terrain_view(
            self.terrain.user_header(),
            shm::terrain_bytes(self.terrain.payload()),
        )
        .map_err(|source| WatchError::Schema {
            game: self.domain.game().to_string(),
            source,
        })
    }

    /// The newest committed state not seen yet, if one came (never
    /// blocks; older unread states are skipped).
    pub fn newest(&self) -> Result<Option<Committed>, WatchError> {
        let mut newest = None;
        while let Some(s) = self
            .state
            .receive()
            .map_err(|e| IpcError::iox(format!("game {}: state receive", self.domain.game()), e))?
        {
            shm::check_protocol(s.protocol).map_err(|source| WatchError::Schema {
                game: self.domain.game().to_string(),
                source,
            })?;
            newest = Some(Committed::decode(&s).ok_or_else(|| WatchError::Outcome {
                game: self.domain.game().to_string(),
                code: s.outcome,
            })?);
        }
        Ok(newest)
    }

    /// Leaves the game. If it ended meanwhile and its supervisor removed
    /// the domain while this watcher was attaching, what the attach made
    /// anew is removed too: a watcher leaves nothing in `/dev/shm`.
    pub fn close(self) {
        let StateWatcher {
            domain,
            terrain,
            state,
            _node,
        } = self;
        drop((terrain, state, _node));
        let _ = domain.remove_if_abandoned() || domain.remove_if_unclaimed();
    }
}
