//! The stream transports' schema, Unix sockets and zenoh (`docs/processes.md`,
//! "UDS transport", "zenoh transport"): the same turn protocol as the shared-memory one, as serde
//! messages encoded with bincode, one message per length-prefixed frame
//! (the framing is `peg_ipc::uds`).
//!
//! The messages reuse the shared-memory payloads: an observation is an
//! [`ObsMsg`], an answer or a hello a [`MoveMsg`], value files and the
//! terrain travel as their bytes. The terrain is one [`TerrainHello`]
//! frame followed by one raw frame of exactly [`TerrainHeader::len`] bytes
//! laid out as in shared memory (`shm::write_terrain`), which the agent
//! reads into an aligned [`TerrainBuf`] and views with `shm::terrain_view`:
//! one terrain byte format for both transports.

use crate::shm::{MoveMsg, ObsMsg, SchemaError, TerrainHeader};
use bincode::Options;
use peg_world::terrain::MAX_SIDE;
use serde::{Deserialize, Serialize};

/// Longest frame of a message (the raw terrain frame excepted): a value
/// file is at most `peg_learner::values::MAX_FILE_LEN` (about 27 KB).
pub const MAX_FRAME: usize = 1 << 20;

/// Longest resolved scenario text in a terrain.
pub const MAX_SCENARIO: usize = 1 << 20;

/// Longest agent state a restarted agent takes (`ToAgent::Restore`).
pub const MAX_STATE: u64 = 1 << 30;

/// Supervisor → agent.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ToAgent {
    /// The first frame: the terrain's header. The raw terrain frame follows.
    Terrain(TerrainHello),
    /// An observation (DECIDE), the game's end (FINISH) or STOP: `ObsMsg::kind`.
    Obs(ObsMsg),
    /// Learning modes, once right after the agent's hello: its start
    /// values as the bytes of a value file.
    Values(Vec<u8>),
    /// A restarted agent (`--resume`), once right after its hello: the
    /// length of the state to continue from (`peg_agent::AgentState::encode`),
    /// whose bytes follow as one raw frame (a state can pass [`MAX_FRAME`]).
    Restore(u64),
}

/// Agent → supervisor.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum ToSupervisor {
    /// HELLO (once, after the terrain is in hand) or MOVE: `MoveMsg::kind`.
    Move(MoveMsg),
    /// Learning modes, in answer to FINISH: the learner as a value file.
    Learned(Vec<u8>),
    /// zenoh only, before anything else (repeated until the terrain
    /// comes): the agent asks for its seat. Over a socket the connection
    /// itself says it. Last of the variants, so that the others keep
    /// their bincode tags.
    Join(Join),
}

/// An agent's request for a seat over zenoh: the supervisor refuses one of
/// another protocol version or game, and one for a seat already taken.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Join {
    pub protocol: u32,
    pub game: String,
    pub role: String,
    /// This process's id, in the supervisor's log of who took the seat.
    pub pid: u32,
    /// The key chunk of this process's own keys (its zenoh session id):
    /// the seat is then spoken on `peg/<game>/<role>/<holder>/...` only.
    pub holder: String,
    /// Digests of terrains this host has cached (`peg-agent
    /// --terrain-cache`), the newest first, at most [`MAX_CACHED`]: when
    /// the game's is one of them the supervisor sends only the scenario
    /// (the end of the terrain bytes) after the terrain header, and the
    /// agent tells the two by the raw sample's length (`len()` or
    /// `scenario_len`). So does a NEXT that keeps the terrain.
    pub have: Vec<String>,
}

/// Most digests a join lists.
pub const MAX_CACHED: usize = 16;

/// [`TerrainHeader`] as a serde message.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TerrainHello {
    pub protocol: u32,
    pub width: u32,
    pub height: u32,
    pub scenario_len: u32,
    /// `Terrain::view().digest()`, lower-case hex.
    pub digest: String,
}

impl TerrainHello {
    pub fn new(h: &TerrainHeader) -> TerrainHello {
        TerrainHello {
            protocol: h.protocol,
            width: h.width,
            height: h.height,
            scenario_len: h.scenario_len,
            digest: h.digest_str().to_string(),
        }
    }

    /// The header, checked: protocol, sizes within bounds, a 64-digit digest.
    pub fn header(&self) -> Result<TerrainHeader, SchemaError> {
        crate::shm::check_protocol(self.protocol)?;
        let side = |field: &'static str, v: u32| {
            if (1..=MAX_SIDE).contains(&v) {
                Ok(())
            } else {
                Err(SchemaError::Field {
                    field,
                    value: i64::from(v),
                })
            }
        };
        side("width", self.width)?;
        side("height", self.height)?;
        if self.scenario_len as usize > MAX_SCENARIO {
            return Err(SchemaError::Field {
                field: "scenario_len",
                value: i64::from(self.scenario_len),
            });
        }
        if self.digest.len() != 64 {
            return Err(SchemaError::Terrain(format!(
                "digest of {} characters, expected 64",
                self.digest.len()
            )));
        }
        let mut digest = [0u8; 64];
        digest.copy_from_slice(self.digest.as_bytes());
        Ok(TerrainHeader {
            protocol: self.protocol,
            width: self.width,
            height: self.height,
            scenario_len: self.scenario_len,
            digest,
        })
    }
}

fn options() -> impl Options {
    bincode::DefaultOptions::new().with_limit(MAX_FRAME as u64)
}

/// Appends the bincode body of `msg` to `out`.
pub fn encode_into<T: Serialize>(msg: &T, out: &mut Vec<u8>) {
    // Writing into a Vec cannot fail, and every message is below the limit
    // (value files are bounded by their writer).
    if let Err(e) = options().serialize_into(&mut *out, msg) {
        debug_assert!(false, "encoding a message failed: {e}");
    }
}

/// Decodes a frame's body; any malformed or trailing input is an error.
pub fn decode<T: for<'de> Deserialize<'de>>(body: &[u8]) -> Result<T, SchemaError> {
    options()
        .reject_trailing_bytes()
        .deserialize(body)
        .map_err(|e| SchemaError::Malformed(e.to_string()))
}

/// Terrain bytes in 8-byte aligned storage, as `shm::terrain_view` needs
/// them (the heights are `f32`s read in place).
#[derive(Debug)]
pub struct TerrainBuf {
    words: Vec<u64>,
    len: usize,
}

impl TerrainBuf {
    /// `len` zero bytes (the pages come from the allocator's zeroed memory,
    /// so nothing is written until the terrain is read in).
    pub fn zeroed(len: usize) -> TerrainBuf {
        TerrainBuf {
            words: vec![0u64; len.div_ceil(8)],
            len,
        }
    }

    pub fn bytes(&self) -> &[u8] {
        // SAFETY: `words` holds at least `len` initialised bytes; u8 has no
        // alignment or validity requirements.
        unsafe { std::slice::from_raw_parts(self.words.as_ptr().cast::<u8>(), self.len) }
    }

    pub fn bytes_mut(&mut self) -> &mut [u8] {
        // SAFETY: as in `bytes`, and the borrow is unique.
        unsafe { std::slice::from_raw_parts_mut(self.words.as_mut_ptr().cast::<u8>(), self.len) }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::shm::{self, PROTOCOL, move_kind, obs_kind};
    use peg_world::Terrain;

    #[test]
    fn messages_round_trip() {
        let o = ToAgent::Obs(ObsMsg {
            seq: 9,
            protocol: PROTOCOL,
            kind: obs_kind::DECIDE,
            tick: 4,
            x: -3,
            opp_y: 77,
            ..ObsMsg::default()
        });
        let mut b = Vec::new();
        encode_into(&o, &mut b);
        assert_eq!(decode::<ToAgent>(&b).unwrap(), o);
        let m = ToSupervisor::Move(MoveMsg {
            seq: 9,
            kind: move_kind::MOVE,
            pending_reward: -1.5,
            version: shm::version_bytes("0.1.0"),
            ..MoveMsg::default()
        });
        let mut b = Vec::new();
        encode_into(&m, &mut b);
        assert_eq!(decode::<ToSupervisor>(&b).unwrap(), m);
        let v = ToSupervisor::Learned(vec![1, 2, 3]);
        b.clear();
        encode_into(&v, &mut b);
        assert_eq!(decode::<ToSupervisor>(&b).unwrap(), v);
    }

    #[test]
    fn malformed_frames_are_errors_not_panics() {
        assert!(decode::<ToAgent>(&[]).is_err());
        assert!(decode::<ToAgent>(&[7, 0, 0, 0]).is_err());
        // A value file claiming 2^60 bytes.
        assert!(decode::<ToAgent>(&[2, 0xff, 0, 0, 0, 0, 0, 0, 0, 0x10]).is_err());
        let mut b = Vec::new();
        encode_into(&ToAgent::Values(vec![5; 10]), &mut b);
        b.push(0);
        assert!(decode::<ToAgent>(&b).is_err(), "trailing bytes");
        for cut in 0..b.len() - 1 {
            let _ = decode::<ToAgent>(&b[..cut]);
        }
    }

    #[test]
    fn terrain_hello_checks_its_header() {
        let t = Terrain::from_layers(2, 2, vec![0.0; 4], vec![0; 4], vec![0; 4]).unwrap();
        let scenario = "name = \"x\"\n";
        let mut digest = [0u8; 64];
        digest.copy_from_slice(t.view().digest().as_bytes());
        let h = TerrainHeader {
            protocol: PROTOCOL,
            width: 2,
            height: 2,
            scenario_len: scenario.len() as u32,
            digest,
        };
        let hello = TerrainHello::new(&h);
        let back = hello.header().unwrap();
        let mut buf = TerrainBuf::zeroed(back.len());
        shm::write_terrain(t.view(), scenario, buf.bytes_mut());
        let (v, s) = shm::terrain_view(&back, buf.bytes()).unwrap();
        assert_eq!(v.digest(), t.view().digest());
        assert_eq!(s, scenario);
        for bad in [
            TerrainHello {
                protocol: 0,
                ..hello.clone()
            },
            TerrainHello {
                width: MAX_SIDE + 1,
                ..hello.clone()
            },
            TerrainHello {
                height: 0,
                ..hello.clone()
            },
            TerrainHello {
                digest: "ab".into(),
                ..hello.clone()
            },
            TerrainHello {
                scenario_len: u32::MAX,
                ..hello.clone()
            },
        ] {
            assert!(bad.header().is_err(), "{bad:?}");
        }
    }
}
