//! zenoh's own round trip on loopback, without peg's messages or host:
//! a listening peer (the supervisor's kind of session) and a client (an
//! agent's) in one process, 64-byte samples bounced back, read through
//! [`peg_net::Inbox`] as peg's loops read them. It tells how much of the
//! per-turn overhead over zenoh (`peg bench --transport zenoh`) is zenoh's.
//!
//! `cargo run --release -p peg-net --example pingpong [block|spin] [N]`:
//! `spin` polls the inbox instead of blocking on it; N round trips (2000).

use peg_net::{Inbox, connect, free_loopback_endpoint, listen, publisher, put};
use std::time::{Duration, Instant};

/// The next sample of `inbox`: polled (`spin`) or waited for.
fn next(inbox: &Inbox, spin: bool) -> Option<Vec<u8>> {
    if !spin {
        return inbox.next(Duration::from_secs(3)).map(|s| s.2);
    }
    let until = Instant::now() + Duration::from_secs(3);
    while Instant::now() < until {
        if let Some(s) = inbox.try_next() {
            return Some(s.2);
        }
        std::thread::yield_now();
    }
    None
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let spin = args.next().is_some_and(|a| a == "spin");
    let n: usize = args.next().map_or(Ok(2000), |a| a.parse())?;
    let endpoint = free_loopback_endpoint()?;
    let sup = listen(&endpoint)?;
    let far = endpoint.clone();
    let echo = std::thread::spawn(move || -> Result<(), peg_net::NetError> {
        let agent = connect(&far, Duration::from_secs(5))?;
        let inbox = Inbox::default();
        let _down = inbox.subscribe(&agent, "pingpong/down".into(), 0)?;
        let up = publisher(&agent, "pingpong/up".into())?;
        while let Some(b) = next(&inbox, spin) {
            if b.is_empty() {
                break;
            }
            put(&up, b)?;
        }
        Ok(())
    });
    let inbox = Inbox::default();
    let _up = inbox.subscribe(&sup, "pingpong/up".into(), 0)?;
    let down = publisher(&sup, "pingpong/down".into())?;
    // The first samples may go before the other side's subscription is known.
    while {
        put(&down, vec![1u8; 64])?;
        inbox.next(Duration::from_millis(50)).is_none()
    } {}
    std::thread::sleep(Duration::from_millis(100));
    while inbox.try_next().is_some() {}
    let mut rtt_us: Vec<u64> = Vec::with_capacity(n);
    for _ in 0..n {
        let t = Instant::now();
        put(&down, vec![2u8; 64])?;
        next(&inbox, spin).ok_or("no echo within 3 s")?;
        rtt_us.push(t.elapsed().as_micros() as u64);
    }
    put(&down, Vec::<u8>::new())?;
    rtt_us.sort_unstable();
    let at = |q: f64| rtt_us[((n as f64 * q) as usize).min(n - 1)];
    println!(
        "{} round trips, {}: p50 {} us, p90 {} us, p99 {} us",
        n,
        if spin { "spinning" } else { "blocking" },
        at(0.5),
        at(0.9),
        at(0.99)
    );
    echo.join().map_err(|_| "the echo thread panicked")??;
    Ok(())
}
