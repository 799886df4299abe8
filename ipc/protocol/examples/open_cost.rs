//! What an agent's attach costs in iceoryx2 calls: a node, then the ports
//! it opens (the terrain's three, then its seat's four), on services a
//! "supervisor" node of the same process created, timed R times (wall and
//! this thread's CPU). `cargo run --release -p peg-protocol --example
//! open_cost [R]`; docs/performance.md, "Start-up without a fork or a
//! scan per open".

use peg_ipc::Domain;
use peg_protocol::shm::{self, services};
use std::time::Instant;

fn cpu_us() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: clock_gettime writes the timespec it is given.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 * 1e6 + t.tv_nsec as f64 / 1e3
}

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .and_then(|a| a.parse().ok())
        .unwrap_or(20);
    let game = format!("open-cost-{}", std::process::id());
    let domain = Domain::new(&game).unwrap();
    let lock = domain.claim().unwrap();
    let sup = domain.node("supervisor").unwrap();
    let world = domain.node("world").unwrap();
    // What the supervisor and the world hold before an agent starts.
    let _keep = (
        services::terrain(&world, &domain)
            .unwrap()
            .publisher_builder()
            .create()
            .unwrap(),
        services::notifier(&world, &domain, shm::TERRAIN).unwrap(),
        services::listener(&world, &domain, shm::WORLD_EVENTS).unwrap(),
        services::obs(&sup, &domain, "evader")
            .unwrap()
            .publisher_builder()
            .create()
            .unwrap(),
        services::notifier(&sup, &domain, &shm::obs_service("evader")).unwrap(),
        services::moves(&sup, &domain, "evader")
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap(),
        services::listener(&sup, &domain, shm::SUPERVISOR_EVENTS).unwrap(),
    );
    let names = [
        "node",
        "terrain sub",
        "terrain listener",
        "world notifier",
        "obs sub",
        "obs listener",
        "move pub",
        "supervisor notifier",
    ];
    let mut wall = vec![Vec::new(); names.len()];
    let mut cpu = vec![Vec::new(); names.len()];
    for _ in 0..rounds {
        let (mut w, mut c) = (Instant::now(), cpu_us());
        let mut lap = |k: usize| {
            wall[k].push(w.elapsed().as_secs_f64() * 1e6);
            let now = cpu_us();
            cpu[k].push(now - c);
            (w, c) = (Instant::now(), now);
        };
        let node = domain.node("evader").unwrap();
        lap(0);
        let a = services::terrain(&node, &domain)
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        lap(1);
        let b = services::listener(&node, &domain, shm::TERRAIN).unwrap();
        lap(2);
        let c2 = services::notifier(&node, &domain, shm::WORLD_EVENTS).unwrap();
        lap(3);
        let d = services::obs(&node, &domain, "evader")
            .unwrap()
            .subscriber_builder()
            .create()
            .unwrap();
        lap(4);
        let e = services::listener(&node, &domain, &shm::obs_service("evader")).unwrap();
        lap(5);
        let f = services::moves(&node, &domain, "evader")
            .unwrap()
            .publisher_builder()
            .create()
            .unwrap();
        lap(6);
        let g = services::notifier(&node, &domain, shm::SUPERVISOR_EVENTS).unwrap();
        lap(7);
        drop((a, b, c2, d, e, f, g, node));
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    println!(
        "{:<22} {:>10} {:>10}",
        "step (median of rounds)", "wall µs", "cpu µs"
    );
    let (mut tw, mut tc) = (0.0, 0.0);
    for (k, n) in names.iter().enumerate() {
        let (mw, mc) = (median(&mut wall[k]), median(&mut cpu[k]));
        (tw, tc) = (tw + mw, tc + mc);
        println!("{n:<22} {mw:>10.0} {mc:>10.0}");
    }
    println!("{:<22} {tw:>10.0} {tc:>10.0}", "sum");
    drop(_keep);
    drop((sup, world));
    drop(lock);
}
