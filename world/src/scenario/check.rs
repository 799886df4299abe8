//! The range checks of a parsed scenario: every field that has a range
//! (`SPEC §2`, `§8`), and the combinations the parser cannot see.

use super::*;

impl Scenario {
    /// Range checks on every field that has a range (`SPEC §2`, `§8`).
    /// Positions are checked against the terrain when it is built.
    pub fn check(&self, file: &str) -> Result<(), ScenarioError> {
        self.check_sizes(file)?;
        self.check_layers(file)?;
        self.check_generator(file)?;
        self.check_weights(file)?;
        self.check_agents(file)
    }

    /// The first checks: the grid's sides, the tick and intel counts, the
    /// fuzzy systems' points.
    fn check_sizes(&self, file: &str) -> Result<(), ScenarioError> {
        let t = &self.terrain;
        for (field, v) in [("terrain.width", t.width), ("terrain.height", t.height)] {
            if !(3..=crate::terrain::MAX_SIDE).contains(&v) {
                return bad(
                    file,
                    field,
                    format!(
                        "{v} is out of range, expected 3..={}",
                        crate::terrain::MAX_SIDE
                    ),
                );
            }
        }
        if self.max_ticks == 0 {
            return bad(file, "max_ticks", "must be at least 1".into());
        }
        if self.intel.evader_period == 0 {
            return bad(file, "intel.evader_period", "must be at least 1".into());
        }
        if self.intel.pursuer_period == 0 {
            return bad(file, "intel.pursuer_period", "must be at least 1".into());
        }
        if self.fis.points < 2 || self.fis.points > 100_000 {
            return bad(
                file,
                "fis.points",
                format!("{} is out of range, expected 2..=100000", self.fis.points),
            );
        }
        Ok(())
    }

    /// The terrain's layers: crop, regions from a DEM or a layer, the
    /// derived layers, and layers without a DEM.
    fn check_layers(&self, file: &str) -> Result<(), ScenarioError> {
        let t = &self.terrain;
        if t.crop_origin.is_some() && t.fit != crate::dem::Fit::Crop {
            return bad(
                file,
                "terrain.crop_origin",
                "only applies with fit = \"crop\"".into(),
            );
        }
        match (t.regions_from, &t.dem, &t.regions) {
            (Some(RegionsFrom::Slope), None, _) => {
                return bad(
                    file,
                    "terrain.regions_from",
                    "\"slope\" derives regions from a DEM, and the scenario has no `terrain.dem`"
                        .into(),
                );
            }
            (Some(from), _, Some(_)) => {
                return bad(
                    file,
                    "terrain.regions_from",
                    format!(
                        "\"{}\" conflicts with the `terrain.regions` layer, which gives the \
                         regions; remove one of them",
                        from.name()
                    ),
                );
            }
            _ => {}
        }
        t.derive
            .check()
            .map_err(|(field, message)| ScenarioError::Invalid {
                file: file.to_string(),
                field,
                message,
            })?;
        if t.dem.is_none() && (t.regions.is_some() || t.obstacles.is_some()) {
            return bad(
                file,
                if t.regions.is_some() {
                    "terrain.regions"
                } else {
                    "terrain.obstacles"
                },
                "layers need a `terrain.dem` of the same shape".into(),
            );
        }
        Ok(())
    }

    /// The terrain generator's ranges, and a map with go cells left.
    fn check_generator(&self, file: &str) -> Result<(), ScenarioError> {
        let g = &self.terrain.generator;
        let ranges: [(&str, f64, f64, f64); 7] = [
            ("terrain.generator.feature_size", g.feature_size, 2.0, 1e6),
            ("terrain.generator.roughness", g.roughness, 0.0, 1.0),
            (
                "terrain.generator.no_go_fraction",
                g.no_go_fraction,
                0.0,
                0.6,
            ),
            (
                "terrain.generator.slow_go_fraction",
                g.slow_go_fraction,
                0.0,
                0.9,
            ),
            ("terrain.generator.blob_size", g.blob_size, 2.0, 1e6),
            (
                "terrain.generator.obstacle_density",
                g.obstacle_density,
                0.0,
                0.5,
            ),
            (
                "terrain.generator.type1_fraction",
                g.type1_fraction,
                0.0,
                1.0,
            ),
        ];
        for (field, v, lo, hi) in ranges {
            if !(lo..=hi).contains(&v) {
                return bad(
                    file,
                    field,
                    format!("{v} is out of range, expected {lo}..={hi}"),
                );
            }
        }
        if g.no_go_fraction + g.slow_go_fraction > 0.95 {
            return bad(
                file,
                "terrain.generator.slow_go_fraction",
                format!(
                    "no-go + slow-go = {} leaves no go cells, expected at most 0.95",
                    g.no_go_fraction + g.slow_go_fraction
                ),
            );
        }
        Ok(())
    }

    /// The learning and decision values (and the generator's clear radius),
    /// each in 0..=hi.
    fn check_weights(&self, file: &str) -> Result<(), ScenarioError> {
        let g = &self.terrain.generator;
        let (l, d) = (&self.learning, &self.decision);
        // Each a value in 0..=hi, checked in this order (the first wrong
        // one is named); counts are exact in f64 and print as integers.
        for (field, v, hi) in [
            ("learning.alpha", l.alpha, 1.0),
            ("learning.beta", l.beta, 1.0),
            ("learning.violation_weight", l.violation_weight, 100.0),
            ("learning.map_weight", l.map_weight, 10.0),
            ("learning.veto", l.veto, 100.0),
            (
                "decision.clutter_threshold",
                f64::from(d.clutter_threshold),
                225.0,
            ),
            ("decision.wetting_cells", f64::from(d.wetting_cells), 80.0),
            ("decision.high_delay", d.high_delay, 10.0),
            ("decision.route_bonus", d.route_bonus, 1.0),
            (
                "decision.route_penalty",
                f64::from(d.route_penalty),
                10_000.0,
            ),
            ("decision.route_exponent", f64::from(d.route_exponent), 8.0),
            (
                "terrain.generator.clear_radius",
                f64::from(g.clear_radius),
                50.0,
            ),
        ] {
            if !(0.0..=hi).contains(&v) {
                return bad(
                    file,
                    field,
                    format!("{v} is out of range, expected 0..={hi}"),
                );
            }
        }
        Ok(())
    }

    /// The agents: the mode's roles, and start and destination on the grid.
    fn check_agents(&self, file: &str) -> Result<(), ScenarioError> {
        let t = &self.terrain;
        self.game_agents()
            .map_err(|(field, message)| ScenarioError::Invalid {
                file: file.to_string(),
                field,
                message,
            })?;
        for (role, spec) in [
            ("rover", self.agents.rover),
            ("evader", self.agents.evader),
            ("pursuer", self.agents.pursuer),
        ] {
            let Some(spec) = spec else { continue };
            for (what, c) in [("start", spec.start), ("destination", spec.destination)] {
                if let Some(c) = c
                    && (c.x < 0 || c.y < 0 || c.x as u32 >= t.width || c.y as u32 >= t.height)
                {
                    return bad(
                        file,
                        &format!("agents.{role}.{what}"),
                        format!("{c} is off the {} x {} grid", t.width, t.height),
                    );
                }
            }
        }
        Ok(())
    }
}

/// A check's failure: `field` of `file` is wrong, for `message`.
fn bad(file: &str, field: &str, message: String) -> Result<(), ScenarioError> {
    Err(ScenarioError::Invalid {
        file: file.to_string(),
        field: field.to_string(),
        message,
    })
}
