//! Scenario → terrain: every preset is playable, the default scenario is
//! playable over many seeds, and one seed gives byte-identical terrain.

use peg_world::{Scenario, build_terrain, presets};

#[test]
fn every_preset_builds_a_playable_terrain() {
    for name in presets::names() {
        let s = Scenario::preset(name).unwrap();
        let t = build_terrain(&s, name).unwrap_or_else(|e| panic!("{name}: {e}"));
        let c = t.view().census();
        assert!(
            c.type1 > 0 && c.type2 > 0 && c.no_go > 0 && c.slow_go > 0,
            "{name}: {c:?}"
        );
    }
}

#[test]
fn v1_presets_keep_the_terrain_measured_before_the_calibration() {
    // The digests of the sim5 and sim10 terrains before the presets were
    // calibrated (the `terrain_sha256` of their replays then): the `-v1`
    // presets must keep building them byte for byte, so that experiments
    // pinned to them keep their games.
    for (name, digest) in [
        (
            "sim5-v1",
            "41ab8bc5b9b392561e98669af3b72d4c9863196de59d658fc1561c4b8b564e7e",
        ),
        (
            "sim10-v1",
            "5e7b7e48ed5e2917410ee37e98edb2b6cf570259ebedb7fc71c05200b83b036b",
        ),
    ] {
        let s = Scenario::preset(name).unwrap();
        let t = build_terrain(&s, name).unwrap();
        assert_eq!(t.view().digest(), digest, "{name}");
        let now = Scenario::preset(name.trim_end_matches("-v1")).unwrap();
        let t_now = build_terrain(&now, name).unwrap();
        assert_ne!(t_now.view().digest(), digest, "{name}: calibrated");
    }
}

#[test]
fn default_scenario_is_playable_for_many_seeds() {
    for seed in 1..=30 {
        let s = Scenario {
            seed,
            ..Scenario::default()
        };
        build_terrain(&s, "default").unwrap_or_else(|e| panic!("seed {seed}: {e}"));
    }
}

#[test]
fn same_seed_same_bytes_other_seed_other_terrain() {
    let a = build_terrain(&Scenario::default(), "a").unwrap();
    let b = build_terrain(&Scenario::default(), "b").unwrap();
    assert_eq!(a, b);
    assert_eq!(a.view().digest(), b.view().digest());
    let c = build_terrain(
        &Scenario {
            seed: 2,
            ..Scenario::default()
        },
        "c",
    )
    .unwrap();
    assert_ne!(a.view().digest(), c.view().digest());
    // Obstacle placement alone: heights and regions stay.
    let mut s = Scenario::preset("sim1").unwrap();
    let one = build_terrain(&s, "sim1").unwrap();
    s.terrain.obstacle_seed = Some(99);
    let other = build_terrain(&s, "sim1'").unwrap();
    assert_eq!(one.view().heights(), other.view().heights());
    assert_eq!(one.view().regions(), other.view().regions());
    assert_ne!(one.view().obstacles(), other.view().obstacles());
}

#[test]
fn obstacles_are_in_most_9x9_windows_and_routes_stay_open() {
    // SPEC §2: obstacles in most 9 x 9 windows, but routes open.
    let t = build_terrain(&Scenario::default(), "default").unwrap();
    let v = t.view();
    let (mut windows, mut with) = (0, 0);
    for cy in (4..296).step_by(9) {
        for cx in (4..296).step_by(9) {
            windows += 1;
            let any = (-4..=4).any(|dy: i32| {
                (-4..=4).any(|dx: i32| v.obstacle(peg_world::Cell::new(cx + dx, cy + dy)).is_some())
            });
            with += usize::from(any);
        }
    }
    let share = with as f64 / windows as f64;
    assert!(
        share > 0.6 && share < 0.95,
        "{with}/{windows} windows hold obstacles"
    );
}
