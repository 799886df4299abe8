//! The in-process host: snapshots through the observer hook, and replay
//! records that read back.

use peg_game::game::{GameOptions, InProcess, Observer, play};
use peg_game::referee::Tick;
use peg_game::result::{EndRecord, ReplayHeader, TickRecord};
use peg_world::Scenario;
use peg_world::scenario::{AgentRole, Mode};

fn short(mode: Mode) -> Scenario {
    Scenario {
        mode,
        max_ticks: 40,
        ..Scenario::default()
    }
}

/// Records the evader's decision at tick 3 only.
#[derive(Default)]
struct SnapshotAt3 {
    seen: Vec<(u32, bool)>,
}

impl Observer for SnapshotAt3 {
    fn before_tick(&mut self, tick: u32, host: &mut InProcess<'_>) {
        host.agent_mut(AgentRole::Evader)
            .unwrap()
            .set_recording(tick == 3);
    }
    fn after_tick(&mut self, tick: &Tick, host: &mut InProcess<'_>) {
        // A snapshot is of the agent's last decision: look only at ticks
        // where it decided (not pausing).
        let decided = tick.agent(AgentRole::Evader).unwrap().intel.is_some();
        let snap = host.agent_mut(AgentRole::Evader).unwrap().snapshot();
        self.seen.push((tick.tick, decided && snap.is_some()));
    }
}

#[test]
fn observers_can_take_snapshots_of_one_tick() {
    let s = short(Mode::Pe);
    let terrain = peg_world::build_terrain(&s, "test").unwrap();
    let mut obs = SnapshotAt3::default();
    let report = play(&s, &terrain, "test", &GameOptions::default(), &mut obs).unwrap();
    assert_eq!(obs.seen.len() as u32, report.result.ticks);
    let with: Vec<u32> = obs.seen.iter().filter(|s| s.1).map(|s| s.0).collect();
    assert_eq!(with, [3]);
}

#[test]
fn replay_records_read_back_and_match_the_result() {
    let s = short(Mode::Single);
    let terrain = peg_world::build_terrain(&s, "test").unwrap();
    let opts = GameOptions {
        record: true,
        game: "g".into(),
        ..GameOptions::default()
    };
    let report = play(&s, &terrain, "test", &opts, &mut ()).unwrap();
    let bytes = report.replay.as_ref().unwrap().to_jsonl();
    let text = String::from_utf8(bytes).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    let header: ReplayHeader = serde_json::from_str(lines[0]).unwrap();
    assert_eq!(header.mode, "single");
    assert_eq!(header.roles, [AgentRole::Rover]);
    assert_eq!(header.terrain_sha256, terrain.view().digest());
    let back = Scenario::parse(
        &header.scenario,
        &peg_world::scenario::Origin::preset("replay"),
    )
    .unwrap();
    assert_eq!(back, s, "the header's scenario is the game's");
    let ticks: Vec<TickRecord> = lines[1..lines.len() - 1]
        .iter()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(ticks.len() as u32, report.result.ticks);
    let end: EndRecord = serde_json::from_str(lines.last().unwrap()).unwrap();
    assert_eq!(end.trajectory_hash, report.result.trajectory_hash);
    // The map path is the start plus one cell per move.
    let (role, path) = &report.paths[0];
    assert_eq!(*role, AgentRole::Rover);
    let rover = report.result.agents.rover.as_ref().unwrap();
    assert_eq!(path.len() as u32, rover.path_length + 1);
    assert_eq!(path.last(), ticks.last().unwrap().positions.rover.as_ref());
}

/// `Referee::prepare` shows the coming tick's observations ahead of the
/// step (the Python envs' observation) and changes nothing: the game with
/// it, called once or twice a tick, is the game without it, and the
/// observations it shows are the ones the players are asked with.
#[test]
fn prepared_observations_are_the_ones_asked_and_change_no_game() {
    use peg_agent::Observation;
    use peg_game::referee::{PlayerFault, Players, Proposal, Referee};
    use peg_world::build_terrain;

    struct Checked<'a, 't> {
        host: &'a mut InProcess<'t>,
        expected: Vec<(AgentRole, Observation)>,
    }
    impl Players for Checked<'_, '_> {
        fn decide(&mut self, role: AgentRole, obs: &Observation) -> Result<Proposal, PlayerFault> {
            assert!(
                self.expected.contains(&(role, *obs)),
                "asked with another observation"
            );
            self.host.decide(role, obs)
        }
    }

    let s = Scenario {
        max_ticks: 300,
        ..Scenario::default()
    };
    let terrain = build_terrain(&s, "test").unwrap();
    let plain = play(&s, &terrain, "test", &GameOptions::default(), &mut ()).unwrap();
    let view = terrain.view();
    let mut referee = Referee::new(&s, view).unwrap();
    let mut host = InProcess::new(&s, view, "test").unwrap();
    let mut pausing_ticks = 0;
    while referee.outcome().is_none() {
        let expected = referee.prepare().to_vec();
        assert_eq!(
            referee.prepare(),
            &expected[..],
            "prepare twice shows the same"
        );
        assert_eq!(referee.pending(), &expected[..]);
        pausing_ticks += u32::from(expected.len() < 2);
        referee
            .step(&mut Checked {
                host: &mut host,
                expected,
            })
            .unwrap();
        assert!(
            referee.pending().is_empty(),
            "the step used the prepared round"
        );
    }
    assert!(pausing_ticks > 0, "some tick had a pausing agent");
    assert_eq!(referee.trajectory_hash(), plain.result.trajectory_hash);
    assert!(
        referee.prepare().is_empty(),
        "nothing to prepare after the end"
    );
}
