//! `peg-agent`: one agent of a multi-process game (`docs/processes.md`).
//! Started by `peg run`, which appends `--game ID --role ROLE`.
//!
//! It attaches to the world's terrain sample (read in place, read-only:
//! the decision's window points into shared memory), builds the same agent
//! the in-process host builds from the scenario the world published, says
//! hello, and then answers each observation of its own `obs/<role>`
//! service with a move on `move/<role>`, timing its own decision.
//!
//! The services it opens: `terrain` (subscriber), `obs/<role>`
//! (subscriber), `move/<role>` (publisher) and the wake-up events. None of
//! them carries the opponent's position beyond the intel the referee puts
//! in this agent's observation.

use anyhow::{Context, Result, bail};
use clap::Parser;
use iceoryx2::prelude::*;
use peg_agent::{Agent, AgentConfig, Network, Window, wire};
use peg_ipc::{Domain, IpcError, Waited, wait_for};
use peg_learner::values;
use peg_world::scenario::{AgentRole, Origin};
use peg_world::shm::{self, MoveMsg, move_kind, obs_kind, services, supervisor_event, world_event};
use peg_world::{Cell, Scenario};
use std::path::Path;
use std::process::ExitCode;
use std::time::{Duration, Instant};

#[derive(Debug, Parser)]
#[command(name = "peg-agent", version, about = "One agent process of a peg game")]
struct Args {
    /// The game to join (names the shared-memory domain).
    #[arg(long, value_name = "ID")]
    game: String,
    /// rover, evader or pursuer.
    #[arg(long, value_name = "ROLE", value_parser = parse_role)]
    role: AgentRole,
    /// Give up attaching to the terrain after this long.
    #[arg(long, value_name = "MS", default_value_t = 10_000)]
    attach_timeout_ms: u64,
    /// Exit when no observation came for this long.
    #[arg(long, value_name = "S", default_value_t = 3600)]
    idle_timeout_s: u64,
    /// Spin this long (yielding) before blocking on the next observation.
    #[arg(long, value_name = "US", default_value_t = 200)]
    spin_us: u64,
    /// Test hook: sleep this long before answering each observation.
    #[arg(long, value_name = "MS", hide = true)]
    delay_ms: Option<u64>,
    /// Test hook: announce this protocol version instead of ours.
    #[arg(long, value_name = "N", hide = true)]
    protocol: Option<u32>,
    /// A restart (appended by the supervisor): continue from the state
    /// the supervisor sends on `restore/<role>` after the hello.
    #[arg(long)]
    resume: bool,
    /// Test hook: exit with status 3 after its first decision on tick N or
    /// later, before answering (a first process only, unless --crash-on-resume).
    #[arg(long, value_name = "N", hide = true)]
    crash_at_tick: Option<u32>,
    /// Test hook: --crash-at-tick applies to restarted processes too.
    #[arg(long, hide = true)]
    crash_on_resume: bool,
}

fn parse_role(s: &str) -> Result<AgentRole, String> {
    match s {
        "rover" => Ok(AgentRole::Rover),
        "evader" => Ok(AgentRole::Evader),
        "pursuer" => Ok(AgentRole::Pursuer),
        _ => Err(format!("`{s}`: expected rover, evader or pursuer")),
    }
}

fn main() -> ExitCode {
    tracing_subscriber::fmt()
        .with_env_filter(tracing_subscriber::EnvFilter::from_default_env())
        .with_writer(std::io::stderr)
        .init();
    let args = Args::parse();
    match run(&args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("peg-agent ({}): error: {e:#}", args.role.name());
            ExitCode::from(2)
        }
    }
}

fn iox(what: &str) -> impl FnOnce(&dyn std::fmt::Debug) -> IpcError + '_ {
    move |e| IpcError::iox(what, e)
}

fn run(args: &Args) -> Result<()> {
    peg_ipc::install_stop_signals();
    let role = args.role.name();
    let domain = Domain::new(&args.game)?;
    let node = domain.node(role)?;
    let attach_deadline = Instant::now() + Duration::from_millis(args.attach_timeout_ms);

    // Attach: subscribe, then ask the world to deliver the history until
    // the sample is here.
    let attach_started = Instant::now();
    let terrain = services::terrain(&node, &domain)?
        .subscriber_builder()
        .create()
        .map_err(|e| iox("terrain subscriber")(&e))?;
    let terrain_ready = services::event(&node, &domain, shm::TERRAIN)?
        .listener_builder()
        .create()
        .map_err(|e| iox("terrain listener")(&e))?;
    let world = services::event(&node, &domain, shm::WORLD_EVENTS)?
        .notifier_builder()
        .create()
        .map_err(|e| iox("world notifier")(&e))?;
    let mut sample = None;
    while sample.is_none() {
        world
            .notify_with_custom_event_id(EventId::new(world_event::ATTACH))
            .map_err(|e| iox("attach request")(&e))?;
        let got = wait_for(
            &terrain_ready,
            (Instant::now() + Duration::from_millis(100)).min(attach_deadline),
            Duration::ZERO,
            || terrain.has_samples().unwrap_or(false),
            || false,
        )?;
        match got {
            Waited::Ready => {
                sample = terrain.receive().map_err(|e| iox("terrain receive")(&e))?;
            }
            Waited::Stopped => return Ok(()),
            Waited::TimedOut if Instant::now() >= attach_deadline => bail!(
                "no terrain from the world of game `{}` within {} ms",
                args.game,
                args.attach_timeout_ms
            ),
            Waited::TimedOut => {}
        }
    }
    let sample = sample.expect("loop ends with a sample");
    let (view, scenario_text) = shm::terrain_view(sample.user_header(), sample.payload())?;
    let attach = attach_started.elapsed();
    let scenario = Scenario::parse(
        scenario_text,
        &Origin {
            label: format!("scenario of game `{}`", args.game),
            dir: "/".into(),
        },
    )?;
    let cfg = AgentConfig::from_scenario(&scenario, args.role).with_context(|| {
        format!(
            "the {role} does not play in mode `{}`",
            scenario.mode.name()
        )
    })?;
    let net = Network::load(&scenario.fis)?;
    let rates = cfg.learning;
    let mut agent = Agent::new(cfg, net);
    tracing::info!(
        role,
        width = view.width(),
        height = view.height(),
        attach_us = attach.as_micros() as u64,
        "attached to the terrain"
    );

    let obs = services::obs(&node, &domain, role)?
        .subscriber_builder()
        .create()
        .map_err(|e| iox("observation subscriber")(&e))?;
    let obs_ready = services::event(&node, &domain, &shm::obs_service(role))?
        .listener_builder()
        .create()
        .map_err(|e| iox("observation listener")(&e))?;
    let moves = services::moves(&node, &domain, role)?
        .publisher_builder()
        .create()
        .map_err(|e| iox("move publisher")(&e))?;
    let supervisor = services::event(&node, &domain, shm::SUPERVISOR_EVENTS)?
        .notifier_builder()
        .create()
        .map_err(|e| iox("supervisor notifier")(&e))?;
    // Learning modes: the start values come from the supervisor after the
    // hello, the learned ones go back to it when the game is over.
    let learn_ports = match rates {
        Some(_) => Some((
            services::values(&node, &domain, &shm::values_service(role))?
                .subscriber_builder()
                .create()
                .map_err(|e| iox("values subscriber")(&e))?,
            services::values(&node, &domain, &shm::learned_service(role))?
                .publisher_builder()
                .initial_max_slice_len(values::MAX_FILE_LEN)
                .max_loaned_samples(1)
                .create()
                .map_err(|e| iox("learned publisher")(&e))?,
        )),
        None => None,
    };
    // A restart: the state to continue from comes after the hello.
    let restore = if args.resume {
        Some(
            services::values(&node, &domain, &shm::restore_service(role))?
                .subscriber_builder()
                .create()
                .map_err(|e| iox("restore subscriber")(&e))?,
        )
    } else {
        None
    };
    let hello = MoveMsg {
        protocol: args.protocol.unwrap_or(shm::PROTOCOL),
        kind: move_kind::HELLO,
        pid: std::process::id(),
        // In a hello: the time from subscribing to the terrain in hand.
        decision_ns: attach.as_nanos() as u64,
        version: shm::version_bytes(env!("CARGO_PKG_VERSION")),
        ..MoveMsg::default()
    };
    let say = |m: MoveMsg| -> Result<()> {
        moves.send_copy(m).map_err(|e| iox("move send")(&e))?;
        supervisor
            .notify_with_custom_event_id(EventId::new(supervisor_event::AGENT))
            .map_err(|e| iox("supervisor notify")(&e))?;
        Ok(())
    };
    say(hello)?;

    let spin = Duration::from_micros(args.spin_us);
    // The scenario identity the start values were saved under, echoed in
    // the learned values.
    let mut identity = String::new();
    if let Some(restore) = &restore {
        let deadline = Instant::now() + Duration::from_millis(args.attach_timeout_ms);
        match wait_for(
            &obs_ready,
            deadline,
            spin,
            || restore.has_samples().unwrap_or(false),
            || false,
        )? {
            Waited::Ready => {}
            Waited::Stopped => return Ok(()),
            Waited::TimedOut => bail!(
                "no state to resume from within {} ms",
                args.attach_timeout_ms
            ),
        }
        let sample = restore
            .receive()
            .map_err(|e| iox("restore receive")(&e))?
            .context("the state to resume from vanished")?;
        let (state, id) = peg_agent::AgentState::decode(sample.payload(), role, rates)?;
        identity = id;
        agent.restore(state);
        tracing::info!(role, "resumed from the supervisor's state");
    } else if let (Some(rates), Some((start, _))) = (rates, &learn_ports) {
        let deadline = Instant::now() + Duration::from_millis(args.attach_timeout_ms);
        match wait_for(
            &obs_ready,
            deadline,
            spin,
            || start.has_samples().unwrap_or(false),
            || false,
        )? {
            Waited::Ready => {}
            Waited::Stopped => return Ok(()),
            Waited::TimedOut => bail!(
                "no start values from the supervisor within {} ms",
                args.attach_timeout_ms
            ),
        }
        let sample = start
            .receive()
            .map_err(|e| iox("values receive")(&e))?
            .context("start values vanished")?;
        let label = shm::values_service(role);
        let file = values::decode(sample.payload(), Path::new(&label))?;
        identity = file.identity.clone();
        let learner = values::check(file, Path::new(&label), &identity, role, rates)?;
        agent.set_learner(learner);
        tracing::debug!(role, "start values in hand");
    }
    let idle = Duration::from_secs(args.idle_timeout_s);
    let mut pending = None;
    loop {
        match wait_for(
            &obs_ready,
            Instant::now() + idle,
            spin,
            || {
                // Keep only the newest request: an older one was answered
                // too late already.
                while let Ok(Some(s)) = obs.receive() {
                    pending = Some(*s);
                }
                pending.is_some()
            },
            || false,
        )? {
            Waited::Ready => {}
            Waited::Stopped => return Ok(()),
            Waited::TimedOut => bail!("no observation for {} s", args.idle_timeout_s),
        }
        let m = pending.take().expect("ready means a request");
        shm::check_protocol(m.protocol)?;
        if m.kind == obs_kind::STOP {
            tracing::debug!(role, "stop");
            return Ok(());
        }
        if m.kind == obs_kind::FINISH {
            // The game is over: the last update, then the values go back.
            let pos = Cell::new(m.x, m.y);
            agent.finish(pos, &Window::new(view, pos));
            if let (Some((_, learned)), Some(l)) = (&learn_ports, agent.learner()) {
                let bytes = values::encode(l, &identity, role)?;
                learned
                    .loan_slice_uninit(bytes.len())
                    .map_err(|e| iox("learned loan")(&e))?
                    .write_from_slice(&bytes)
                    .send()
                    .map_err(|e| iox("learned send")(&e))?;
                supervisor
                    .notify_with_custom_event_id(EventId::new(supervisor_event::AGENT))
                    .map_err(|e| iox("supervisor notify")(&e))?;
                tracing::debug!(role, tick = m.tick, "learned values sent");
            }
            continue;
        }
        let o = wire::observation(&m)?;
        let window = Window::new(view, o.position);
        let started = Instant::now();
        let d = agent.decide(&o, &window);
        let took = started.elapsed();
        if args.crash_at_tick.is_some_and(|t| m.tick >= t) && (!args.resume || args.crash_on_resume)
        {
            tracing::warn!(role, tick = m.tick, "test hook: crashing");
            std::process::exit(3);
        }
        if let Some(ms) = args.delay_ms {
            std::thread::sleep(Duration::from_millis(ms));
        }
        say(wire::move_msg(
            m.seq,
            m.tick,
            o.position,
            d.step,
            d.kind,
            d.violations,
            d.delay_high,
            took.as_nanos() as u64,
            agent.delta(),
        ))?;
    }
}
