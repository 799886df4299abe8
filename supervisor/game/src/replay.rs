//! Reading `replay.jsonl` back (`docs/replay.md`) and playing it again:
//! [`parse`] checks the file line by line, [`check`] re-simulates the game
//! from its header in this process and finds the first tick that differs,
//! [`picture`] turns it into the neutral input of the replay pictures.

use crate::game::{self, GameOptions, Replay};
use crate::result::{
    EndRecord, EventRecord, OLDEST_REPLAY_FORMAT, REPLAY_FORMAT, ReplayHeader, TickRecord,
};
use peg_agent::Network;
use peg_agent::policy::Player;
use peg_viz::replay::{Event, EventKind, GameTrack, ReplayPicture};
use peg_viz::{Marker, MarkerKind};
use peg_world::scenario::Policy;
use peg_world::scenario::{AgentRole, Origin};
use peg_world::{Cell, Scenario, Terrain};
use std::path::PathBuf;

mod faults;

/// Why a replay file cannot be read (`peg replay` exits 2).
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("{file}: {source}")]
    Io {
        file: String,
        #[source]
        source: std::io::Error,
    },
    #[error("{file}, line {line}: {message}")]
    Line {
        file: String,
        line: usize,
        message: String,
    },
}

/// Parses the text of a replay file: a header (format 1 or 2), one tick line per
/// tick numbered from 1, an end line last. Errors name the line.
pub fn parse(text: &str, file: &str) -> Result<Replay, ReplayError> {
    let err = |line: usize, message: String| ReplayError::Line {
        file: file.to_string(),
        line,
        message,
    };
    let mut header: Option<ReplayHeader> = None;
    let mut ticks: Vec<TickRecord> = Vec::new();
    let mut events: Vec<EventRecord> = Vec::new();
    let mut end: Option<EndRecord> = None;
    let mut last_line = 0;
    for (i, raw) in text.lines().enumerate() {
        let n = i + 1;
        last_line = n;
        if raw.trim().is_empty() {
            continue;
        }
        if end.is_some() {
            return Err(err(n, "text after the end line".into()));
        }
        let v: serde_json::Value =
            serde_json::from_str(raw).map_err(|e| err(n, format!("not a JSON object: {e}")))?;
        let kind = v.get("type").and_then(|t| t.as_str()).unwrap_or("");
        match (header.is_some(), kind) {
            (false, "header") => {
                let format = v.get("format").and_then(|f| f.as_u64());
                if !format.is_some_and(|f| {
                    (u64::from(OLDEST_REPLAY_FORMAT)..=u64::from(REPLAY_FORMAT)).contains(&f)
                }) {
                    return Err(err(
                        n,
                        format!(
                            "replay format {}; this peg reads formats \
                             {OLDEST_REPLAY_FORMAT} to {REPLAY_FORMAT}",
                            v.get("format").map_or("missing".into(), |f| f.to_string())
                        ),
                    ));
                }
                header = Some(
                    serde_json::from_value(v).map_err(|e| err(n, format!("bad header: {e}")))?,
                );
            }
            (false, _) => {
                return Err(err(
                    n,
                    format!("the first line must be the header, found type `{kind}`"),
                ));
            }
            (true, "tick") => {
                let t: TickRecord =
                    serde_json::from_value(v).map_err(|e| err(n, format!("bad tick line: {e}")))?;
                let want = ticks.len() as u32 + 1;
                if t.tick != want {
                    return Err(err(n, format!("tick {} where tick {want} belongs", t.tick)));
                }
                ticks.push(t);
            }
            (true, "event") => {
                let e: EventRecord = serde_json::from_value(v)
                    .map_err(|e| err(n, format!("bad event line: {e}")))?;
                let next = ticks.len() as u32 + 1;
                if e.tick != next {
                    return Err(err(
                        n,
                        format!("an event of tick {} before the line of tick {next}", e.tick),
                    ));
                }
                events.push(e);
            }
            (true, "end") => {
                end = Some(
                    serde_json::from_value(v).map_err(|e| err(n, format!("bad end line: {e}")))?,
                );
            }
            (true, other) => {
                return Err(err(
                    n,
                    format!("unknown line type `{other}` (header, tick, event or end)"),
                ));
            }
        }
    }
    let Some(header) = header else {
        return Err(err(1, "empty file: no header".into()));
    };
    let Some(end) = end else {
        return Err(err(
            last_line + 1,
            format!(
                "truncated: the file ends after line {last_line} without its end line \
                 ({} tick lines read)",
                ticks.len()
            ),
        ));
    };
    if end.ticks as usize != ticks.len() {
        return Err(err(
            last_line,
            format!(
                "the end line says {} ticks, the file has {} tick lines",
                end.ticks,
                ticks.len()
            ),
        ));
    }
    Ok(Replay {
        header,
        ticks,
        events,
        end,
    })
}

/// Reads and parses a replay file.
pub fn load(path: &std::path::Path) -> Result<Replay, ReplayError> {
    let file = path.display().to_string();
    let text = std::fs::read_to_string(path).map_err(|source| ReplayError::Io {
        file: file.clone(),
        source,
    })?;
    parse(&text, &file)
}

/// The scenario of a replay header, parsed on its own.
pub fn scenario(h: &ReplayHeader, label: &str) -> Result<Scenario, peg_world::ScenarioError> {
    Scenario::parse(
        &h.scenario,
        &Origin {
            label: format!("{label} (header scenario)"),
            dir: PathBuf::from("."),
        },
    )
}

/// What a re-simulation found.
#[derive(Debug, Clone, PartialEq)]
pub enum Verdict {
    /// Every tick and the end line are the same.
    Same { ticks: u32 },
    /// The first difference: the tick (0 for the terrain, `ticks + 1` for
    /// the end line) and what differs.
    Differs { tick: u32, what: String },
}

/// Why a replay cannot be checked (`peg replay --check` exits 2).
#[derive(Debug, thiserror::Error)]
pub enum CheckError {
    #[error("cannot check this replay: {0}")]
    Cannot(String),
    #[error(transparent)]
    Scenario(#[from] peg_world::ScenarioError),
    #[error(transparent)]
    Game(#[from] game::GameError),
}

/// Re-simulates the game of `replay` in this process from its header and
/// compares it tick by tick. A learning game can be checked when its
/// learners started from new values (header `learners`: all `"new"`); one
/// that started from saved values cannot, since the replay does not hold them.
pub fn check(replay: &Replay, label: &str) -> Result<Verdict, CheckError> {
    let h = &replay.header;
    let s = scenario(h, label)?;
    if s.seed != h.seed || s.mode.name() != h.mode {
        return Err(CheckError::Cannot(format!(
            "the header's scenario says seed {} mode {}, its fields seed {} mode {}",
            s.seed,
            s.mode.name(),
            h.seed,
            h.mode
        )));
    }
    if s.mode.learns() {
        match &h.learners {
            None => {
                return Err(CheckError::Cannot(format!(
                    "a {} game whose header does not say which values its learners \
                     started from (recorded by an older peg)",
                    h.mode
                )));
            }
            Some(l) => {
                if let Some((role, _)) = l.iter().find(|(_, v)| v.as_str() != "new") {
                    return Err(CheckError::Cannot(format!(
                        "the {} started from saved values (--values), which the replay \
                         does not hold; only learning games that start from new values \
                         can be played again",
                        role.name()
                    )));
                }
            }
        }
    }
    // Crash, hang and `peg ctl` restarts continue from the agent's state
    // after its last answer and change nothing by themselves. A
    // replacement by `peg-agent [--policy NAME]` is played again by swapping
    // the seat's player at the same tick boundary, continuing from the same
    // state, as the new process did. Missed deadlines and refused answers
    // are played again as recorded (`faults`); format 1 did not record
    // whether a late answer came, i.e. whether the agent decided.
    let plan = faults::Plan::of(&replay.ticks);
    if h.format < 2
        && let Some(tick) = plan.missed().next()
    {
        return Err(CheckError::Cannot(format!(
            "an agent missed its deadline at tick {tick}, and this replay (format {}, \
             recorded by peg {}) does not say whether its late answer came, so its \
             decisions cannot be played again; replays of format 2 do",
            h.format, h.peg_version
        )));
    }
    let mut swaps = Swaps::of(&replay.events, &s)?;
    let terrain = peg_world::build_terrain(&s, label)?;
    let digest = terrain.view().digest();
    if digest != h.terrain_sha256 {
        return Ok(Verdict::Differs {
            tick: 0,
            what: format!(
                "the terrain differs: sha256 {digest}, the header says {} \
                 (a file the scenario imports has changed?)",
                h.terrain_sha256
            ),
        });
    }
    let opts = GameOptions {
        record: true,
        game: h.game.clone(),
        ..GameOptions::default()
    };
    let view = terrain.view();
    let referee = game::referee_for(&s, view, label)?;
    let mut host = faults::Replayed::new(game::InProcess::new(&s, view, label)?, plan);
    let report = game::play_on(
        &s,
        view,
        &opts,
        referee,
        &mut host,
        &mut faults::Watching(&mut swaps),
    )?;
    // Through the same JSON as the recording, so that both sides read the
    // same (`null` entries of `Roles` read back as absent).
    let text = String::from_utf8(report.replay.expect("recorded").to_jsonl())
        .expect("replay lines are UTF-8");
    let again = parse(&text, "the re-simulation")
        .map_err(|e| CheckError::Cannot(format!("the re-simulation does not read back: {e}")))?;
    Ok(compare(replay, &again))
}

/// The `peg ctl replace` events of a replay as the re-simulation plays
/// them: at `tick`, before its decisions, `role`'s player becomes a new
/// player of `policy` continuing from the old one's state.
struct Swaps(Vec<(u32, AgentRole, Policy, Option<Network>)>);

impl Swaps {
    fn of(events: &[EventRecord], s: &Scenario) -> Result<Swaps, CheckError> {
        let mut out = Vec::new();
        for e in events {
            if e.event != crate::result::EventKind::Replace {
                continue;
            }
            let role = [AgentRole::Rover, AgentRole::Evader, AgentRole::Pursuer]
                .into_iter()
                .find(|r| r.name() == e.role)
                .ok_or_else(|| CheckError::Cannot(format!("an event of role `{}`", e.role)))?;
            let words: Vec<&str> = e.cmd.split_whitespace().collect();
            let program = words.first().map(std::path::Path::new);
            if program.and_then(|p| p.file_name()) != Some(std::ffi::OsStr::new("peg-agent")) {
                return Err(CheckError::Cannot(format!(
                    "at tick {} the {} was replaced by `{}`, not a peg-agent: its moves \
                     are not in the scenario",
                    e.tick, e.role, e.cmd
                )));
            }
            let named = words
                .iter()
                .position(|w| *w == "--policy")
                .and_then(|i| words.get(i + 1).copied())
                .or_else(|| words.iter().find_map(|w| w.strip_prefix("--policy=")));
            let policy = match named {
                Some(n) => n
                    .parse::<Policy>()
                    .map_err(|m| CheckError::Cannot(format!("the replacement `{}`: {m}", e.cmd)))?,
                None => Player::scenario_policy(s, role).unwrap_or_default(),
            };
            let net = Network::load(&s.fis).map_err(|source| {
                CheckError::Game(game::GameError::Network {
                    label: "the replay's scenario".into(),
                    source,
                })
            })?;
            out.push((e.tick, role, policy, Some(net)));
        }
        Ok(Swaps(out))
    }
}

impl game::Observer for Swaps {
    fn before_tick(&mut self, tick: u32, host: &mut game::InProcess<'_>) {
        for (at, role, policy, net) in &mut self.0 {
            if *at != tick {
                continue;
            }
            if let (Some(p), Some(net)) = (host.player_mut(*role), net.take()) {
                let state = p.state();
                let cfg = p.config().clone();
                *p = Player::new(*policy, cfg, net);
                p.restore(state);
            }
        }
    }
}

/// The first difference between a recorded game and its re-simulation.
pub fn compare(recorded: &Replay, again: &Replay) -> Verdict {
    for (i, a) in recorded.ticks.iter().enumerate() {
        let tick = i as u32 + 1;
        let Some(b) = again.ticks.get(i) else {
            return Verdict::Differs {
                tick,
                what: format!(
                    "the game ended after {} ticks ({}), the recording goes on",
                    again.end.ticks,
                    again.end.outcome.name()
                ),
            };
        };
        // Replays recorded before the referee's reference count have no
        // `reference_violations`: compare what they hold.
        let older;
        let b = if a.reference_violations.is_none() && b.reference_violations.is_some() {
            older = TickRecord {
                reference_violations: None,
                ..b.clone()
            };
            &older
        } else {
            b
        };
        if a != b {
            return Verdict::Differs {
                tick,
                what: tick_difference(a, b),
            };
        }
    }
    let n = recorded.ticks.len() as u32;
    if again.ticks.len() > recorded.ticks.len() {
        return Verdict::Differs {
            tick: n + 1,
            what: format!(
                "the recording ends after {n} ticks, the game goes on to {} ({})",
                again.end.ticks,
                again.end.outcome.name()
            ),
        };
    }
    let (a, b) = (&recorded.end, &again.end);
    if a != b {
        return Verdict::Differs {
            tick: n + 1,
            what: format!(
                "the end line: recorded {} after {} ticks, hash {}; played {} after {} ticks, hash {}",
                a.outcome.name(),
                a.ticks,
                a.trajectory_hash,
                b.outcome.name(),
                b.ticks,
                b.trajectory_hash
            ),
        };
    }
    Verdict::Same { ticks: n }
}

/// Names the fields of two tick records that differ, with both values.
fn tick_difference(a: &TickRecord, b: &TickRecord) -> String {
    let (va, vb) = (
        serde_json::to_value(a).unwrap_or_default(),
        serde_json::to_value(b).unwrap_or_default(),
    );
    let mut parts = Vec::new();
    if let (Some(oa), Some(ob)) = (va.as_object(), vb.as_object()) {
        for (k, x) in oa {
            let y = ob.get(k).cloned().unwrap_or_default();
            if *x != y {
                parts.push(format!("{k}: recorded {x}, played {y}"));
            }
        }
    }
    if parts.is_empty() {
        "the records differ".into()
    } else {
        parts.join("; ")
    }
}

/// Each role's cell state by state (`[0]` the start), from the header and the ticks.
pub fn tracks(replay: &Replay) -> Vec<(AgentRole, Vec<Cell>)> {
    replay
        .header
        .roles
        .iter()
        .map(|&role| {
            let start = replay
                .header
                .starts
                .get(role)
                .copied()
                .or_else(|| {
                    replay
                        .ticks
                        .first()
                        .and_then(|t| t.positions.get(role).copied())
                })
                .unwrap_or(Cell::new(0, 0));
            let mut v = Vec::with_capacity(replay.ticks.len() + 1);
            v.push(start);
            for t in &replay.ticks {
                let last = *v.last().expect("non-empty");
                v.push(t.positions.get(role).copied().unwrap_or(last));
            }
            (role, v)
        })
        .collect()
}

/// The neutral picture input of a replay on its terrain.
pub fn picture<'t>(
    replay: &Replay,
    terrain: &'t Terrain,
    scenario_name: &str,
) -> ReplayPicture<'t> {
    let h = &replay.header;
    let mut markers = Vec::new();
    for &role in &h.roles {
        if let Some(&c) = h.starts.get(role) {
            markers.push(Marker::new(c, MarkerKind::Start, role.name()));
        }
    }
    for &role in &h.roles {
        if let Some(&c) = h.destinations.get(role) {
            markers.push(Marker::new(
                c,
                MarkerKind::Destination,
                format!("{} destination", role.name()),
            ));
        }
    }
    let tracks: Vec<GameTrack> = tracks(replay)
        .into_iter()
        .map(|(role, states)| GameTrack {
            label: role.name().to_string(),
            states,
        })
        .collect();
    let mut events = Vec::new();
    for t in &replay.ticks {
        for (role, &n) in t.violations.iter() {
            if n > 0
                && let Some(&c) = t.positions.get(role)
            {
                events.push(Event {
                    tick: t.tick,
                    cell: c,
                    label: role.name().to_string(),
                    kind: EventKind::Violations(n),
                });
            }
        }
    }
    let end = &replay.end;
    let last = replay.ticks.last();
    match end.outcome {
        crate::Outcome::Captured => {
            if let Some(c) = last.and_then(|t| t.positions.get(AgentRole::Evader)) {
                events.push(Event {
                    tick: end.ticks,
                    cell: *c,
                    label: "evader".into(),
                    kind: EventKind::Capture,
                });
            }
        }
        crate::Outcome::Reached => {
            for &role in &h.roles {
                if let (Some(d), Some(p)) = (
                    h.destinations.get(role),
                    last.and_then(|t| t.positions.get(role)),
                ) && d == p
                {
                    events.push(Event {
                        tick: end.ticks,
                        cell: *p,
                        label: role.name().to_string(),
                        kind: EventKind::Arrival,
                    });
                }
            }
        }
        _ => {}
    }
    ReplayPicture {
        view: terrain.view(),
        markers,
        tracks,
        events,
        ticks: end.ticks,
        title: format!(
            "{scenario_name} ({}, seed {}): {} after {} ticks",
            h.mode,
            h.seed,
            end.outcome.name(),
            end.ticks
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn small_game() -> (Scenario, Terrain, Replay) {
        let s = Scenario {
            max_ticks: 25,
            ..Scenario::default()
        };
        let t = peg_world::build_terrain(&s, "test").unwrap();
        let opts = GameOptions {
            record: true,
            game: "g".into(),
            ..GameOptions::default()
        };
        let r = game::play(&s, &t, "test", &opts, &mut ()).unwrap();
        (s, t, r.replay.unwrap())
    }

    #[test]
    fn parse_reads_what_a_game_writes_and_check_agrees() {
        let (_, t, r) = small_game();
        let text = String::from_utf8(r.to_jsonl()).unwrap();
        let back = parse(&text, "r.jsonl").unwrap();
        // `null` entries read back as absent, so compare what matters here.
        assert_eq!(back.ticks.len(), r.ticks.len());
        assert!(
            back.ticks
                .iter()
                .zip(&r.ticks)
                .all(|(a, b)| a.positions == b.positions)
        );
        assert_eq!(back.end, r.end);
        assert_eq!(
            check(&back, "r.jsonl").unwrap(),
            Verdict::Same { ticks: 25 }
        );
        let pic = picture(&back, &t, "default");
        assert_eq!(pic.tracks.len(), 2);
        assert_eq!(pic.tracks[0].states.len(), 26);
    }

    #[test]
    fn bad_files_name_their_line() {
        let (_, _, r) = small_game();
        let text = String::from_utf8(r.to_jsonl()).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        let msg = |t: &str| parse(t, "f").unwrap_err().to_string();
        assert!(
            msg("hello\n").contains("line 1: not a JSON"),
            "{}",
            msg("hello\n")
        );
        let truncated = lines[..10].join("\n");
        assert!(msg(&truncated).contains("truncated"), "{}", msg(&truncated));
        let v3 = text.replacen("\"format\":2", "\"format\":3", 1);
        assert!(msg(&v3).contains("line 1: replay format 3"), "{}", msg(&v3));
        let mut skipped = lines.clone();
        skipped.remove(5);
        assert!(msg(&skipped.join("\n")).contains("line 6: tick 6 where tick 5 belongs"));
        let mut broken = lines.clone();
        broken[3] = "{\"type\":\"tick\",";
        assert!(msg(&broken.join("\n")).contains("line 4: not a JSON"));
    }

    /// Format 1 files (before `answered_late`) are still read and checked.
    #[test]
    fn format_1_replays_are_read_and_checked() {
        let (_, _, r) = small_game();
        let text = String::from_utf8(r.to_jsonl()).unwrap();
        let v1 = text.replacen("\"format\":2", "\"format\":1", 1);
        assert_ne!(v1, text);
        let back = parse(&v1, "v1.jsonl").unwrap();
        assert_eq!(back.header.format, 1);
        assert_eq!(
            check(&back, "v1.jsonl").unwrap(),
            Verdict::Same { ticks: 25 }
        );
    }

    #[test]
    fn compare_names_the_first_differing_tick() {
        let (_, _, r) = small_game();
        let r = parse(&String::from_utf8(r.to_jsonl()).unwrap(), "r").unwrap();
        let mut edited = r.clone();
        let p = edited.ticks[11].positions.evader.as_mut().unwrap();
        p.x += 1;
        match compare(&edited, &r) {
            Verdict::Differs { tick, what } => {
                assert_eq!(tick, 12);
                assert!(what.starts_with("positions: recorded"), "{what}");
            }
            v => panic!("{v:?}"),
        }
    }

    #[test]
    fn older_replays_without_reference_counts_still_check() {
        let (_, _, r) = small_game();
        let text = String::from_utf8(r.to_jsonl()).unwrap();
        assert!(text.contains("\"reference_violations\""));
        // A replay as peg wrote it before the reference count.
        let older: String = text
            .lines()
            .map(|l| {
                let mut v: serde_json::Value = serde_json::from_str(l).unwrap();
                if let Some(o) = v.as_object_mut() {
                    o.remove("reference_violations");
                }
                v.to_string() + "\n"
            })
            .collect();
        let back = parse(&older, "old.jsonl").unwrap();
        assert!(back.ticks.iter().all(|t| t.reference_violations.is_none()));
        assert_eq!(check(&back, "old").unwrap(), Verdict::Same { ticks: 25 });
        // A recorded count that differs is found.
        let mut edited = parse(&text, "r").unwrap();
        let again = edited.clone();
        let counts = edited.ticks[4].reference_violations.as_mut().unwrap();
        counts.evader.as_mut().unwrap().total += 1;
        match compare(&edited, &again) {
            Verdict::Differs { tick, what } => {
                assert_eq!(tick, 5);
                assert!(what.starts_with("reference_violations: recorded"), "{what}");
            }
            v => panic!("{v:?}"),
        }
    }
}
