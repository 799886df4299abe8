//! Unit tests of scenario parsing, merging, printing and checking.

use super::*;

fn parse(text: &str) -> Result<Scenario, ScenarioError> {
    Scenario::parse(
        text,
        &Origin {
            label: "test.toml".into(),
            dir: PathBuf::from("/data"),
        },
    )
}

#[test]
fn empty_file_is_the_default_scenario() {
    assert_eq!(parse("").unwrap(), Scenario::default());
}

#[test]
fn printed_scenario_parses_back_to_itself() {
    for name in presets::names() {
        let s = Scenario::preset(name).unwrap();
        let back = parse(&s.to_toml()).unwrap();
        assert_eq!(back, s, "{name}");
    }
}

#[test]
fn file_keys_override_the_base_table_by_table() {
    let s = parse("seed = 9\n[agents.evader]\ncamouflage = \"low\"\n").unwrap();
    assert_eq!(s.seed, 9);
    let e = s.agents.evader.unwrap();
    assert_eq!(e.camouflage, Level::Low);
    assert_eq!(
        e.start,
        Scenario::default().agents.evader.unwrap().start,
        "kept from the base"
    );
}

#[test]
fn base_preset_is_laid_under_the_file() {
    let s = parse("base = \"sim5\"\nseed = 4\n").unwrap();
    let sim5 = Scenario::preset("sim5").unwrap();
    assert_eq!(s.mode, sim5.mode);
    assert_eq!(s.agents, sim5.agents);
    assert_eq!(s.seed, 4);
}

#[test]
fn unknown_keys_name_the_key_and_line() {
    let e = parse("seed = 1\n[terrain]\nwidht = 3\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("test.toml"), "{e}");
    assert!(e.contains("widht"), "{e}");
    assert!(e.contains("line 3"), "{e}");
}

#[test]
fn wrong_types_and_levels_are_rejected() {
    let e = parse("seed = \"one\"\n").unwrap_err().to_string();
    assert!(e.contains("line 1"), "{e}");
    let e = parse("[agents.evader]\narmour = \"huge\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("huge") && e.contains("line 2"), "{e}");
    let e = parse("mode = \"chess\"\n").unwrap_err().to_string();
    assert!(e.contains("chess"), "{e}");
}

#[test]
fn ranges_are_checked_with_field_names() {
    let e = parse("[terrain]\nwidth = 1\n").unwrap_err().to_string();
    assert!(e.contains("`terrain.width`: 1 is out of range"), "{e}");
    let e = parse("[agents.evader]\nstart = [400, 2]\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`agents.evader.start`: (400, 2) is off the 300 x 300 grid"),
        "{e}"
    );
    let e = parse("[terrain.generator]\nobstacle_density = 0.9\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("obstacle_density"), "{e}");
    let e = parse("[intel]\nevader_period = 0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("intel.evader_period"), "{e}");
    // Counts and reals share one table of ranges; the messages stay exact.
    for (text, says) in [
        (
            "[decision]\nroute_penalty = 10001\n",
            "`decision.route_penalty`: 10001 is out of range, expected 0..=10000",
        ),
        (
            "[decision]\nroute_exponent = 9\n",
            "`decision.route_exponent`: 9 is out of range, expected 0..=8",
        ),
        (
            "[decision]\nclutter_threshold = 226\n",
            "`decision.clutter_threshold`: 226 is out of range, expected 0..=225",
        ),
        (
            "[decision]\nhigh_delay = 10.5\n",
            "`decision.high_delay`: 10.5 is out of range, expected 0..=10",
        ),
        (
            "[learning]\nveto = -0.1\n",
            "`learning.veto`: -0.1 is out of range, expected 0..=100",
        ),
        (
            "[terrain.generator]\nclear_radius = 51\n",
            "`terrain.generator.clear_radius`: 51 is out of range, expected 0..=50",
        ),
    ] {
        let e = parse(text).unwrap_err().to_string();
        assert!(e.contains(says), "{e}");
    }
}

#[test]
fn modes_need_their_agents() {
    let e = parse("base = \"sim1\"\nmode = \"pe\"\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("`agents.evader`: mode `pe` needs this agent"),
        "{e}"
    );
    // A pursuit scenario can run as a single game: the evader becomes the rover.
    let s = parse("mode = \"single\"\n").unwrap();
    let a = s.game_agents().unwrap();
    assert_eq!(a.len(), 1);
    assert_eq!(a[0].role, AgentRole::Rover);
    assert_eq!(Some(a[0].start), s.agents.evader.unwrap().start);
}

#[test]
fn policies_are_read_checked_and_printed_only_when_set() {
    let s = parse("[agents.pursuer]\npolicy = \"dstar\"\n").unwrap();
    assert_eq!(s.agents.pursuer.unwrap().policy, Policy::Dstar);
    assert_eq!(s.agents.evader.unwrap().policy, Policy::Fuzzy);
    let a = s.game_agents().unwrap();
    assert_eq!(
        a.iter().map(|a| a.policy).collect::<Vec<_>>(),
        [Policy::Fuzzy, Policy::Dstar]
    );
    let printed = s.to_toml();
    assert_eq!(printed.matches("policy").count(), 1, "{printed}");
    assert_eq!(parse(&printed).unwrap(), s);
    assert!(!Scenario::default().to_toml().contains("policy"));
    let e = parse("seed = 2\n[agents.evader]\npolicy = \"astar\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("test.toml") && e.contains("line 3"), "{e}");
    assert!(
        e.contains("astar") && e.contains("fuzzy") && e.contains("greedy") && e.contains("dstar"),
        "{e}"
    );
    assert_eq!("greedy".parse::<Policy>(), Ok(Policy::Greedy));
    let e = "A*".parse::<Policy>().unwrap_err();
    assert!(e.contains("fuzzy, greedy or dstar"), "{e}");
    for p in Policy::ALL {
        assert_eq!(p.name().parse::<Policy>(), Ok(p));
    }
}

#[test]
fn relative_paths_follow_the_file() {
    let s = parse("[terrain]\ndem = \"hills.asc\"\n").unwrap();
    assert_eq!(s.terrain.dem.as_deref(), Some(Path::new("/data/hills.asc")));
}

#[test]
fn half_an_obstacle_table_keeps_the_base_value_of_the_other_half() {
    let s = parse("[obstacles.type2]\npenetrability = \"high\"\n").unwrap();
    let base = Scenario::preset("default").unwrap();
    assert_eq!(s.obstacles.type2.penetrability, Level::High);
    assert_eq!(s.obstacles.type2.lethality, base.obstacles.type2.lethality);
    assert_eq!(s.obstacles.type1, base.obstacles.type1);
}

#[test]
fn a_rover_without_positions_takes_the_evaders() {
    let s = parse("mode = \"single\"\n[agents.rover]\ncamouflage = \"low\"\n").unwrap();
    let rover = &s.game_agents().unwrap()[0];
    let evader = s.agents.evader.unwrap();
    assert_eq!(rover.camouflage, Level::Low);
    assert_eq!(Some(rover.start), evader.start);
    assert_eq!(rover.destination, evader.destination);
    let own =
        parse("mode = \"single\"\n[agents.rover]\nstart = [5, 5]\ndestination = [9, 9]\n").unwrap();
    let rover = &own.game_agents().unwrap()[0];
    assert_eq!(
        (rover.start, rover.destination),
        (Cell::new(5, 5), Some(Cell::new(9, 9)))
    );
}

/// A destination on the start would be "reached" at once: refused,
/// naming the field, also when the rover takes the evader's cells.
#[test]
fn a_destination_on_the_start_is_refused() {
    let e = parse("[agents.evader]\nstart = [30, 29]\ndestination = [30, 29]\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("agents.evader.destination") && e.contains("(30, 29) is the agent's start"),
        "{e}"
    );
    let e = parse("mode = \"single\"\n[agents.rover]\nstart = [260, 290]\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("agents.rover.destination"), "{e}");
    // The pursuer has no destination of its own: nothing to refuse.
    parse("[agents.pursuer]\nstart = [250, 30]\ndestination = [250, 30]\n").unwrap();
}

#[test]
fn learning_state_parses_and_prints_only_when_not_the_thesis() {
    use crate::scenario::StateCoding;
    let s = parse("[learning]\nstate = \"radii\"\n").unwrap();
    assert_eq!(s.learning.state, StateCoding::Radii);
    assert!(s.to_toml().contains("state = \"radii\""));
    assert_eq!(parse(&s.to_toml()).unwrap(), s);
    // The default is left out, so resolved scenarios (sweep keys, value
    // files' identities) are the ones from before the key existed.
    let d = Scenario::default();
    assert_eq!(d.learning.state, StateCoding::Thesis);
    assert!(!d.to_toml().contains("state ="), "{}", d.to_toml());
    let e = parse("[learning]\nstate = \"octants\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("octants") && e.contains("line 2"), "{e}");
}

#[test]
fn dstar_costs_parse_and_print_only_when_not_the_stand_in() {
    use crate::scenario::DstarCosts;
    let s = parse("[decision]\ndstar_costs = \"route\"\n").unwrap();
    assert_eq!(s.decision.dstar_costs, DstarCosts::Route);
    assert!(s.to_toml().contains("dstar_costs = \"route\""));
    assert_eq!(parse(&s.to_toml()).unwrap(), s);
    // The default is left out, as `learning.state` is.
    let d = Scenario::default();
    assert_eq!(d.decision.dstar_costs, DstarCosts::Near);
    assert!(!d.to_toml().contains("dstar_costs"), "{}", d.to_toml());
    let e = parse("[decision]\ndstar_costs = \"far\"\n")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("far") && e.contains("near") && e.contains("route") && e.contains("line 2"),
        "{e}"
    );
}
