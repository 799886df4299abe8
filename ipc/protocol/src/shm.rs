//! The shared-memory schema (CONTRACT: the world owns it): what peg's
//! processes exchange over iceoryx2, under which service names, in which
//! byte layout. `docs/processes.md` tells who opens what.
//!
//! Every payload is `#[repr(C)]`, has no pointers, and carries an explicit
//! iceoryx2 type name ending in the schema version, so processes built
//! from different schema versions fail to open each other's services
//! (`IncompatibleTypes`) rather than misread them; every message also
//! carries [`PROTOCOL`], which the receiver checks and names in its error.
//!
//! The terrain is published once as a byte slice laid out as
//! [`TerrainHeader`] describes: heights (`f32`, native order), regions,
//! obstacles, then the resolved scenario as TOML. [`terrain_view`] reads
//! it in place: the layers an agent's window reads are the world's bytes.

use iceoryx2::prelude::ZeroCopySend;
use peg_world::TerrainView;

/// The message protocol version. Bump with any change to a payload or to
/// the meaning of a field; the type names below carry the payload layout's
/// version (2 added [`obs_kind::FINISH`] and the value services, no layout
/// change; 3 added the state delta to [`MoveMsg`], `peg/move.v2`, and the
/// `restore/<role>` service; 4 added [`obs_kind::NEXT`] and
/// [`world_event::NEXT`], processes that serve many games).
pub const PROTOCOL: u32 = 4;

/// The terrain sample's payload is a slice of these words: 8-byte
/// aligned, and its chunk the terrain's size. (A `[u8]` slice with an
/// 8-byte payload alignment would not do: iceoryx2 0.10 sizes a chunk as
/// the element's size rounded up to the alignment, times the elements,
/// so every byte took 8: a 300 x 300 game's terrain segment was 78 MB.)
pub type TerrainWord = u64;

/// The words that hold `len` terrain bytes.
pub fn terrain_words(len: usize) -> usize {
    len.div_ceil(std::mem::size_of::<TerrainWord>())
}

/// A terrain sample's payload as bytes (its last word may be padding).
pub fn terrain_bytes(words: &[TerrainWord]) -> &[u8] {
    // SAFETY: u8 has no alignment or validity requirements, and the
    // slice covers exactly the words' memory.
    unsafe { std::slice::from_raw_parts(words.as_ptr().cast::<u8>(), std::mem::size_of_val(words)) }
}

// Service names, relative to the game (`peg/<game>/<name>`, see `peg_ipc::Domain::service`).

/// Publish-subscribe `[TerrainWord]` with [`TerrainHeader`]: the world →
/// everyone, sent once (and per next game with a new terrain), history 1. An event service of the same name wakes those
/// waiting for it.
pub const TERRAIN: &str = "terrain";
/// Event: wakes the world (attach requests, commits, stop).
pub const WORLD_EVENTS: &str = "world";
/// Event: wakes the supervisor (world ready, agents' hellos and moves).
pub const SUPERVISOR_EVENTS: &str = "supervisor";
/// Publish-subscribe [`GameState`]: supervisor → world, once per tick.
pub const COMMIT: &str = "commit";
/// Publish-subscribe [`GameState`]: the world's authoritative game state,
/// history 1, for observers. Agents never open it.
pub const STATE: &str = "state";

/// Publish-subscribe [`ObsMsg`] (and event of the same name):
/// supervisor → the agent of `role` only.
pub fn obs_service(role: &str) -> String {
    format!("obs/{role}")
}

/// Publish-subscribe [`MoveMsg`]: the agent of `role` → supervisor.
pub fn move_service(role: &str) -> String {
    format!("move/{role}")
}

/// Publish-subscribe `[u8]`, learning modes: supervisor → the agent of
/// `role`, once after its hello: the values its learner starts from, as
/// the bytes of a value file (`peg_learner::values`, checksummed).
pub fn values_service(role: &str) -> String {
    format!("values/{role}")
}

/// Publish-subscribe `[u8]`: supervisor → a restarted agent of `role`
/// (started with `--resume`), once after its hello: the agent state to
/// continue from (`peg_agent::AgentState::encode`).
pub fn restore_service(role: &str) -> String {
    format!("{RESTORE_PREFIX}{role}")
}

/// What every `restore/<role>` service name starts with.
const RESTORE_PREFIX: &str = "restore/";

/// Publish-subscribe `[u8]`, learning modes: the agent of `role` →
/// supervisor, once, in answer to [`obs_kind::FINISH`]: its learner after
/// the game's last update, as the bytes of a value file.
pub fn learned_service(role: &str) -> String {
    format!("{LEARNED_PREFIX}{role}")
}

/// What every `learned/<role>` service name starts with.
const LEARNED_PREFIX: &str = "learned/";

/// Event ids on [`WORLD_EVENTS`].
pub mod world_event {
    /// A subscriber wants the terrain's history delivered.
    pub const ATTACH: usize = 1;
    /// A [`super::GameState`] was committed.
    pub const COMMIT: usize = 2;
    /// The game is over: exit.
    pub const STOP: usize = 3;
    /// A next game on the same processes (`docs/processes.md`, "Processes
    /// that stay"): reload the scenario and terrain files and, when the
    /// terrain's digest changed, publish the new terrain.
    pub const NEXT: usize = 4;
}

/// Event ids on [`SUPERVISOR_EVENTS`].
pub mod supervisor_event {
    /// The world published the terrain.
    pub const WORLD_READY: usize = 1;
    /// An agent wrote to its move service (hello or move).
    pub const AGENT: usize = 2;
}

/// Header of the terrain sample.
#[repr(C)]
#[derive(Debug, Clone, Copy, ZeroCopySend)]
#[type_name("peg/terrain-header.v1")]
pub struct TerrainHeader {
    pub protocol: u32,
    pub width: u32,
    pub height: u32,
    /// Bytes of the scenario TOML at the end of the slice.
    pub scenario_len: u32,
    /// `Terrain::view().digest()`, lower-case hex.
    pub digest: [u8; 64],
}

impl Default for TerrainHeader {
    fn default() -> Self {
        TerrainHeader {
            protocol: PROTOCOL,
            width: 0,
            height: 0,
            scenario_len: 0,
            digest: [b'0'; 64],
        }
    }
}

impl TerrainHeader {
    /// The digest as text.
    pub fn digest_str(&self) -> &str {
        std::str::from_utf8(&self.digest).unwrap_or("")
    }

    pub fn cells(&self) -> usize {
        self.width as usize * self.height as usize
    }

    /// Bytes of the whole slice.
    pub fn len(&self) -> usize {
        terrain_len(self.cells(), self.scenario_len as usize)
    }

    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// Bytes of a terrain slice of `cells` cells and a scenario of `scenario` bytes.
pub fn terrain_len(cells: usize, scenario: usize) -> usize {
    cells * 6 + scenario
}

/// Writes the layers and the scenario into `out` (of [`terrain_len`] bytes).
pub fn write_terrain(view: TerrainView<'_>, scenario: &str, out: &mut [u8]) {
    let n = view.heights().len();
    debug_assert_eq!(out.len(), terrain_len(n, scenario.len()));
    let (h, rest) = out.split_at_mut(4 * n);
    h.copy_from_slice(view.heights_bytes());
    let (r, rest) = rest.split_at_mut(n);
    r.copy_from_slice(view.regions());
    let (o, s) = rest.split_at_mut(n);
    o.copy_from_slice(view.obstacles());
    s.copy_from_slice(scenario.as_bytes());
}

/// Why a received message cannot be used.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum SchemaError {
    #[error(
        "protocol version {got}, this program speaks {PROTOCOL}: rebuild peg, peg-world and peg-agent together"
    )]
    Protocol { got: u32 },
    #[error("terrain sample: {0}")]
    Terrain(String),
    #[error("message field `{field}` has the invalid value {value}")]
    Field { field: &'static str, value: i64 },
    /// A frame of the Unix-socket transport that does not decode (`crate::uds`).
    #[error("malformed message: {0}")]
    Malformed(String),
}

/// Checks a message's protocol field.
pub fn check_protocol(got: u32) -> Result<(), SchemaError> {
    if got == PROTOCOL {
        Ok(())
    } else {
        Err(SchemaError::Protocol { got })
    }
}

/// The terrain and scenario of a received terrain sample, borrowed in
/// place (no copy): `bytes` is the sample's payload ([`terrain_bytes`]:
/// up to a word of padding after the header's length), or over a socket
/// the received bytes.
pub fn terrain_view<'a>(
    header: &TerrainHeader,
    bytes: &'a [u8],
) -> Result<(TerrainView<'a>, &'a str), SchemaError> {
    check_protocol(header.protocol)?;
    let n = header.cells();
    let padding = bytes.len().checked_sub(header.len());
    if padding.is_none_or(|p| p >= std::mem::size_of::<TerrainWord>()) {
        return Err(SchemaError::Terrain(format!(
            "{} bytes, the header says {}",
            bytes.len(),
            header.len()
        )));
    }
    let bytes = &bytes[..header.len()];
    let (h, rest) = bytes.split_at(4 * n);
    // SAFETY: every bit pattern is a valid f32, and `align_to` returns the
    // aligned middle only; a misaligned slice is refused below.
    let (pre, heights, post) = unsafe { h.align_to::<f32>() };
    if !pre.is_empty() || !post.is_empty() {
        return Err(SchemaError::Terrain(
            "heights are not 4-byte aligned".into(),
        ));
    }
    let (regions, rest) = rest.split_at(n);
    let (obstacles, scenario) = rest.split_at(n);
    let scenario = std::str::from_utf8(scenario)
        .map_err(|e| SchemaError::Terrain(format!("scenario is not UTF-8: {e}")))?;
    let view = TerrainView::new(header.width, header.height, heights, regions, obstacles)
        .ok_or_else(|| SchemaError::Terrain("layer lengths do not match the size".into()))?;
    Ok((view, scenario))
}

/// [`ObsMsg::kind`] values.
pub mod obs_kind {
    /// Decide: the fields hold this tick's observation.
    pub const DECIDE: u32 = 1;
    /// The game is over: exit.
    pub const STOP: u32 = 2;
    /// Learning modes: the game is over with the agent on (`x`, `y`) after
    /// tick `tick`. Make the last learning update and send the learner on
    /// `learned/<role>`; a STOP follows.
    pub const FINISH: u32 = 3;
    /// A next game on the same process (`docs/processes.md`, "Processes
    /// that stay"): `tick` is the game's number in the series (1 for the
    /// second game), `x` is 1 when the terrain changed (take the world's
    /// new terrain sample, or over a socket the terrain frames that
    /// follow). Build the agent again from the game folder's
    /// [`GAME_FILE`], say hello, take the start values (learning modes).
    pub const NEXT: u32 = 4;
}

/// The scenario of a process set's current game after its first, in the
/// game's folder (the iceoryx2 domain's root, or the socket folder):
/// written by the supervisor before it sends [`obs_kind::NEXT`].
pub const GAME_FILE: &str = "game.toml";

/// [`ObsMsg::intel`] values (`SPEC §8`).
pub mod intel_kind {
    pub const NONE: u8 = 0;
    pub const SENSED: u8 = 1;
    pub const OCTANT: u8 = 2;
}

/// One agent's observation for one tick (`SPEC §8`): its own position and
/// destination and the intel the referee allows. Nothing else.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend, serde::Serialize, serde::Deserialize,
)]
#[type_name("peg/obs.v1")]
pub struct ObsMsg {
    /// Increases with every request; the answer must carry it.
    pub seq: u64,
    pub protocol: u32,
    pub kind: u32,
    pub tick: u32,
    pub x: i32,
    pub y: i32,
    pub has_destination: u8,
    pub intel: u8,
    pub octant: u8,
    pub _pad: u8,
    pub dest_x: i32,
    pub dest_y: i32,
    /// The opponent's cell when `intel` is SENSED.
    pub opp_x: i32,
    pub opp_y: i32,
    /// Age of the octant report when `intel` is OCTANT.
    pub age: u32,
}

/// [`MoveMsg::kind`] values.
pub mod move_kind {
    /// First message of an agent: it is attached and ready.
    pub const HELLO: u32 = 1;
    /// The answer to an observation.
    pub const MOVE: u32 = 2;
}

/// [`MoveMsg::step_kind`] values (`StepKind`).
pub mod step_kind {
    pub const GREEDY: u8 = 0;
    pub const FUZZY: u8 = 1;
    pub const BACKTRACK: u8 = 2;
    pub const UNWET: u8 = 3;
    /// A step along a planned path (`peg-agent --policy dstar`).
    pub const PLANNED: u8 = 4;
    /// A move chosen outside peg's agents (a Python policy).
    pub const EXTERNAL: u8 = 5;
}

/// [`MoveMsg::delta_flags`] bits: which optional parts of the state delta are set.
pub mod delta_flag {
    pub const PENDING: u8 = 1;
    pub const UPDATE: u8 = 2;
    pub const MARK: u8 = 4;
    pub const MARK_DEST: u8 = 8;
    pub const UNWET: u8 = 16;
}

/// An agent's answer: its move, its own decision time, and what the
/// decision changed in its state (`peg_agent::Delta`), so that the
/// supervisor can hand a restarted agent the state after its last answer.
#[repr(C)]
#[derive(
    Debug, Clone, Copy, Default, PartialEq, ZeroCopySend, serde::Serialize, serde::Deserialize,
)]
#[type_name("peg/move.v2")]
pub struct MoveMsg {
    /// The `seq` of the observation answered (0 for HELLO).
    pub seq: u64,
    /// Wall time of the decision alone, measured by the agent.
    pub decision_ns: u64,
    pub protocol: u32,
    pub kind: u32,
    pub tick: u32,
    /// The agent's process id (HELLO).
    pub pid: u32,
    pub has_target: u8,
    pub step_kind: u8,
    pub delay_high: u8,
    pub _pad: u8,
    pub target_x: i32,
    pub target_y: i32,
    pub violations: u32,
    /// The agent's crate version, NUL-padded ASCII (HELLO).
    pub version: [u8; 16],
    /// State delta (MOVE): the FIS-input stream's word position after the
    /// decision, low and high halves.
    pub rng_pos_lo: u64,
    pub rng_pos_hi: u64,
    /// The pending learning step's reward (flag PENDING).
    pub pending_reward: f64,
    /// `R(s, a)` and `ρ` after the update the decision completed (flag UPDATE).
    pub update_value: f64,
    pub update_rho: f64,
    /// The wetted window marked no-go (flag MARK) and its kept destination (MARK_DEST).
    pub mark_x: i32,
    pub mark_y: i32,
    pub mark_dest_x: i32,
    pub mark_dest_y: i32,
    /// The escape's centre after the decision (flag UNWET).
    pub unwet_x: i32,
    pub unwet_y: i32,
    pub pending_state: u16,
    pub update_state: u16,
    pub pending_action: u8,
    pub update_action: u8,
    pub delta_flags: u8,
    pub _pad2: u8,
}

/// [`GameState::outcome`] values.
pub mod outcome_code {
    pub const RUNNING: u32 = 0;
    pub const CAPTURED: u32 = 1;
    pub const REACHED: u32 = 2;
    pub const TIMEOUT: u32 = 3;
    pub const STUCK: u32 = 4;
}

/// The committed state after a tick: every agent's exact cell. Only the
/// supervisor and the world open the services that carry it.
#[repr(C)]
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, ZeroCopySend)]
#[type_name("peg/state.v1")]
pub struct GameState {
    pub protocol: u32,
    pub tick: u32,
    pub outcome: u32,
    /// Bit r set when role r (rover 0, evader 1, pursuer 2) plays.
    pub present: u32,
    /// Cells by role: rover, evader, pursuer.
    pub cells: [[i32; 2]; 3],
}

/// The services with the QoS every process opens them with
/// (`open_or_create`, so start order does not matter). The creator's QoS
/// binds: the limits here are part of the schema.
pub mod services {
    use super::*;
    use iceoryx2::prelude::*;
    use iceoryx2::service::port_factory::{event, publish_subscribe};
    use peg_ipc::{Domain, IpcError};

    pub type IpcNode = Node<ipc::Service>;
    pub type PubSub<P, H = ()> = publish_subscribe::PortFactory<ipc::Service, P, H>;
    pub type Event = event::PortFactory<ipc::Service>;

    /// Enough processes for a game, a `peg ctl` and restarted agents whose
    /// dead predecessors are not yet cleaned up.
    const MAX_NODES: usize = 16;
    const MAX_PORTS: usize = 8;

    /// The terrain: one publisher (the world), history 1 so a late or
    /// restarted subscriber gets the one sample without a re-send. Every
    /// subscriber refers to the same chunk, but iceoryx2 preallocates
    /// chunks for the worst case: subscribers x (buffer + borrowed) +
    /// history + loan = 18, mapped (address space), the pages written only
    /// for the samples sent (docs/performance.md, "Terrain sizes").
    pub fn terrain(
        node: &IpcNode,
        d: &Domain,
    ) -> Result<PubSub<[TerrainWord], TerrainHeader>, IpcError> {
        node.service_builder(&d.service(TERRAIN)?)
            .publish_subscribe::<[TerrainWord]>()
            .user_header::<TerrainHeader>()
            .max_publishers(1)
            .max_subscribers(MAX_PORTS)
            .max_nodes(MAX_NODES)
            .history_size(1)
            .subscriber_max_buffer_size(1)
            .subscriber_max_borrowed_samples(1)
            .open_or_create()
            .map_err(|e| IpcError::iox(format!("game {}: service {TERRAIN}", d.game()), e))
    }

    /// An event service (wake-ups only; the data is in the pub-sub services).
    pub fn event(node: &IpcNode, d: &Domain, name: &str) -> Result<Event, IpcError> {
        node.service_builder(&d.service(name)?)
            .event()
            .max_listeners(MAX_PORTS)
            .max_notifiers(MAX_PORTS)
            .max_nodes(MAX_NODES)
            .open_or_create()
            .map_err(|e| IpcError::iox(format!("game {}: event {name}", d.game()), e))
    }

    /// A listener of the event service `name`.
    pub fn listener(
        node: &IpcNode,
        d: &Domain,
        name: &str,
    ) -> Result<iceoryx2::port::listener::Listener<ipc::Service>, IpcError> {
        event(node, d, name)?
            .listener_builder()
            .create()
            .map_err(|e| IpcError::iox(format!("game {}: listener of {name}", d.game()), e))
    }

    /// A notifier of the event service `name`.
    pub fn notifier(
        node: &IpcNode,
        d: &Domain,
        name: &str,
    ) -> Result<iceoryx2::port::notifier::Notifier<ipc::Service>, IpcError> {
        event(node, d, name)?
            .notifier_builder()
            .create()
            .map_err(|e| IpcError::iox(format!("game {}: notifier of {name}", d.game()), e))
    }

    /// The ports of an agent's own services: its process's, and a warm
    /// spare's or a restarted process's beside them until the dead
    /// predecessor's are cleaned up (docs/processes.md, "Warm spares").
    const SEAT_PORTS: usize = 2;

    fn small<P: std::fmt::Debug + ZeroCopySend + 'static>(
        node: &IpcNode,
        d: &Domain,
        name: &str,
        (publishers, subscribers): (usize, usize),
        history: usize,
    ) -> Result<PubSub<P>, IpcError> {
        node.service_builder(&d.service(name)?)
            .publish_subscribe::<P>()
            .max_publishers(publishers)
            .max_subscribers(subscribers)
            .max_nodes(MAX_NODES)
            .history_size(history)
            .subscriber_max_buffer_size(4)
            .subscriber_max_borrowed_samples(1)
            .open_or_create()
            .map_err(|e| IpcError::iox(format!("game {}: service {name}", d.game()), e))
    }

    /// `obs/<role>`: one publisher (the supervisor), the agent's
    /// subscribers ([`SEAT_PORTS`]).
    pub fn obs(node: &IpcNode, d: &Domain, role: &str) -> Result<PubSub<ObsMsg>, IpcError> {
        small(node, d, &obs_service(role), (1, SEAT_PORTS), 0)
    }

    /// `move/<role>`: the agent's publishers ([`SEAT_PORTS`]), one
    /// subscriber (the supervisor).
    pub fn moves(node: &IpcNode, d: &Domain, role: &str) -> Result<PubSub<MoveMsg>, IpcError> {
        small(node, d, &move_service(role), (SEAT_PORTS, 1), 0)
    }

    /// `values/<role>`, `learned/<role>` (learning modes) and
    /// `restore/<role>`: one value file or agent state each way. The
    /// agent's side has [`SEAT_PORTS`] (its subscriber to `values/<role>`
    /// and `restore/<role>`, its publisher to `learned/<role>`): a
    /// restarted agent opens its ports before the supervisor has cleaned
    /// up the dead predecessor's (docs/processes.md, "Restarts"); the
    /// supervisor's side has one.
    pub fn values(node: &IpcNode, d: &Domain, name: &str) -> Result<PubSub<[u8]>, IpcError> {
        let (publishers, subscribers) = match name.starts_with(LEARNED_PREFIX) {
            true => (SEAT_PORTS, 1),
            false => (1, SEAT_PORTS),
        };
        node.service_builder(&d.service(name)?)
            .publish_subscribe::<[u8]>()
            .max_publishers(publishers)
            .max_subscribers(subscribers)
            .max_nodes(MAX_NODES)
            .history_size(0)
            .subscriber_max_buffer_size(1)
            .subscriber_max_borrowed_samples(1)
            .open_or_create()
            .map_err(|e| IpcError::iox(format!("game {}: service {name}", d.game()), e))
    }

    /// `commit`: supervisor → world.
    pub fn commit(node: &IpcNode, d: &Domain) -> Result<PubSub<GameState>, IpcError> {
        small(node, d, COMMIT, (1, 1), 0)
    }

    /// `state`: the world → observers, history 1.
    pub fn state(node: &IpcNode, d: &Domain) -> Result<PubSub<GameState>, IpcError> {
        small(node, d, STATE, (1, MAX_PORTS), 1)
    }
}

/// `version` bytes of a [`MoveMsg`] from a version string.
pub fn version_bytes(v: &str) -> [u8; 16] {
    let mut out = [0u8; 16];
    for (o, b) in out.iter_mut().zip(v.bytes()) {
        *o = b;
    }
    out
}

/// The version string of [`version_bytes`].
pub fn version_str(v: &[u8; 16]) -> String {
    let end = v.iter().position(|b| *b == 0).unwrap_or(v.len());
    String::from_utf8_lossy(&v[..end]).into_owned()
}

#[cfg(test)]
mod tests {
    use super::*;
    use peg_ipc::Domain;
    use peg_world::Terrain;

    #[test]
    fn terrain_round_trips_through_bytes() {
        let t = Terrain::from_layers(
            3,
            2,
            vec![0.0, 0.5, 1.0, 0.2, 0.79, 0.8],
            vec![0, 4, 8, 0, 0, 0],
            vec![0, 0, 0, 1, 2, 0],
        )
        .unwrap();
        let scenario = "name = \"x\"\n";
        let mut buf = vec![0u64; terrain_len(6, scenario.len()).div_ceil(8)];
        // SAFETY: u64 storage viewed as bytes, for alignment like the sample's.
        let bytes = unsafe {
            std::slice::from_raw_parts_mut(
                buf.as_mut_ptr().cast::<u8>(),
                terrain_len(6, scenario.len()),
            )
        };
        write_terrain(t.view(), scenario, bytes);
        let mut digest = [0u8; 64];
        digest.copy_from_slice(t.view().digest().as_bytes());
        let header = TerrainHeader {
            protocol: PROTOCOL,
            width: 3,
            height: 2,
            scenario_len: scenario.len() as u32,
            digest,
        };
        let (v, s) = terrain_view(&header, bytes).unwrap();
        assert_eq!(v.digest(), t.view().digest());
        assert_eq!(s, scenario);
        let bad = TerrainHeader {
            protocol: PROTOCOL + 1,
            ..header
        };
        assert!(matches!(
            terrain_view(&bad, bytes),
            Err(SchemaError::Protocol { .. })
        ));
    }

    /// A restarted agent opens its ports while the dead predecessor's are
    /// still there (the supervisor cleans them up as the new process
    /// starts): every service with a port on the agent's side takes two
    /// such ports, and a third is refused, so the bound is the one meant.
    #[test]
    fn every_agent_side_port_fits_beside_a_dead_predecessors() {
        let d = Domain::new(&format!("proto-seat-ports-{}", std::process::id())).unwrap();
        let supervisor = d.node("supervisor").unwrap();
        let role = "rover";
        let _sup = (
            services::obs(&supervisor, &d, role)
                .unwrap()
                .publisher_builder()
                .create()
                .unwrap(),
            services::moves(&supervisor, &d, role)
                .unwrap()
                .subscriber_builder()
                .create()
                .unwrap(),
            services::values(&supervisor, &d, &values_service(role))
                .unwrap()
                .publisher_builder()
                .create()
                .unwrap(),
            services::values(&supervisor, &d, &learned_service(role))
                .unwrap()
                .subscriber_builder()
                .create()
                .unwrap(),
            services::values(&supervisor, &d, &restore_service(role))
                .unwrap()
                .publisher_builder()
                .create()
                .unwrap(),
        );
        let mut held: Vec<Box<dyn std::any::Any>> = Vec::new();
        let mut agent_ports = |name: &str| -> Vec<String> {
            let node = d.node(name).unwrap();
            let obs = services::obs(&node, &d, role).unwrap();
            let moves = services::moves(&node, &d, role).unwrap();
            let values = services::values(&node, &d, &values_service(role)).unwrap();
            let learned = services::values(&node, &d, &learned_service(role)).unwrap();
            let restore = services::values(&node, &d, &restore_service(role)).unwrap();
            let ports = (
                obs.subscriber_builder().create(),
                moves.publisher_builder().create(),
                values.subscriber_builder().create(),
                learned.publisher_builder().create(),
                restore.subscriber_builder().create(),
            );
            let opened = [
                ("obs", ports.0.is_ok()),
                ("move", ports.1.is_ok()),
                ("values", ports.2.is_ok()),
                ("learned", ports.3.is_ok()),
                ("restore", ports.4.is_ok()),
            ];
            let refused = opened
                .into_iter()
                .filter(|(_, ok)| !ok)
                .map(|(what, _)| what.to_string())
                .collect();
            // The ports stay open, as a dead process's do.
            held.push(Box::new((ports, node)));
            refused
        };
        let first = agent_ports("agent-a");
        let second = agent_ports("agent-b");
        let third = agent_ports("agent-c");
        drop(held);
        drop(_sup);
        drop(supervisor);
        d.remove_all();
        assert_eq!(first, Vec::<String>::new());
        assert_eq!(
            second,
            Vec::<String>::new(),
            "a successor beside the dead agent"
        );
        assert_eq!(third, ["obs", "move", "values", "learned", "restore"]);
    }

    #[test]
    fn versions_fit() {
        assert_eq!(version_str(&version_bytes("0.1.0")), "0.1.0");
    }
}
