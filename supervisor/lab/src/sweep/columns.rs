//! The CSV's columns, and a game's result as a row in them.

use super::{Game, Sweep};
use peg_game::result::{AgentResult, GameResult, PlanRecord};

impl Sweep {
    /// The parameter columns of the CSV: every swept key but `mode`, which
    /// has its own column.
    fn param_columns(&self) -> impl Iterator<Item = (usize, &String)> {
        self.params.iter().enumerate().filter(|(_, p)| *p != "mode")
    }

    /// The CSV header: `key`, the parameters, `seed`, (`run`,) `mode`, then
    /// the result fields.
    pub fn header(&self) -> Vec<String> {
        self.header_with(AGENT_FIELDS.len())
    }

    /// The header of the same sweep as peg wrote it before the reference
    /// columns (the first [`LEGACY_AGENT_FIELDS`] agent fields): such a
    /// file resumes with rows in its own columns ([`Sweep::row_in`]).
    pub fn legacy_header(&self) -> Vec<String> {
        self.header_with(LEGACY_AGENT_FIELDS)
    }

    fn header_with(&self, agent_fields: usize) -> Vec<String> {
        let mut h = vec!["key".to_string()];
        h.extend(self.param_columns().map(|(_, p)| p.clone()));
        h.push("seed".into());
        if self.runs.is_some() {
            h.push("run".into());
        }
        h.push("mode".into());
        h.push("outcome".into());
        h.push("ticks".into());
        for r in &self.roles {
            for f in &AGENT_FIELDS[..agent_fields] {
                h.push(format!("{}.{f}", r.name()));
            }
        }
        h.push("capture_tick".into());
        h.push("trajectory_hash".into());
        h
    }

    /// The CSV row of run `run` (0-based) of game `g`.
    pub fn row(&self, g: &Game, run: usize, r: &GameResult) -> Vec<String> {
        let p = &self.points[g.point];
        let mut row = vec![g.keys.get(run).cloned().unwrap_or_default()];
        row.extend(self.param_columns().map(|(i, _)| p.cells[i].clone()));
        row.push(g.seed.to_string());
        if self.runs.is_some() {
            row.push((run + 1).to_string());
        }
        row.push(r.mode.clone());
        row.push(r.outcome.name().to_string());
        row.push(r.ticks.to_string());
        for role in &self.roles {
            let plan = r.reference.as_ref().and_then(|p| p.get(*role));
            match r.agents.get(*role) {
                Some(a) => row.extend(agent_cells(a, plan)),
                None => row.extend(AGENT_FIELDS.iter().map(|_| String::new())),
            }
        }
        row.push(r.capture.map(|c| c.tick.to_string()).unwrap_or_default());
        row.push(r.trajectory_hash.clone());
        row
    }

    /// [`Sweep::row`] in the columns of `header` (this sweep's
    /// [`Sweep::header`] or [`Sweep::legacy_header`]), picked by name.
    pub fn row_in(&self, header: &[String], g: &Game, run: usize, r: &GameResult) -> Vec<String> {
        let full = self.row(g, run, r);
        let names = self.header();
        if names == header {
            return full;
        }
        header
            .iter()
            .map(|h| {
                names
                    .iter()
                    .position(|n| n == h)
                    .map(|i| full[i].clone())
                    .unwrap_or_default()
            })
            .collect()
    }
}

/// The per-agent result fields, in CSV order (CONTRACT, "Result object"),
/// then the referee's reference violations and the full-knowledge
/// reference paths (`docs/plan.md`; empty for an agent without a
/// destination or when the destination is unreachable).
pub const AGENT_FIELDS: [&str; 18] = [
    "path_length",
    "euclidean_length",
    "violations",
    "reached",
    "restarts",
    "missed_deadlines",
    "rejected_moves",
    "decision_us.p50",
    "decision_us.p90",
    "decision_us.p99",
    "decision_us.max",
    "reference_violations",
    "chosen_violations",
    "forced_violations",
    "shortest_moves",
    "shortest_ticks",
    "safest_moves",
    "safest_violations",
];

/// How many of [`AGENT_FIELDS`] the CSVs of peg before the reference
/// columns had: their files resume without them (see [`Sweep::legacy_header`]).
pub const LEGACY_AGENT_FIELDS: usize = 11;

fn agent_cells(a: &AgentResult, plan: Option<&PlanRecord>) -> [String; 18] {
    let opt = |v: Option<u32>| v.map(|v| v.to_string()).unwrap_or_default();
    let shortest = plan.and_then(|p| p.shortest);
    let safest = plan.and_then(|p| p.safest);
    let rv = a.reference_violations;
    [
        a.path_length.to_string(),
        a.euclidean_length.to_string(),
        a.violations.to_string(),
        a.reached.to_string(),
        a.restarts.to_string(),
        a.missed_deadlines.to_string(),
        a.rejected_moves.to_string(),
        a.decision_us.p50.to_string(),
        a.decision_us.p90.to_string(),
        a.decision_us.p99.to_string(),
        a.decision_us.max.to_string(),
        rv.total.to_string(),
        rv.chosen.to_string(),
        rv.forced.to_string(),
        opt(shortest.map(|p| p.moves)),
        opt(shortest.map(|p| p.ticks)),
        opt(safest.map(|p| p.moves)),
        opt(safest.map(|p| p.violations)),
    ]
}
