//! Reading a sweep file: its TOML, runs and seeds, the checks of its keys,
//! and the expansion into points, each checked by the scenario parser
//! before any CSV is touched.

use super::assign::{Assignment, Assignments, KeyTable, cell, describe_assignments, line_of};
use super::base::Base;
use super::{MAX_GAMES, MAX_RUNS, Point, Sweep, SweepError, invalid, sha_hex};
use peg_world::Scenario;
use peg_world::scenario::AgentRole;
use serde::Deserialize;
use std::collections::HashSet;
use std::path::Path;
use toml::Spanned;

/// The sweep file as written (`docs/sweeps.md`).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSweep {
    scenario: Option<Spanned<String>>,
    preset: Option<Spanned<String>>,
    mode: Option<Spanned<toml::Value>>,
    seeds: Option<Spanned<toml::Value>>,
    runs: Option<Spanned<toml::Value>>,
    #[serde(default)]
    set: KeyTable,
    #[serde(default)]
    grid: KeyTable,
    #[serde(default)]
    list: Vec<KeyTable>,
}

/// Where the keys of a scenario table written at the top of a sweep file
/// (`[learning]`, `[decision]`: the commonest wrong turn, as a scenario
/// file has them there) go instead; `None` when the file has no such
/// table or is not TOML at all.
fn scenario_table_hint(text: &str) -> Option<String> {
    let table: toml::Table = toml::from_str(text).ok()?;
    let (name, inner) = table
        .iter()
        .find(|(k, v)| v.is_table() && !matches!(k.as_str(), "set" | "grid" | "seeds"))?;
    let key = inner.as_table()?.keys().next()?;
    Some(format!(
        "a scenario setting goes under [set] (one value) or [grid] (the values to sweep) \
         as a quoted dotted key, e.g. [set] \"{name}.{key}\" = ..."
    ))
}

/// `seeds` at `line`: a seed, a list of seeds or `{ from = A, to = B }`.
fn seeds_of(file: &str, line: usize, v: &toml::Value) -> Result<Vec<u64>, SweepError> {
    let seeds = match v {
        toml::Value::Integer(_) => vec![one_seed(file, line, v)?],
        toml::Value::Array(a) => {
            let mut seen = HashSet::new();
            let mut out = Vec::with_capacity(a.len());
            for x in a {
                let s = one_seed(file, line, x)?;
                if !seen.insert(s) {
                    return Err(invalid(
                        file,
                        line,
                        "seeds",
                        format!("seed {s} is listed twice"),
                    ));
                }
                out.push(s);
            }
            out
        }
        toml::Value::Table(t) => seed_range(file, line, t)?,
        _ => {
            return Err(invalid(
                file,
                line,
                "seeds",
                "expected a seed, a list of seeds or `{ from = A, to = B }`",
            ));
        }
    };
    if seeds.is_empty() {
        return Err(invalid(file, line, "seeds", "no seeds"));
    }
    Ok(seeds)
}

/// One seed of `seeds`: a whole number, 0 or more.
fn one_seed(file: &str, line: usize, v: &toml::Value) -> Result<u64, SweepError> {
    match v {
        toml::Value::Integer(i) if *i >= 0 => Ok(*i as u64),
        _ => Err(invalid(
            file,
            line,
            "seeds",
            format!("`{v}` is not a seed (a whole number, 0 or more)"),
        )),
    }
}

/// `seeds = { from = A, to = B }`: the seeds A to B.
fn seed_range(file: &str, line: usize, t: &toml::Table) -> Result<Vec<u64>, SweepError> {
    if let Some(k) = t.keys().find(|k| *k != "from" && *k != "to") {
        return Err(invalid(
            file,
            line,
            "seeds",
            format!("unknown key `{k}`, expected `from` and `to`"),
        ));
    }
    let get = |k: &str| -> Result<u64, SweepError> {
        t.get(k)
            .ok_or_else(|| invalid(file, line, "seeds", format!("`{k}` is missing")))
            .and_then(|v| one_seed(file, line, v))
    };
    let (from, to) = (get("from")?, get("to")?);
    if from > to {
        return Err(invalid(
            file,
            line,
            "seeds",
            format!("`from = {from}` is above `to = {to}`"),
        ));
    }
    if to - from >= MAX_GAMES as u64 {
        return Err(invalid(
            file,
            line,
            "seeds",
            format!("more than {MAX_GAMES} seeds"),
        ));
    }
    Ok((from..=to).collect())
}

impl Sweep {
    /// Reads and expands a sweep file. `dem` is `--dem FILE`, applied to
    /// every game as on the other commands.
    pub fn load(path: &Path, dem: Option<&Path>) -> Result<Sweep, SweepError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|source| SweepError::Io {
            file: file.clone(),
            source,
        })?;
        // Absolute, so that the scenario's paths and so the game keys do
        // not depend on the folder peg runs in.
        let dir = path
            .parent()
            .map(|p| {
                if p.as_os_str().is_empty() {
                    Path::new(".")
                } else {
                    p
                }
            })
            .unwrap_or(Path::new("."));
        let dir = std::fs::canonicalize(dir).unwrap_or_else(|_| dir.to_path_buf());
        let dem = dem.map(|d| std::fs::canonicalize(d).unwrap_or_else(|_| d.to_path_buf()));
        Sweep::parse(&text, &file, &dir, dem.as_deref())
    }

    /// Parses sweep text; `file` names it in messages and `dir` is the
    /// folder its relative paths are resolved against.
    pub fn parse(
        text: &str,
        file: &str,
        dir: &Path,
        dem: Option<&Path>,
    ) -> Result<Sweep, SweepError> {
        let raw: RawSweep = toml::from_str(text).map_err(|e| {
            let mut message = e.to_string().trim_end().to_string();
            if let Some(hint) = scenario_table_hint(text) {
                message = format!("{message}\n{hint}");
            }
            SweepError::Toml {
                file: file.to_string(),
                message,
            }
        })?;
        let base = Base::resolve(text, file, dir, raw.scenario.as_ref(), raw.preset.as_ref())?;
        let runs = runs_of(text, file, raw.runs.as_ref())?;
        let assigned =
            Assignments::read(text, file, raw.mode.as_ref(), raw.set, raw.grid, raw.list)?;
        let params = assigned.params();
        assigned.check(file, &params)?;
        let learn = runs.is_some();
        let base_scenario = base.with_fixed(file, &assigned.fixed, dem, learn)?;
        let seeds = match &raw.seeds {
            None => vec![base_scenario.seed],
            Some(s) => seeds_of(file, line_of(text, s.span().start), s.get_ref())?,
        };
        let base_digest = sha_hex(
            &Scenario {
                seed: 0,
                ..base_scenario
            }
            .to_toml(),
        );
        let expansion = Expansion {
            file,
            base: &base,
            dem,
            learn,
            params: &params,
        };
        let points = expansion.points(assigned, seeds.len())?;
        let roles = roles_of(&points);
        Ok(Sweep {
            file: file.to_string(),
            params,
            seeds,
            runs,
            points,
            roles,
            base_digest,
        })
    }
}

/// `runs = N`: a learning sweep's runs per game.
fn runs_of(
    text: &str,
    file: &str,
    runs: Option<&Spanned<toml::Value>>,
) -> Result<Option<u32>, SweepError> {
    let Some(r) = runs else {
        return Ok(None);
    };
    match r.get_ref() {
        toml::Value::Integer(n) if (1..=MAX_RUNS).contains(n) => Ok(Some(*n as u32)),
        v => Err(invalid(
            file,
            line_of(text, r.span().start),
            "runs",
            format!("`{v}`: expected a number of runs from 1 to {MAX_RUNS}"),
        )),
    }
}

/// What turning the assignments into points needs: every point's scenario
/// is parsed (and so checked) here, before any game is played.
struct Expansion<'a> {
    file: &'a str,
    base: &'a Base,
    dem: Option<&'a Path>,
    learn: bool,
    params: &'a [String],
}

impl Expansion<'_> {
    /// Every point: list entries (or one empty entry) times the grid, the
    /// first grid key outermost. A combination may come only once.
    fn points(&self, assigned: Assignments, seeds: usize) -> Result<Vec<Point>, SweepError> {
        let Assignments { fixed, grid, list } = assigned;
        let entries_or_one: Vec<Vec<Assignment>> = if list.is_empty() {
            vec![Vec::new()]
        } else {
            list
        };
        let grid_points = grid_points(self.file, &grid, entries_or_one.len(), seeds)?;
        let fixed: Vec<&Assignment> = fixed.iter().collect();
        let mut points: Vec<Point> = Vec::new();
        let mut canons = HashSet::new();
        for entry in &entries_or_one {
            for g in 0..grid_points {
                let mut swept: Vec<&Assignment> = entry.iter().collect();
                swept.extend(grid_pick(&grid, g));
                let point = self.point(&fixed, &swept)?;
                if !canons.insert(point.canon.clone()) {
                    let line = entry.first().map_or(1, |a| a.line);
                    return Err(invalid(
                        self.file,
                        line,
                        "list",
                        format!(
                            "the combination {} comes twice",
                            describe_assignments(&swept)
                        ),
                    ));
                }
                points.push(point);
            }
        }
        Ok(points)
    }

    /// The point of the fixed settings and then `swept`: its scenario,
    /// its CSV cells and the canonical text its game keys hash.
    fn point(&self, fixed: &[&Assignment], swept: &[&Assignment]) -> Result<Point, SweepError> {
        let scenario = self
            .base
            .with_swept(self.file, fixed, swept, self.dem, self.learn)?;
        let mut cells = vec![String::new(); self.params.len()];
        let mut canon = String::new();
        for p in self.params {
            if let Some(a) = swept.iter().find(|a| a.key == *p) {
                canon.push_str(&format!("{p}={}\n", a.value));
            }
        }
        for a in swept {
            if let Some(i) = self.params.iter().position(|p| *p == a.key) {
                cells[i] = cell(&a.value);
            }
        }
        Ok(Point {
            cells,
            canon,
            scenario,
        })
    }
}

/// How many points the grid has, refused when the sweep (times `entries`
/// list entries and `seeds` seeds) would have more than [`MAX_GAMES`] games.
fn grid_points(
    file: &str,
    grid: &[(String, Vec<Assignment>)],
    entries: usize,
    seeds: usize,
) -> Result<usize, SweepError> {
    let grid_points = grid.iter().try_fold(1usize, |n, (_, c)| {
        n.checked_mul(c.len()).filter(|n| *n <= MAX_GAMES)
    });
    grid_points
        .filter(|g| {
            g.checked_mul(entries)
                .and_then(|p| p.checked_mul(seeds))
                .is_some_and(|n| n <= MAX_GAMES)
        })
        .ok_or_else(|| SweepError::Game {
            file: file.to_string(),
            place: "the sweep".into(),
            message: format!("more than {MAX_GAMES} games"),
        })
}

/// The value of each grid key at grid point `g`, the first key outermost.
fn grid_pick(grid: &[(String, Vec<Assignment>)], g: usize) -> Vec<&Assignment> {
    let mut rest = g;
    let mut picks = vec![0usize; grid.len()];
    for (i, (_, col)) in grid.iter().enumerate().rev() {
        picks[i] = rest % col.len();
        rest /= col.len();
    }
    grid.iter()
        .zip(picks)
        .map(|((_, col), i)| &col[i])
        .collect()
}

/// The roles that play in some point, in role order.
fn roles_of(points: &[Point]) -> Vec<AgentRole> {
    let mut roles: Vec<AgentRole> = Vec::new();
    for p in points {
        for a in p.scenario.game_agents().unwrap_or_default() {
            if !roles.contains(&a.role) {
                roles.push(a.role);
            }
        }
    }
    roles.sort();
    roles
}
