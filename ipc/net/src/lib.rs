//! # peg-net
//!
//! The zenoh plumbing of `--transport zenoh` (agents on other hosts,
//! `docs/processes.md`, "zenoh transport"): sessions that reach exactly
//! the endpoints they are given (no multicast or gossip scouting, TCP
//! only), the key expressions of a game's seats, and an [`Inbox`] that
//! turns a subscriber's samples into a queue the single-threaded host and
//! agent loops read with bounded waits.
//!
//! It knows nothing of peg's messages (`peg_protocol::uds` is the schema
//! both stream transports share) and holds no game logic. zenoh runs its
//! own threads; nothing here blocks longer than the timeout it is given.

use std::sync::mpsc::{Receiver, Sender, channel};
use std::time::Duration;
use zenoh::Wait as _;
pub use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::qos::CongestionControl;

pub use zenoh::Session;
/// A sample's bytes: cloned without copying them (the terrain, sent to
/// every agent that joins).
pub use zenoh::bytes::ZBytes;
/// A process's presence at a key, for as long as it is held (and its
/// session lives): [`declare_alive`], watched with [`on_gone`].
pub use zenoh::liveliness::LivelinessToken;

/// Why a session or a port could not be had.
#[derive(Debug, thiserror::Error)]
pub enum NetError {
    #[error("`{0}`: expected a zenoh TCP endpoint, tcp/HOST:PORT (e.g. tcp/127.0.0.1:7447)")]
    BadEndpoint(String),
    #[error("listening on {endpoint}: {message}")]
    Listen { endpoint: String, message: String },
    #[error("connecting to {endpoint}: {message}")]
    Connect { endpoint: String, message: String },
    #[error("{what}: {message}")]
    Zenoh { what: String, message: String },
}

fn zenoh_err(what: &str) -> impl FnOnce(zenoh::Error) -> NetError + '_ {
    move |e| NetError::Zenoh {
        what: what.to_string(),
        message: e.to_string(),
    }
}

/// Checks that `endpoint` is `tcp/HOST:PORT` with a port number.
pub fn check_endpoint(endpoint: &str) -> Result<(), NetError> {
    let bad = || NetError::BadEndpoint(endpoint.to_string());
    let rest = endpoint.strip_prefix("tcp/").ok_or_else(bad)?;
    let (host, port) = rest.rsplit_once(':').ok_or_else(bad)?;
    if host.is_empty() || port.parse::<u16>().is_err() || rest.contains(['"', '\\', '#', '?']) {
        return Err(bad());
    }
    Ok(())
}

/// A zenoh endpoint on loopback whose port is free now (bound, read and
/// released: another process could take it before the session does, so
/// the listen reports it if so).
pub fn free_loopback_endpoint() -> Result<String, NetError> {
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map_err(|e| NetError::Listen {
            endpoint: "tcp/127.0.0.1:0".into(),
            message: e.to_string(),
        })?
        .port();
    Ok(format!("tcp/127.0.0.1:{port}"))
}

fn config(mode: &str) -> Result<zenoh::Config, NetError> {
    let mut c = zenoh::Config::default();
    let set = |c: &mut zenoh::Config, key: &str, value: &str| {
        c.insert_json5(key, value).map_err(|e| NetError::Zenoh {
            what: format!("config {key}"),
            message: e.to_string(),
        })
    };
    set(&mut c, "mode", &format!("\"{mode}\""))?;
    set(&mut c, "scouting/multicast/enabled", "false")?;
    set(&mut c, "scouting/gossip/enabled", "false")?;
    // Samples carry no timestamps: nothing here orders by them.
    set(
        &mut c,
        "timestamping/enabled",
        "{ router: false, peer: false, client: false }",
    )?;
    Ok(c)
}

/// The supervisor's session: a peer listening on `endpoint` (agents
/// connect to it).
pub fn listen(endpoint: &str) -> Result<Session, NetError> {
    check_endpoint(endpoint)?;
    let mut c = config("peer")?;
    c.insert_json5("listen/endpoints", &format!("[\"{endpoint}\"]"))
        .map_err(|e| NetError::Listen {
            endpoint: endpoint.to_string(),
            message: e.to_string(),
        })?;
    c.insert_json5("listen/exit_on_failure", "true")
        .and_then(|()| c.insert_json5("connect/endpoints", "[]"))
        .map_err(|e| NetError::Listen {
            endpoint: endpoint.to_string(),
            message: e.to_string(),
        })?;
    zenoh::open(c).wait().map_err(|e| NetError::Listen {
        endpoint: endpoint.to_string(),
        message: e.to_string(),
    })
}

/// An agent's session: a client of the supervisor's session at
/// `endpoint`, failing after `timeout` if nothing answers there.
pub fn connect(endpoint: &str, timeout: Duration) -> Result<Session, NetError> {
    check_endpoint(endpoint)?;
    let err = |message: String| NetError::Connect {
        endpoint: endpoint.to_string(),
        message,
    };
    let mut c = config("client")?;
    for (key, value) in [
        ("connect/endpoints", format!("[\"{endpoint}\"]")),
        ("connect/timeout_ms", timeout.as_millis().max(1).to_string()),
        ("connect/exit_on_failure", "true".into()),
        ("listen/endpoints", "[]".into()),
    ] {
        c.insert_json5(key, &value)
            .map_err(|e| err(e.to_string()))?;
    }
    zenoh::open(c).wait().map_err(|e| {
        let m = e.to_string();
        // zenoh's message ends with its source location; the user needs the first part.
        err(m
            .split(" at ")
            .next()
            .unwrap_or(&m)
            .trim_end_matches('.')
            .to_string())
    })
}

/// The key an agent asks for its seat on: `peg/<game>/<role>/join`.
pub fn join_key(game: &str, role: &str) -> String {
    format!("peg/{game}/{role}/join")
}

/// Every key of a seat (the supervisor's one subscription per seat):
/// `peg/<game>/<role>/**`.
pub fn seat_keys(game: &str, role: &str) -> String {
    format!("peg/{game}/{role}/**")
}

/// The key one agent process's messages travel on, one way:
/// `peg/<game>/<role>/<holder>/agent` (supervisor → agent) or
/// `.../supervisor` (agent → supervisor). `holder` is the agent session's
/// id, so that a second process for the seat neither hears the game nor
/// mixes its moves in.
pub fn seat_key(game: &str, role: &str, holder: &str, to_agent: bool) -> String {
    let to = if to_agent { "agent" } else { "supervisor" };
    format!("peg/{game}/{role}/{holder}/{to}")
}

/// The key of one agent process's presence on its seat (its liveliness
/// token): `peg/<game>/<role>/<holder>/alive`. The supervisor watches it
/// for a seat whose process it did not start (a remote seat): the token
/// goes when the process's session closes, or when the link to it is lost
/// for longer than zenoh's lease.
pub fn alive_key(game: &str, role: &str, holder: &str) -> String {
    format!("peg/{game}/{role}/{holder}/alive")
}

/// The key of the supervisor's presence: `peg/<game>/supervisor/alive`,
/// watched by its agents (a far agent has no parent process to watch).
pub fn supervisor_alive_key(game: &str) -> String {
    format!("peg/{game}/supervisor/alive")
}

/// Declares this session present at `key` until the token is dropped.
pub fn declare_alive(session: &Session, key: String) -> Result<LivelinessToken, NetError> {
    session
        .liveliness()
        .declare_token(key)
        .wait()
        .map_err(zenoh_err("declaring a liveliness token"))
}

/// Calls `gone` (on zenoh's thread) each time a token at `key` goes away:
/// its holder dropped it, its session closed, or its link was lost. Tokens
/// there already when this is called are included (history), so a
/// presence declared before the watch still reports its end. The watch
/// lasts as long as the returned subscriber.
pub fn on_gone(
    session: &Session,
    key: String,
    gone: impl Fn() + Send + Sync + 'static,
) -> Result<Subscriber<()>, NetError> {
    session
        .liveliness()
        .declare_subscriber(key)
        .history(true)
        .callback(move |s| {
            if s.kind() == zenoh::sample::SampleKind::Delete {
                gone();
            }
        })
        .wait()
        .map_err(zenoh_err("watching a liveliness token"))
}

/// A session's id, as a key chunk.
pub fn session_id(session: &Session) -> String {
    session.zid().to_string()
}

/// A blocking publisher (reliable, zenoh's default): a message is never
/// dropped to make room, and each goes out at once (express: no batching, as each turn
/// waits for it).
pub fn publisher(session: &Session, key: String) -> Result<Publisher<'static>, NetError> {
    session
        .declare_publisher(key)
        .congestion_control(CongestionControl::Block)
        .express(true)
        .wait()
        .map_err(zenoh_err("declaring a publisher"))
}

/// Sends `bytes` on `publisher`.
pub fn put(publisher: &Publisher<'_>, bytes: impl Into<ZBytes>) -> Result<(), NetError> {
    publisher.put(bytes).wait().map_err(zenoh_err("sending"))
}

/// A sample: the `tag` of its subscription (a seat's index), its key, its bytes.
pub type Sample = (usize, String, Vec<u8>);

/// The samples of one or more subscribers, each tagged with its `tag`, in
/// arrival order.
pub struct Inbox {
    tx: Sender<Sample>,
    rx: Receiver<Sample>,
}

impl Default for Inbox {
    fn default() -> Self {
        let (tx, rx) = channel();
        Inbox { tx, rx }
    }
}

impl Inbox {
    /// Subscribes to `key`; its samples arrive tagged `tag`. The
    /// subscription lasts as long as the returned subscriber.
    pub fn subscribe(
        &self,
        session: &Session,
        key: String,
        tag: usize,
    ) -> Result<Subscriber<()>, NetError> {
        let tx = self.tx.clone();
        session
            .declare_subscriber(key)
            .callback(move |s| {
                // The receiver gone means the game is over: nothing to keep.
                let _ = tx.send((
                    tag,
                    s.key_expr().to_string(),
                    s.payload().to_bytes().into_owned(),
                ));
            })
            .wait()
            .map_err(zenoh_err("declaring a subscriber"))
    }

    /// The next sample, without waiting.
    pub fn try_next(&self) -> Option<Sample> {
        self.rx.try_recv().ok()
    }

    /// The next sample, waiting up to `timeout`.
    pub fn next(&self, timeout: Duration) -> Option<Sample> {
        self.rx.recv_timeout(timeout).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_checked() {
        for ok in ["tcp/127.0.0.1:7447", "tcp/[::1]:80", "tcp/host.example:1"] {
            assert!(check_endpoint(ok).is_ok(), "{ok}");
        }
        for bad in [
            "",
            "127.0.0.1:7447",
            "udp/1.2.3.4:5",
            "tcp/:7447",
            "tcp/host",
            "tcp/h:99999",
            "tcp/h:1\"x",
        ] {
            assert!(check_endpoint(bad).is_err(), "{bad}");
        }
    }

    /// A real round trip on loopback: the agent's client session reaches
    /// the supervisor's peer, both ways, in order.
    #[test]
    fn a_client_and_its_listener_exchange_samples_in_order() {
        let endpoint = free_loopback_endpoint().unwrap();
        let sup = listen(&endpoint).unwrap();
        let agent = connect(&endpoint, Duration::from_secs(5)).unwrap();
        let (sup_in, agent_in) = (Inbox::default(), Inbox::default());
        let holder = session_id(&agent);
        let _s1 = sup_in.subscribe(&sup, seat_keys("g", "evader"), 3).unwrap();
        let _s2 = agent_in
            .subscribe(&agent, seat_key("g", "evader", &holder, true), 0)
            .unwrap();
        let up = publisher(&agent, seat_key("g", "evader", &holder, false)).unwrap();
        let down = publisher(&sup, seat_key("g", "evader", &holder, true)).unwrap();
        // The first samples may go before the other side's subscription is known.
        let heard = (0..100).any(|_| {
            put(&up, vec![1]).unwrap();
            sup_in.next(Duration::from_millis(50)).is_some()
        });
        assert!(heard);
        while sup_in.try_next().is_some() {}
        for i in 0..50u8 {
            put(&down, vec![i; 100]).unwrap();
        }
        for i in 0..50u8 {
            let key = seat_key("g", "evader", &holder, true);
            assert_eq!(
                agent_in.next(Duration::from_secs(5)),
                Some((0, key, vec![i; 100]))
            );
        }
    }

    /// A presence watched after it was declared still reports its end,
    /// when its session closes (a process that dies takes its session).
    #[test]
    fn a_watched_presence_reports_its_session_closing() {
        use std::sync::Arc;
        use std::sync::atomic::{AtomicU32, Ordering};
        let endpoint = free_loopback_endpoint().unwrap();
        let sup = listen(&endpoint).unwrap();
        let agent = connect(&endpoint, Duration::from_secs(5)).unwrap();
        let key = alive_key("g", "evader", &session_id(&agent));
        let _token = declare_alive(&agent, key.clone()).unwrap();
        // The token is known to the supervisor's side before the watch.
        std::thread::sleep(Duration::from_millis(200));
        let gone = Arc::new(AtomicU32::new(0));
        let seen = gone.clone();
        let _watch = on_gone(&sup, key, move || {
            seen.fetch_add(1, Ordering::SeqCst);
        })
        .unwrap();
        std::thread::sleep(Duration::from_millis(100));
        assert_eq!(gone.load(Ordering::SeqCst), 0, "gone while still there");
        agent.close().wait().unwrap();
        let until = std::time::Instant::now() + Duration::from_secs(10);
        while gone.load(Ordering::SeqCst) == 0 && std::time::Instant::now() < until {
            std::thread::sleep(Duration::from_millis(10));
        }
        assert_eq!(gone.load(Ordering::SeqCst), 1);
    }

    #[test]
    fn nothing_listening_is_a_clear_error_in_time() {
        let endpoint = free_loopback_endpoint().unwrap();
        let t = std::time::Instant::now();
        let e = connect(&endpoint, Duration::from_millis(300))
            .err()
            .unwrap();
        assert!(t.elapsed() < Duration::from_secs(5));
        let m = e.to_string();
        assert!(m.starts_with(&format!("connecting to {endpoint}")), "{m}");
    }
}
