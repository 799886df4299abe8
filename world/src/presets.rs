//! The built-in scenarios (`SPEC §9`): `default` and the ten thesis
//! simulations `sim1`..`sim10` of chapter 6, kept as TOML files in
//! `world/presets/` so that users can read and copy them, and the same ten
//! before their calibration, `sim1-v1`..`sim10-v1` (`world/presets/v1/`,
//! `docs/model.md`, Departures, "Preset calibration"). A `-v1` preset keeps
//! the name `simN`, so it resolves to exactly the scenario `simN` was.

use crate::scenario::{Origin, Scenario};

const SIMS: [(&str, &str); 10] = [
    ("sim1", include_str!("../presets/sim1.toml")),
    ("sim2", include_str!("../presets/sim2.toml")),
    ("sim3", include_str!("../presets/sim3.toml")),
    ("sim4", include_str!("../presets/sim4.toml")),
    ("sim5", include_str!("../presets/sim5.toml")),
    ("sim6", include_str!("../presets/sim6.toml")),
    ("sim7", include_str!("../presets/sim7.toml")),
    ("sim8", include_str!("../presets/sim8.toml")),
    ("sim9", include_str!("../presets/sim9.toml")),
    ("sim10", include_str!("../presets/sim10.toml")),
];

/// The presets before the calibration, bit for bit as they were.
const SIMS_V1: [(&str, &str); 10] = [
    ("sim1-v1", include_str!("../presets/v1/sim1.toml")),
    ("sim2-v1", include_str!("../presets/v1/sim2.toml")),
    ("sim3-v1", include_str!("../presets/v1/sim3.toml")),
    ("sim4-v1", include_str!("../presets/v1/sim4.toml")),
    ("sim5-v1", include_str!("../presets/v1/sim5.toml")),
    ("sim6-v1", include_str!("../presets/v1/sim6.toml")),
    ("sim7-v1", include_str!("../presets/v1/sim7.toml")),
    ("sim8-v1", include_str!("../presets/v1/sim8.toml")),
    ("sim9-v1", include_str!("../presets/v1/sim9.toml")),
    ("sim10-v1", include_str!("../presets/v1/sim10.toml")),
];

/// Names of every built-in scenario.
pub fn names() -> Vec<&'static str> {
    std::iter::once("default")
        .chain(SIMS.iter().chain(&SIMS_V1).map(|(n, _)| *n))
        .collect()
}

/// A built-in scenario. Each thesis preset is laid over `base = "blank"`
/// (the defaults without agents), so it names exactly the agents of its
/// simulation.
pub fn preset(name: &str) -> Option<Scenario> {
    if name == "default" {
        return Some(Scenario::default());
    }
    let (_, text) = SIMS.iter().chain(&SIMS_V1).find(|(n, _)| *n == name)?;
    Some(
        Scenario::parse(text, &Origin::preset(name))
            .unwrap_or_else(|e| panic!("built-in preset {name} is invalid: {e}")),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_preset_resolves() {
        for n in names() {
            let s = preset(n).unwrap();
            assert!(s.game_agents().is_ok(), "{n}");
            if n == "default" {
                continue;
            }
            // A v1 preset keeps its simulation's name; each set shares one terrain.
            let (sim, seed) = match n.strip_suffix("-v1") {
                Some(sim) => (sim, 2014),
                None => (n, 9),
            };
            assert_eq!(s.name, sim);
            assert_eq!(s.terrain.seed, Some(seed), "{n}: presets share one terrain");
        }
        assert!(preset("sim11").is_none());
        assert!(preset("sim11-v1").is_none());
    }

    #[test]
    fn thesis_attributes_are_kept() {
        let s9 = preset("sim9").unwrap();
        assert_eq!(s9.agents.evader.unwrap().camouflage, crate::Level::Low);
        let s2 = preset("sim2").unwrap();
        assert_eq!(s2.agents.rover.unwrap().armour, crate::Level::Low);
        assert_eq!(s2.obstacles.type1.lethality, crate::Level::Medium);
        let s1 = preset("sim1").unwrap();
        assert_eq!(
            s1.obstacle_seed(),
            s2.obstacle_seed(),
            "sim 2 keeps sim 1's placement"
        );
        assert_ne!(s1.obstacle_seed(), preset("sim3").unwrap().obstacle_seed());
        assert!(s1.agents.evader.is_none() && s1.agents.pursuer.is_none());
    }

    #[test]
    fn calibration_changes_the_terrain_and_density_alone() {
        // Each calibrated preset is its v1 with terrain seed 9 and obstacle
        // density 0.01; everything else (mode, attributes, positions, the
        // obstacle seed) is the thesis's, as before.
        for i in 1..=10 {
            let new = preset(&format!("sim{i}")).unwrap();
            let mut old = preset(&format!("sim{i}-v1")).unwrap();
            assert_eq!(old.terrain.seed, Some(2014));
            assert_eq!(old.terrain.generator.obstacle_density, 0.02);
            old.terrain.seed = Some(9);
            old.terrain.generator.obstacle_density = 0.01;
            assert_eq!(old.to_toml(), new.to_toml(), "sim{i}");
        }
    }
}
