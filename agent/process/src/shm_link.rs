//! `peg-agent` over iceoryx2 (the default; `docs/processes.md`,
//! "Services"): attaches to the world's terrain sample, viewed in place,
//! and opens its role's services: `obs/<role>` in, `move/<role>` out, the
//! value services (learning modes) and `restore/<role>` (a restart).

use super::{
    Args, Bytes, GameText, Link, Preload, Received, Served, attach_agent, serve, serve_built,
};
use anyhow::{Context, Result, bail};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::sample::Sample;
use peg_ipc::{Domain, IpcError, Waited, wait_for};
use peg_learner::values;
use peg_protocol::shm::{
    self, MoveMsg, ObsMsg, TerrainHeader, services, supervisor_event, world_event,
};
use std::time::{Duration, Instant};

fn iox(what: &str) -> impl FnOnce(&dyn std::fmt::Debug) -> IpcError + '_ {
    move |e| IpcError::iox(what, e)
}

type BytesIn = Subscriber<ipc::Service, [u8], ()>;
type BytesOut = Publisher<ipc::Service, [u8], ()>;
type TerrainSample = Sample<ipc::Service, [shm::TerrainWord], TerrainHeader>;

/// The agent's ports once attached.
struct ShmLink {
    obs: Subscriber<ipc::Service, ObsMsg, ()>,
    obs_ready: Listener<ipc::Service>,
    moves: Publisher<ipc::Service, MoveMsg, ()>,
    supervisor: Notifier<ipc::Service>,
    /// Learning modes: the start values in, the learned ones out.
    values: Option<(BytesIn, BytesOut)>,
    /// A restart: the state to continue from.
    restore: Option<BytesIn>,
    spin: Duration,
}

impl ShmLink {
    fn wake_supervisor(&self) -> Result<()> {
        self.supervisor
            .notify_with_custom_event_id(EventId::new(supervisor_event::AGENT))
            .map_err(|e| iox("supervisor notify")(&e))?;
        Ok(())
    }
}

impl Link for ShmLink {
    fn say(&mut self, m: &MoveMsg) -> Result<()> {
        self.moves.send_copy(*m).map_err(|e| iox("move send")(&e))?;
        self.wake_supervisor()
    }

    /// A MOVE of no known kind: the supervisor cannot read it as an answer.
    fn say_garbage(&mut self) -> Result<()> {
        self.say(&MoveMsg {
            protocol: shm::PROTOCOL,
            kind: 0xee,
            ..MoveMsg::default()
        })
    }

    fn send_learned(&mut self, bytes: &[u8]) -> Result<()> {
        let Some((_, learned)) = &self.values else {
            return Ok(());
        };
        learned
            .loan_slice_uninit(bytes.len())
            .map_err(|e| iox("learned loan")(&e))?
            .write_from_slice(bytes)
            .send()
            .map_err(|e| iox("learned send")(&e))?;
        self.wake_supervisor()
    }

    fn receive_bytes(&mut self, what: Bytes, deadline: Instant) -> Result<Received<Vec<u8>>> {
        let sub = match what {
            Bytes::Values => self.values.as_ref().map(|(v, _)| v),
            Bytes::Restore => self.restore.as_ref(),
        }
        .context("no such service in this game")?;
        let ready = || sub.has_samples().unwrap_or(false);
        match wait_for(&self.obs_ready, deadline, self.spin, ready, || false)? {
            Waited::Ready => {}
            Waited::Stopped => return Ok(Received::Stopped),
            Waited::TimedOut => return Ok(Received::TimedOut),
        }
        let sample = sub
            .receive()
            .map_err(|e| iox("values receive")(&e))?
            .context("the supervisor's bytes vanished")?;
        Ok(Received::Got(sample.payload().to_vec()))
    }

    fn next_obs(&mut self, deadline: Instant) -> Result<Received<ObsMsg>> {
        let mut pending = None;
        let ready = || {
            while let Ok(Some(s)) = self.obs.receive() {
                pending = Some(*s);
            }
            pending.is_some()
        };
        Ok(
            match wait_for(&self.obs_ready, deadline, self.spin, ready, || false)? {
                Waited::Ready => Received::Got(pending.expect("ready means a request")),
                Waited::Stopped => Received::Stopped,
                Waited::TimedOut => Received::TimedOut,
            },
        )
    }
}

pub fn run(args: &Args) -> Result<()> {
    let role = args.role.name();
    let preload = Preload::start();
    let domain = Domain::new(&args.game)?;
    let attach_deadline = Instant::now() + Duration::from_millis(args.attach_timeout_ms);

    // Attach: subscribe, then ask the world to deliver the history until
    // the sample is here. The attach time is the agent's own work: the
    // node and ports, then from the sample's arrival to the view ready;
    // not the wait for the world to build and publish its terrain.
    let attach_started = Instant::now();
    let node = domain.node(role)?;
    let ports = TerrainPorts::open(&node, &domain)?;
    let setup = attach_started.elapsed();
    let Some((mut sample, arrived)) = ports.wait(args, attach_deadline)? else {
        return Ok(());
    };
    let dir = domain.root();
    let mut game = GameText::first(args, dir, preload)?;
    let (view, agent, rates, attach) = attach_agent(
        sample.user_header(),
        shm::terrain_bytes(sample.payload()),
        args,
        setup,
        arrived,
        "",
        &mut game,
    )?;
    let mut link = ShmLink::open(&node, &domain, role, rates.is_some(), args)?;
    if args.spare {
        if !crate::spare::wait_for_takeover()? {
            return Ok(());
        }
        // Observations sent to the seat's process while this one waited
        // are not its to answer: the supervisor asks again after the state.
        while let Ok(Some(_)) = link.obs.receive() {}
    }
    let mut served = serve(
        &mut link,
        view,
        agent,
        rates,
        attach,
        args,
        super::first_start(args),
    )?;
    // Next games on this process: the scenario from the game folder (the
    // agent built from it while the world loads the terrain: the NEXT
    // comes first) and, when the terrain changed, the world's new sample.
    while let Served::Next(m) = served {
        let started = Instant::now();
        game.next(dir)?;
        // From game.toml, just read: no terrain copy is needed.
        let built = game.build("", args)?;
        if m.x != 0 {
            let last = sample.user_header().digest_str().to_string();
            drop(sample);
            let Some(s) = ports.next_sample(args, &last)? else {
                return Ok(());
            };
            sample = s;
        }
        let learns = link.values.is_some();
        let header = *sample.user_header();
        let (view, _) = shm::terrain_view(&header, shm::terrain_bytes(sample.payload()))?;
        served = serve_built(&mut link, &m, view, built, learns, started, args)?;
    }
    Ok(())
}

/// The ports the agent attaches with, kept until it exits. The fields are
/// dropped in the reverse of their opening order.
struct TerrainPorts {
    world: Notifier<ipc::Service>,
    terrain_ready: Listener<ipc::Service>,
    terrain: Subscriber<ipc::Service, [shm::TerrainWord], TerrainHeader>,
}

impl TerrainPorts {
    /// Attach, first phase: the terrain subscriber, its listener and the
    /// notifier to the world.
    fn open(node: &Node<ipc::Service>, domain: &Domain) -> Result<TerrainPorts> {
        Ok(TerrainPorts {
            terrain: services::terrain(node, domain)?
                .subscriber_builder()
                .create()
                .map_err(|e| iox("terrain subscriber")(&e))?,
            terrain_ready: services::listener(node, domain, shm::TERRAIN)?,
            world: services::notifier(node, domain, shm::WORLD_EVENTS)?,
        })
    }

    /// A next game's terrain: the newest sample the world publishes whose
    /// digest is not the last game's `last` (a sample of the last terrain
    /// can wait here from a world restarted during the last game, and the
    /// new one may not be published yet when the NEXT comes). `None` on a
    /// stop signal.
    fn next_sample(&self, args: &Args, last: &str) -> Result<Option<TerrainSample>> {
        let deadline = Instant::now() + Duration::from_millis(args.attach_timeout_ms);
        loop {
            let Some((mut sample, _)) = self.wait(args, deadline)? else {
                return Ok(None);
            };
            while let Some(s) = self
                .terrain
                .receive()
                .map_err(|e| iox("terrain receive")(&e))?
            {
                sample = s;
            }
            if sample.user_header().digest_str() != last {
                return Ok(Some(sample));
            }
            tracing::debug!(digest = last, "a sample of the last terrain, passed over");
        }
    }

    /// Attach, second phase: asks the world for the terrain until its
    /// sample is here; the sample and when it arrived, or `None` on a stop
    /// signal.
    fn wait(
        &self,
        args: &Args,
        attach_deadline: Instant,
    ) -> Result<Option<(TerrainSample, Instant)>> {
        let mut arrived = Instant::now();
        let mut sample = None;
        while sample.is_none() {
            self.world
                .notify_with_custom_event_id(EventId::new(world_event::ATTACH))
                .map_err(|e| iox("attach request")(&e))?;
            let got = wait_for(
                &self.terrain_ready,
                (Instant::now() + Duration::from_millis(100)).min(attach_deadline),
                Duration::ZERO,
                || {
                    let t = Instant::now();
                    let here = self.terrain.has_samples().unwrap_or(false);
                    if here {
                        arrived = t;
                    }
                    here
                },
                || false,
            )?;
            match got {
                Waited::Ready => {
                    sample = self
                        .terrain
                        .receive()
                        .map_err(|e| iox("terrain receive")(&e))?;
                }
                Waited::Stopped => return Ok(None),
                Waited::TimedOut if Instant::now() >= attach_deadline => bail!(
                    "no terrain from the world of game `{}` within {} ms",
                    args.game,
                    args.attach_timeout_ms
                ),
                Waited::TimedOut => {}
            }
        }
        let sample = sample.expect("loop ends with a sample");
        Ok(Some((sample, arrived)))
    }
}

impl ShmLink {
    /// Build, once the agent is: opens its role's services (the value
    /// services when `learns`, `restore/<role>` on a restart).
    fn open(
        node: &Node<ipc::Service>,
        domain: &Domain,
        role: &str,
        learns: bool,
        args: &Args,
    ) -> Result<ShmLink> {
        let values = match learns {
            true => Some((
                services::values(node, domain, &shm::values_service(role))?
                    .subscriber_builder()
                    .create()
                    .map_err(|e| iox("values subscriber")(&e))?,
                services::values(node, domain, &shm::learned_service(role))?
                    .publisher_builder()
                    .initial_max_slice_len(values::MAX_FILE_LEN)
                    .max_loaned_samples(1)
                    .create()
                    .map_err(|e| iox("learned publisher")(&e))?,
            )),
            false => None,
        };
        let restore = match args.resume {
            true => Some(
                services::values(node, domain, &shm::restore_service(role))?
                    .subscriber_builder()
                    .create()
                    .map_err(|e| iox("restore subscriber")(&e))?,
            ),
            false => None,
        };
        Ok(ShmLink {
            obs: services::obs(node, domain, role)?
                .subscriber_builder()
                .create()
                .map_err(|e| iox("observation subscriber")(&e))?,
            obs_ready: services::listener(node, domain, &shm::obs_service(role))?,
            moves: services::moves(node, domain, role)?
                .publisher_builder()
                .create()
                .map_err(|e| iox("move publisher")(&e))?,
            supervisor: services::notifier(node, domain, shm::SUPERVISOR_EVENTS)?,
            values,
            restore,
            spin: Duration::from_micros(args.spin_us),
        })
    }
}
