//! `peg bench --terrain-size N,...`: how a game's cost follows its
//! terrain. For each side N, one short game (50 ticks) of the default
//! scenario on an N x N terrain per transport, on new processes: the
//! start-up, the slower agent's attach, each agent's decision p50, the
//! memory of every process (resident and proportional set size, from
//! `/proc/PID/smaps_rollup`, read while the game's processes still run)
//! and the shared memory the game's iceoryx2 domain holds (its files'
//! lengths and the pages they occupy). The terrain is built first and its
//! time reported too.

use super::{BenchError, BenchOptions, attach_terrain};
use peg_game::game::GameOptions;
use peg_hosts::Transport;
use peg_hosts::processes::{Launch, Processes};
use peg_world::scenario::AgentRole;
use serde::Serialize;
use std::collections::BTreeMap;
use std::time::Instant;

/// The figures of one terrain side over one transport.
#[derive(Debug, Clone, Default, Serialize)]
pub struct SizeBench {
    /// Building the terrain in the supervisor (generation and checks).
    pub terrain_ms: f64,
    /// From starting the host to every agent attached, and by phase (as
    /// `startup_phases_ms`).
    pub startup_ms: f64,
    pub startup_phases_ms: BTreeMap<String, f64>,
    /// The slower agent's own attach (as `attach_ms`).
    pub attach_ms: f64,
    /// Each agent's decision p50 over the game, by role.
    pub decision_p50_us: BTreeMap<String, f64>,
    /// Each process's memory (`supervisor`, `world`, the agents' roles).
    pub memory_mb: BTreeMap<String, ProcessMemory>,
    /// The shared memory the game's domain holds (iceoryx2; absent over
    /// UDS, which has none).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub shm_mb: Option<ShmMb>,
}

/// A process's memory, in MB (10^6 bytes): its resident set (`rss`:
/// shared pages, such as the terrain sample an agent maps, count whole),
/// its proportional set size (`pss`: shared pages divided among the
/// processes that map them) and its private pages (`private`: what it
/// holds alone; an agent's must not grow with the terrain).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ProcessMemory {
    pub rss: f64,
    pub pss: f64,
    pub private: f64,
}

/// A domain's shared memory, in MB: its files' lengths (mapped) and the
/// pages they occupy (resident).
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct ShmMb {
    pub files: u64,
    pub mapped: f64,
    pub resident: f64,
}

/// Sides above this need more memory than a bench should take without
/// being asked twice: 4 copies of 6 bytes a cell (the supervisor's build,
/// the world's file and sample, the agents' view of it).
const BYTES_PER_CELL: u64 = 4 * 6;

/// The smallest side: the default scenario's start and destination cells
/// lie within 300 x 300.
pub const MIN_SIDE: u32 = 300;

/// Checks `--terrain-size` before anything starts: each side between
/// [`MIN_SIDE`] and the largest terrain, and all of them within the memory
/// available.
pub fn check_sides(sides: &[u32]) -> Result<(), String> {
    let max = peg_world::terrain::MAX_SIDE;
    for &s in sides {
        if !(MIN_SIDE..=max).contains(&s) {
            return Err(format!(
                "{s}: a terrain side must be {MIN_SIDE} to {max} cells (the default \
                 scenario's start and destination need {MIN_SIDE})"
            ));
        }
    }
    if let Some(&largest) = sides.iter().max() {
        let need = u64::from(largest).pow(2) * BYTES_PER_CELL;
        if let Some(avail) = available_memory() {
            if need > avail {
                return Err(format!(
                    "{largest}: a {largest} x {largest} game needs about {:.1} GB, and {:.1} GB of memory is available",
                    need as f64 / 1e9,
                    avail as f64 / 1e9
                ));
            }
        }
    }
    Ok(())
}

/// `MemAvailable` of `/proc/meminfo`, in bytes.
fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Resident and proportional set size of process `pid`, if it runs.
fn memory_of(pid: u32) -> Option<ProcessMemory> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/smaps_rollup")).ok()?;
    let kb = |key: &str| -> Option<f64> {
        let line = text.lines().find(|l| l.starts_with(key))?;
        line.split_whitespace().nth(1)?.parse::<f64>().ok()
    };
    let mb = |kb: f64| kb * 1024.0 / 1e6;
    Some(ProcessMemory {
        rss: mb(kb("Rss:")?),
        pss: mb(kb("Pss:")?),
        private: mb(kb("Private_Clean:")? + kb("Private_Dirty:")?),
    })
}

/// The bench's third phase: each side of `opts.terrain_sides` over each
/// transport, by side and transport name.
pub(super) fn sizes(
    scenario: &peg_world::Scenario,
    label: &str,
    opts: &BenchOptions,
    progress: super::Progress<'_>,
) -> Result<BTreeMap<String, BTreeMap<String, SizeBench>>, BenchError> {
    let mut out = BTreeMap::new();
    for &side in &opts.terrain_sides {
        let t0 = Instant::now();
        let (s, terrain) = attach_terrain(scenario, side, label)?;
        let terrain_ms = t0.elapsed().as_secs_f64() * 1e3;
        let roles: Vec<AgentRole> = s
            .game_agents()
            .map(|a| a.iter().map(|g| g.role).collect())
            .unwrap_or_default();
        let mut by_transport = BTreeMap::new();
        for &t in &opts.transports {
            progress(&format!("{side} x {side} over {}", t.name()));
            let launch = Launch {
                game: format!("{}-size-{side}-{}", opts.launch.game, t.name()),
                ..opts.launch.clone()
            };
            let mut set = Processes::new(t, launch);
            let game = GameOptions {
                deadline: Some(opts.launch.deadline),
                ..GameOptions::default()
            };
            let (_, stats) = set.play(&s, &terrain, label, &game)?;
            let mut b = SizeBench {
                terrain_ms,
                startup_ms: stats.started.as_secs_f64() * 1e3,
                startup_phases_ms: stats
                    .phases
                    .named()
                    .iter()
                    .map(|(n, d)| (n.to_string(), d.as_secs_f64() * 1e3))
                    .collect(),
                attach_ms: stats
                    .attach
                    .iter()
                    .map(|(_, d)| d.as_secs_f64() * 1e3)
                    .fold(0.0, f64::max),
                ..SizeBench::default()
            };
            for &r in &roles {
                let p50 = set.timing(r).map(|t| t.summary().p50).unwrap_or(0.0);
                b.decision_p50_us.insert(r.name().to_string(), p50);
            }
            if let Some((game_id, procs)) = set.running() {
                for p in procs {
                    if let Some(m) = memory_of(p.pid) {
                        b.memory_mb.insert(p.role.clone(), m);
                    }
                }
                if t == Transport::Iceoryx2
                    && let Ok(d) = peg_ipc::Domain::new(&game_id)
                {
                    let shm = d.shm_bytes();
                    b.shm_mb = Some(ShmMb {
                        files: shm.files,
                        mapped: shm.mapped as f64 / 1e6,
                        resident: shm.resident as f64 / 1e6,
                    });
                }
            }
            set.shutdown();
            by_transport.insert(t.name().to_string(), b);
        }
        out.insert(side.to_string(), by_transport);
    }
    Ok(out)
}
