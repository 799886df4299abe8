//! `peg-world`: the world process of a multi-process game
//! (`docs/processes.md`). Started by `peg run`, which appends
//! `--game ID --scenario FILE`.
//!
//! It builds the terrain of the resolved scenario (or, with `--terrain`,
//! loads the layers the supervisor already built), publishes it once in
//! shared memory (layers and scenario TOML in one sample, history 1), and
//! from then on only wakes when asked: an attaching subscriber's request
//! (delivering the history to it), a committed tick from the supervisor
//! (republished as the authoritative game state), or stop.

use anyhow::{Context, Result, bail};
use clap::Parser;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::port::update_connections::UpdateConnections;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory;
use peg_ipc::Domain;
use peg_protocol::shm::{self, TerrainHeader, services, supervisor_event, world_event};
use peg_world::{Scenario, build_terrain};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Debug, Parser)]
#[command(name = "peg-world", version, about = "The world process of a peg game")]
struct Args {
    /// The game to join (names the shared-memory domain).
    #[arg(long, value_name = "ID")]
    game: String,
    /// The resolved scenario (TOML), as `peg run` wrote it.
    #[arg(long, value_name = "FILE")]
    scenario: PathBuf,
    /// Load the terrain layers from FILE instead of building them: the
    /// bytes of the shared-memory layout without the scenario (f32
    /// heights, then region and obstacle codes), as `peg run` writes them
    /// beside the scenario so that the terrain is built once per game.
    #[arg(long, value_name = "FILE", requires = "digest")]
    terrain: Option<PathBuf>,
    /// With --terrain: the layers' digest (`TerrainView::digest`), published as given.
    #[arg(long, value_name = "HEX", requires = "terrain")]
    digest: Option<String>,
    /// Exit when no supervisor event came for this long.
    #[arg(long, value_name = "S", default_value_t = 3600)]
    idle_timeout_s: u64,
}

fn main() -> ExitCode {
    // SIGINT/SIGTERM, and the supervisor's death, stop the world at its
    // next wait slice; it then leaves cleanly.
    let parent = peg_ipc::process::start_child();
    let args = Args::parse();
    let ran = run(&args);
    // Every node and port is dropped by now.
    let ran = ran
        .as_ref()
        .map_err(|e| e.as_ref() as &(dyn std::error::Error + 'static));
    peg_ipc::process::exit_child("peg-world", Some(&args.game), parent, ran.copied())
}

fn run(args: &Args) -> Result<()> {
    let domain = Domain::new(&args.game)?;
    let label = args.scenario.display().to_string();
    let scenario = Scenario::load(&args.scenario)?;
    let text =
        std::fs::read_to_string(&args.scenario).with_context(|| format!("reading {label}"))?;
    let layers = terrain_layers(args, &scenario, &label)?;

    let node = domain.node("world")?;
    let mut terrain = Published::publish(&node, &domain, layers, &text)?;
    let commits = services::commit(&node, &domain)?
        .subscriber_builder()
        .create()
        .map_err(|e| peg_ipc::IpcError::iox("commit subscriber", e))?;
    let state = services::state(&node, &domain)?
        .publisher_builder()
        .create()
        .map_err(|e| peg_ipc::IpcError::iox("state publisher", e))?;
    let supervisor = services::event(&node, &domain, shm::SUPERVISOR_EVENTS)?
        .notifier_builder()
        .create()
        .map_err(|e| peg_ipc::IpcError::iox("supervisor notifier", e))?;
    supervisor
        .notify_with_custom_event_id(EventId::new(supervisor_event::WORLD_READY))
        .map_err(|e| peg_ipc::IpcError::iox("world ready", e))?;
    tracing::info!(game = %args.game, bytes = terrain.len, "terrain published");
    serve(args, &mut terrain, &commits, &state, &supervisor)
}

/// The first phase: builds the scenario's terrain layers, or loads them
/// (`--terrain`, with `--digest`).
fn terrain_layers(args: &Args, scenario: &Scenario, label: &str) -> Result<Layers> {
    let started = Instant::now();
    let layers = match (&args.terrain, &args.digest) {
        (Some(file), Some(digest)) => Layers::load(file, digest, scenario)?,
        _ => Layers::Built(build_terrain(scenario, label)?),
    };
    let (width, height) = layers.size();
    tracing::info!(
        width,
        height,
        ms = started.elapsed().as_millis() as u64,
        loaded = args.terrain.is_some(),
        "terrain ready"
    );
    Ok(layers)
}

/// The published terrain and the ports that hand it to attaching agents,
/// kept while the world serves. The fields are dropped in the reverse of
/// their opening order.
struct Published {
    publisher: Publisher<ipc::Service, [shm::TerrainWord], TerrainHeader>,
    _service: PortFactory<ipc::Service, [shm::TerrainWord], TerrainHeader>,
    wake: Listener<ipc::Service>,
    terrain_ready: Notifier<ipc::Service>,
    /// The last sample's length in bytes, and its terrain's digest.
    len: usize,
    digest: String,
}

impl Published {
    /// The second phase: publishes the terrain (the layers and the
    /// scenario's `text`) in one sample and wakes the agents already
    /// subscribed; the layers are dropped once written.
    fn publish(
        node: &Node<ipc::Service>,
        domain: &Domain,
        layers: Layers,
        text: &str,
    ) -> Result<Published> {
        let (width, height) = layers.size();
        // Listen before publishing: an agent that subscribed before the send
        // gets the sample from it and the wake-up below; one that subscribes
        // later asks (ATTACH), which this listener is there to hear.
        let terrain_ready = services::event(node, domain, shm::TERRAIN)?
            .notifier_builder()
            .create()
            .map_err(|e| peg_ipc::IpcError::iox("terrain notifier", e))?;
        let wake = services::event(node, domain, shm::WORLD_EVENTS)?
            .listener_builder()
            .create()
            .map_err(|e| peg_ipc::IpcError::iox("world listener", e))?;
        let terrain_svc = services::terrain(node, domain)?;
        let len = shm::terrain_len(width as usize * height as usize, text.len());
        // A next game's terrain may be larger (`world_event::NEXT`): the
        // segment then grows instead of refusing the loan.
        let publisher = terrain_svc
            .publisher_builder()
            .initial_max_slice_len(shm::terrain_words(len))
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .max_loaned_samples(1)
            .create()
            .map_err(|e| peg_ipc::IpcError::iox("terrain publisher", e))?;
        let mut published = Published {
            publisher,
            _service: terrain_svc,
            wake,
            terrain_ready,
            len,
            digest: String::new(),
        };
        published.send(layers, text)?;
        Ok(published)
    }

    /// Publishes `layers` and the scenario's `text` in one sample (the
    /// layers are dropped once written) and wakes the subscribed agents.
    fn send(&mut self, layers: Layers, text: &str) -> Result<()> {
        let (width, height) = layers.size();
        let len = shm::terrain_len(width as usize * height as usize, text.len());
        let digest_hex = layers.digest();
        let mut digest = [0u8; 64];
        digest.copy_from_slice(digest_hex.as_bytes());
        let mut sample = self
            .publisher
            .loan_slice_uninit(shm::terrain_words(len))
            .map_err(|e| peg_ipc::IpcError::iox("terrain sample", e))?;
        *sample.user_header_mut() = TerrainHeader {
            protocol: shm::PROTOCOL,
            width,
            height,
            scenario_len: u32::try_from(text.len()).context("scenario too long")?,
            digest,
        };
        // Write the bytes in place: no terrain-sized temporary.
        let out = sample.payload_mut();
        // SAFETY: the words' memory as bytes (u8 has no alignment or
        // validity requirements); every byte is written below, the layers
        // and scenario by `write` and the last word's padding with zeros,
        // before `assume_init`.
        let bytes = unsafe {
            std::slice::from_raw_parts_mut(
                out.as_mut_ptr().cast::<u8>(),
                std::mem::size_of_val(out),
            )
        };
        let (data, padding) = bytes.split_at_mut(len);
        layers.write(text, data);
        padding.fill(0);
        // SAFETY: fully initialised above.
        let sample = unsafe { sample.assume_init() };
        sample
            .send()
            .map_err(|e| peg_ipc::IpcError::iox("terrain send", e))?;
        self.len = len;
        self.digest = digest_hex;
        drop(layers);
        self.terrain_ready
            .notify()
            .map_err(|e| peg_ipc::IpcError::iox("terrain ready", e))?;
        Ok(())
    }

    /// A next game (`world_event::NEXT`): the scenario and the digest the
    /// supervisor wrote beside its first ones (`--scenario`, and
    /// `terrain.sha256` beside `--terrain`); a terrain whose digest is not
    /// the published one is loaded from `--terrain` and published.
    fn next(&mut self, args: &Args) -> Result<()> {
        let (Some(file), Some(_)) = (&args.terrain, &args.digest) else {
            bail!("a next game needs a world started with --terrain");
        };
        let digest_file = file.with_extension("sha256");
        let digest = std::fs::read_to_string(&digest_file)
            .with_context(|| format!("reading {}", digest_file.display()))?;
        let digest = digest.trim();
        if digest == self.digest {
            tracing::debug!("next game: the same terrain");
            return Ok(());
        }
        let started = Instant::now();
        let scenario = Scenario::load(&args.scenario)?;
        let text = std::fs::read_to_string(&args.scenario)
            .with_context(|| format!("reading {}", args.scenario.display()))?;
        let layers = Layers::load(file, digest, &scenario)?;
        let loaded = started.elapsed();
        self.send(layers, &text)?;
        tracing::info!(
            bytes = self.len,
            load_us = loaded.as_micros() as u64,
            all_us = started.elapsed().as_micros() as u64,
            "next game: terrain published"
        );
        Ok(())
    }
}

/// The last phase: serves until stopped, waking when asked (attach
/// requests: the terrain handed to new subscribers; commits, at most every
/// few milliseconds) and once per wait slice; the commits are republished
/// as the game's state.
fn serve(
    args: &Args,
    terrain: &mut Published,
    commits: &Subscriber<ipc::Service, shm::GameState, ()>,
    state: &Publisher<ipc::Service, shm::GameState, ()>,
    supervisor: &Notifier<ipc::Service>,
) -> Result<()> {
    let idle = Duration::from_secs(args.idle_timeout_s);
    let mut last = Instant::now();
    loop {
        let mut stop = false;
        let mut next = false;
        let mut woke = false;
        // A signal (SIGCONT after a SIGSTOP, a stop signal) only ends
        // this slice early: the flags below decide.
        peg_ipc::timed_wait(&terrain.wake, peg_ipc::WAIT_SLICE, |a| {
            woke = true;
            stop |= a.id.as_value() == world_event::STOP;
            next |= a.id.as_value() == world_event::NEXT;
        })?;
        if next {
            terrain.next(args)?;
            supervisor
                .notify_with_custom_event_id(EventId::new(supervisor_event::WORLD_READY))
                .map_err(|e| peg_ipc::IpcError::iox("world ready", e))?;
        }
        if woke {
            last = Instant::now();
            // Attach requests: hand the history (the terrain) to new
            // subscribers, then wake them.
            terrain
                .publisher
                .update_connections()
                .map_err(|e| peg_ipc::IpcError::iox("terrain connections", e))?;
            terrain
                .terrain_ready
                .notify()
                .map_err(|e| peg_ipc::IpcError::iox("terrain ready", e))?;
        }
        // The supervisor wakes the world for commits only every few
        // milliseconds: a slice that ended unwoken takes them too, so that
        // a watcher is never more than a slice behind.
        while let Some(c) = commits
            .receive()
            .map_err(|e| peg_ipc::IpcError::iox("commit receive", e))?
        {
            shm::check_protocol(c.protocol)?;
            state
                .send_copy(*c)
                .map_err(|e| peg_ipc::IpcError::iox("state send", e))?;
        }
        // After the commits: the supervisor commits the game's last state
        // and then stops the world, often in one wake-up, and a watcher
        // must still see that state.
        if stop || peg_ipc::stop_requested() {
            tracing::info!("stop");
            return Ok(());
        }
        if !woke && last.elapsed() > idle {
            bail!("no word from the supervisor for {} s", args.idle_timeout_s);
        }
    }
}

/// The terrain layers the world publishes: built here, or loaded from the
/// file the supervisor wrote (`--terrain`), with the digest it gave.
enum Layers {
    Built(peg_world::Terrain),
    Loaded {
        width: u32,
        height: u32,
        bytes: Vec<u8>,
        digest: String,
    },
}

impl Layers {
    fn load(file: &std::path::Path, digest: &str, scenario: &Scenario) -> Result<Layers> {
        let (width, height) = (scenario.terrain.width, scenario.terrain.height);
        let cells = width as usize * height as usize;
        let bytes = std::fs::read(file).with_context(|| format!("reading {}", file.display()))?;
        if bytes.len() != shm::terrain_len(cells, 0) {
            bail!(
                "{}: {} bytes, a {width} x {height} terrain has {}",
                file.display(),
                bytes.len(),
                shm::terrain_len(cells, 0)
            );
        }
        if digest.len() != 64 || !digest.bytes().all(|b| b.is_ascii_hexdigit()) {
            bail!("--digest: expected 64 hex digits, got `{digest}`");
        }
        Ok(Layers::Loaded {
            width,
            height,
            bytes,
            digest: digest.to_string(),
        })
    }

    fn size(&self) -> (u32, u32) {
        match self {
            Layers::Built(t) => (t.view().width(), t.view().height()),
            Layers::Loaded { width, height, .. } => (*width, *height),
        }
    }

    fn digest(&self) -> String {
        match self {
            Layers::Built(t) => t.view().digest(),
            Layers::Loaded { digest, .. } => digest.clone(),
        }
    }

    /// Writes the layers and the scenario into a sample's payload.
    fn write(&self, scenario: &str, out: &mut [u8]) {
        match self {
            Layers::Built(t) => shm::write_terrain(t.view(), scenario, out),
            Layers::Loaded { bytes, .. } => {
                let (layers, text) = out.split_at_mut(bytes.len());
                layers.copy_from_slice(bytes);
                text.copy_from_slice(scenario.as_bytes());
            }
        }
    }
}
