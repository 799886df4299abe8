//! The built-in scenarios (`SPEC §9`): `default` and the ten thesis
//! simulations `sim1`..`sim10` of chapter 6, kept as TOML files in
//! `world/presets/` so that users can read and copy them.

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

/// Names of every built-in scenario.
pub fn names() -> Vec<&'static str> {
    std::iter::once("default")
        .chain(SIMS.iter().map(|(n, _)| *n))
        .collect()
}

/// A built-in scenario. Each thesis preset is laid over `base = "blank"`
/// (the defaults without agents), so it names exactly the agents of its
/// simulation.
pub fn preset(name: &str) -> Option<Scenario> {
    if name == "default" {
        return Some(Scenario::default());
    }
    let (_, text) = SIMS.iter().find(|(n, _)| *n == name)?;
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
            if n != "default" {
                assert_eq!(s.name, n);
                assert_eq!(s.terrain.seed, Some(2014), "{n}: presets share one terrain");
            }
        }
        assert!(preset("sim11").is_none());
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
}
