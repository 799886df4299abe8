//! `peg learn`: the same game run after run, each run starting from the
//! values the previous one saved (thesis runs 1..N; CONTRACT "Commands").
//!
//! `--seeds K` repeats the whole sequence for K consecutive seeds, each
//! from new values, and summarises every run index over the seeds (mean
//! and 95 % confidence interval): the learning effect measured, not one
//! anecdote.

use crate::scenario_args::ScenarioArgs;
use anyhow::{Result, bail};
use peg_supervisor::game::GameOptions;
use peg_supervisor::learning;
use peg_supervisor::processes::{Layout, ProcessError, Processes};
use peg_supervisor::result::GameResult;
use peg_world::Mode;
use peg_world::scenario::AgentRole;
use serde::Serialize;
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct LearnArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// How many runs of the game (run 1 starts from the saved or new values).
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u32>)]
    pub runs: u32,
    /// Load the learners' values from DIR first and save them after every run.
    #[arg(long, value_name = "DIR", conflicts_with = "seeds")]
    pub values: Option<PathBuf>,
    /// With --values: ignore saved values and start from new ones.
    #[arg(long, requires = "values")]
    pub fresh: bool,
    /// Repeat the runs for this many consecutive seeds (from --seed, or the
    /// scenario's), each from new values, and summarise each run index.
    #[arg(long, value_name = "K", default_value_t = 1, allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u32>)]
    pub seeds: u32,
    /// Print `{"runs": [RESULT, ...]}` (with --seeds > 1 also `"summary"`).
    #[arg(long)]
    pub json: bool,
    /// Write DIR/learn.png: path length and violations per run, one line
    /// per agent (with --seeds > 1, the means over the seeds).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Run every agent inside this process (default: one process per
    /// role, kept from run to run and seed to seed, with the same results
    /// and value files; docs/processes.md, "Processes that stay").
    #[arg(long)]
    pub in_process: bool,
    #[command(flatten)]
    pub layout: crate::layout_args::LayoutArgs,
    /// The transport between the processes: iceoryx2 shared memory (the
    /// default) or Unix domain sockets.
    #[arg(
        long,
        value_enum,
        value_name = "TRANSPORT",
        conflicts_with = "in_process"
    )]
    pub transport: Option<crate::commands::run::RunTransport>,
    /// Per-turn decision deadline of the agent processes.
    #[arg(long, value_name = "N", default_value_t = 2000, allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u64>)]
    pub deadline_ms: u64,
    /// The agent processes' game id (their set K is `ID-K`; a fresh one
    /// when absent).
    #[arg(long, value_name = "ID", conflicts_with = "in_process")]
    pub game: Option<String>,
}

/// Mean and 95 % confidence half-width of one quantity at one run index.
#[derive(Debug, Clone, Serialize)]
pub struct Estimate {
    pub mean: f64,
    pub ci95: f64,
}

#[derive(Debug, Clone, Serialize)]
pub struct RunSummary {
    pub run: u32,
    pub role: AgentRole,
    pub path_length: Estimate,
    pub violations: Estimate,
}

pub fn run(args: LearnArgs) -> Result<ExitCode> {
    if args.runs == 0 {
        bail!("--runs: must be at least 1");
    }
    if args.seeds == 0 {
        bail!("--seeds: must be at least 1");
    }
    let r = args.scenario.resolve(None)?;
    let mut scenario = r.scenario;
    // Learning is the point of this command: a scenario of a plain mode
    // learns in its learning counterpart.
    scenario.mode = match scenario.mode {
        Mode::Single | Mode::SingleLearn => Mode::SingleLearn,
        Mode::Pe | Mode::PeLearn => Mode::PeLearn,
    };
    if args.scenario.print_scenario {
        print!("{}", scenario.to_toml());
        return Ok(ExitCode::SUCCESS);
    }
    if args.deadline_ms == 0 {
        bail!("--deadline-ms: must be at least 1");
    }
    // Bad input exits 2 before any process starts: the first seed's
    // terrain, positions and fuzzy systems.
    let first = peg_world::build_terrain(&scenario, &r.label)?;
    peg_supervisor::InProcess::new(&scenario, first.view(), &r.label)?;
    drop(first);
    let mut games = layout(&args)?;
    let mut results: Vec<GameResult> = Vec::new();
    for k in 0..u64::from(args.seeds) {
        let s = peg_world::Scenario {
            seed: scenario.seed + k,
            ..scenario.clone()
        };
        let terrain = peg_world::build_terrain(&s, &r.label)?;
        let digest = terrain.view().digest();
        let mut learners = match &args.values {
            Some(dir) => learning::load(&s, &digest, dir, args.fresh)?,
            None => Vec::new(),
        };
        for _ in 0..args.runs {
            let opts = GameOptions {
                learners,
                ..GameOptions::default()
            };
            let report = match games.play(&s, &terrain, &r.label, &opts) {
                Ok(report) => report,
                Err(ProcessError::Interrupted) => {
                    eprintln!("peg: interrupted; the agent processes were stopped");
                    return Ok(ExitCode::from(130));
                }
                // In process the error is the game's own (its exit code
                // is the in-process one).
                Err(ProcessError::Game(e)) if matches!(games, Layout::InProcess) => {
                    return Err(e.into());
                }
                Err(e) => return Err(e.into()),
            };
            if let Some(dir) = &args.values {
                learning::save(&s, &digest, dir, &report.learners)?;
            }
            learners = report.learners;
            results.push(report.result);
        }
    }
    games.shutdown();
    let summary = (args.seeds > 1).then(|| summarise(&results, args.runs));
    if let Some(dir) = &args.out {
        let png = peg_viz::encode_png(&chart(&r.label, &scenario, &results, summary.as_deref()))?;
        crate::output::write_all_atomically(dir, &[("learn.png", &png)])?;
        eprintln!("wrote {}", dir.join("learn.png").display());
    }
    if args.json {
        #[derive(Serialize)]
        struct Out<'a> {
            runs: &'a [GameResult],
            #[serde(skip_serializing_if = "Option::is_none")]
            summary: Option<&'a [RunSummary]>,
        }
        let out = Out {
            runs: &results,
            summary: summary.as_deref(),
        };
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print!(
            "{}",
            table(&r.label, &scenario, &results, args.runs, summary.as_deref())
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Where the runs are played (`--in-process`, else one set of agent
/// processes kept from run to run).
fn layout(args: &LearnArgs) -> Result<Layout> {
    if args.in_process {
        return Ok(Layout::InProcess);
    }
    crate::layout_args::check_listen(&args.layout, args.transport, 1)?;
    peg_ipc::install_stop_signals();
    let launch = args.layout.launch(
        &crate::layout_args::game_id(args.game.as_deref())?,
        std::time::Duration::from_millis(args.deadline_ms),
    )?;
    Ok(Layout::Processes(Processes::new(
        crate::layout_args::transport(args.transport),
        launch,
    )))
}

/// Thesis tables 23-25: path length and violations per agent per run.
fn table(
    label: &str,
    s: &peg_world::Scenario,
    results: &[GameResult],
    runs: u32,
    summary: Option<&[RunSummary]>,
) -> String {
    let mut out = String::new();
    let _ = writeln!(out, "{label}: mode {}, {runs} runs", s.mode.name());
    if let Some(summary) = summary {
        let seeds = results.len() as u32 / runs;
        let _ = writeln!(
            out,
            "mean and 95 % confidence interval over {seeds} seeds (from seed {})",
            s.seed
        );
        let _ = writeln!(
            out,
            "{:>4}  {:<8} {:>18} {:>18}",
            "run", "agent", "path length", "violations"
        );
        for row in summary {
            let _ = writeln!(
                out,
                "{:>4}  {:<8} {:>10.1} ± {:<5.1} {:>10.1} ± {:<5.1}",
                row.run,
                row.role.name(),
                row.path_length.mean,
                row.path_length.ci95,
                row.violations.mean,
                row.violations.ci95
            );
        }
        return out;
    }
    let _ = writeln!(
        out,
        "{:>4}  {:<9} {:>6}  {:<8} {:>6} {:>10}",
        "run", "outcome", "ticks", "agent", "path", "violations"
    );
    for (i, res) in results.iter().enumerate() {
        for (j, (role, a)) in res.agents.iter().enumerate() {
            let (run, outcome, ticks) = if j == 0 {
                (
                    (i + 1).to_string(),
                    res.outcome.name().to_string(),
                    res.ticks.to_string(),
                )
            } else {
                (String::new(), String::new(), String::new())
            };
            let _ = writeln!(
                out,
                "{run:>4}  {outcome:<9} {ticks:>6}  {:<8} {:>6} {:>10}",
                role.name(),
                a.path_length,
                a.violations
            );
        }
    }
    out
}

/// `learn.png`: the table as a chart (the summary's means with --seeds > 1).
fn chart(
    label: &str,
    s: &peg_world::Scenario,
    results: &[GameResult],
    summary: Option<&[RunSummary]>,
) -> image::RgbImage {
    use peg_viz::chart::RunPoint;
    let points: Vec<RunPoint> = match summary {
        Some(rows) => rows
            .iter()
            .map(|r| RunPoint {
                run: r.run,
                role: r.role.name().to_string(),
                path_length: r.path_length.mean,
                violations: r.violations.mean,
            })
            .collect(),
        None => results
            .iter()
            .enumerate()
            .flat_map(|(i, res)| {
                res.agents.iter().map(move |(role, a)| RunPoint {
                    run: i as u32 + 1,
                    role: role.name().to_string(),
                    path_length: f64::from(a.path_length),
                    violations: f64::from(a.violations),
                })
            })
            .collect(),
    };
    let what = if summary.is_some() {
        let runs = points.iter().map(|p| p.run).max().unwrap_or(1).max(1);
        format!(", means over {} seeds", results.len() / runs as usize)
    } else {
        format!(", seed {}", s.seed)
    };
    peg_viz::chart::learn_chart(&format!("{label}: {}{what}", s.mode.name()), &points)
}

/// Per run index and agent: mean and 95 % CI (Student's t) over the seeds.
fn summarise(results: &[GameResult], runs: u32) -> Vec<RunSummary> {
    let mut rows = Vec::new();
    for run in 0..runs as usize {
        let at_run: Vec<&GameResult> = results.iter().skip(run).step_by(runs as usize).collect();
        let Some(first) = at_run.first() else {
            continue;
        };
        for (role, _) in first.agents.iter() {
            let pick = |f: &dyn Fn(&peg_supervisor::result::AgentResult) -> f64| -> Estimate {
                let xs: Vec<f64> = at_run
                    .iter()
                    .filter_map(|r| r.agents.get(role))
                    .map(f)
                    .collect();
                estimate(&xs)
            };
            rows.push(RunSummary {
                run: run as u32 + 1,
                role,
                path_length: pick(&|a| f64::from(a.path_length)),
                violations: pick(&|a| f64::from(a.violations)),
            });
        }
    }
    rows
}

fn estimate(xs: &[f64]) -> Estimate {
    let n = xs.len();
    let mean = xs.iter().sum::<f64>() / n.max(1) as f64;
    if n < 2 {
        return Estimate {
            mean,
            ci95: f64::NAN,
        };
    }
    let var = xs.iter().map(|x| (x - mean) * (x - mean)).sum::<f64>() / (n - 1) as f64;
    Estimate {
        mean,
        ci95: peg_supervisor::stats::t95(n - 1) * (var / n as f64).sqrt(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn estimates_use_student_t() {
        let e = estimate(&[1.0, 2.0, 3.0]);
        assert_eq!(e.mean, 2.0);
        // sd 1, n 3, t(2) = 4.3027 (the one table of `peg_supervisor::stats`)
        assert!((e.ci95 - 4.3027 / 3f64.sqrt()).abs() < 1e-9);
        assert!(estimate(&[5.0]).ci95.is_nan());
    }
}
