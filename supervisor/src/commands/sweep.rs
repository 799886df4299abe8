//! `peg sweep SWEEP.toml --out FILE.csv [--jobs N] [--summary]`: many
//! in-process games over a grid of scenario settings and seeds, on every
//! core, one CSV row per game, resumable (CONTRACT "Commands";
//! `docs/sweeps.md`). The library part is `peg_supervisor::sweep`.
//!
//! Everything is checked before the results file is touched: the sweep
//! file, every game's scenario and every terrain, so bad input exits 2 and
//! leaves no file. Rows are appended whole and flushed one game at a time;
//! a run that is killed leaves at most a torn last line, which the next run
//! drops. `--summary` first plays the games still missing (none when the
//! file is complete; `--no-run` plays nothing), then summarises.

use anyhow::{Context, Result, bail};
use peg_supervisor::sweep::{self, CsvOut, Game, Summary, Sweep, SweepError};
use std::fmt::Write as _;
use std::io::IsTerminal as _;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

#[derive(Debug, clap::Args)]
pub struct SweepArgs {
    /// The sweep: a base scenario, seeds and a grid of scenario keys (see docs/sweeps.md).
    #[arg(value_name = "SWEEP.toml")]
    pub sweep: PathBuf,
    /// The results file, one row per game; games already in it are skipped.
    #[arg(long, value_name = "FILE.csv")]
    pub out: PathBuf,
    /// Games played at once, one per thread (default: the available cores).
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<usize>)]
    pub jobs: Option<usize>,
    /// Take the heights from a DEM file (.asc, .tif/.tiff, .png), for every game.
    #[arg(long, value_name = "FILE")]
    pub dem: Option<PathBuf>,
    /// Then print mean, sd and 95 % confidence interval per group, and write a chart.
    #[arg(long)]
    pub summary: bool,
    /// With --summary: group by these columns (default: every swept key, and `run`).
    #[arg(
        long,
        value_name = "COLUMN,...",
        value_delimiter = ',',
        requires = "summary"
    )]
    pub by: Vec<String>,
    /// With --summary: print the summary as JSON on stdout.
    #[arg(long, requires = "summary")]
    pub json: bool,
    /// With --summary: the chart (default: FILE.summary.png beside the CSV).
    #[arg(long, value_name = "FILE.png", requires = "summary")]
    pub chart: Option<PathBuf>,
    /// With --summary: summarise the rows already in the CSV, play nothing.
    #[arg(long, requires = "summary")]
    pub no_run: bool,
    /// Play only shard K of N (1-based), e.g. `--shard 2/4` on the second
    /// of four hosts: the games whose key modulo N is K - 1. The shards'
    /// CSVs concatenated are the whole sweep's (docs/scale-out.md).
    #[arg(long, value_name = "K/N", value_parser = parse_shard)]
    pub shard: Option<(u64, u64)>,
    /// Leave out the games whose terrain cannot be played (a start or
    /// destination cut off, say) instead of refusing the sweep: each is
    /// named on stderr, the others play. Useful over random terrains.
    #[arg(long)]
    pub skip_unplayable: bool,
    /// Join these results files (the shards' CSVs) into --out instead of
    /// playing: one row per game of this sweep, in the sweep's order, with
    /// the rows --out already holds; exit 1 while games are missing.
    #[arg(long, value_name = "PART.csv", num_args = 1.., conflicts_with_all = ["shard", "jobs", "no_run", "skip_unplayable"])]
    pub merge: Vec<PathBuf>,
    /// Where the games are played: in this process (the default), or
    /// `processes`: one world and agent processes per job, kept from game
    /// to game (docs/processes.md, "Processes that stay"); the same rows.
    #[arg(long, value_enum, default_value = "in-process")]
    pub layout: SweepLayout,
    /// With --layout processes: the transport between the processes.
    #[arg(long, value_enum, value_name = "TRANSPORT")]
    pub transport: Option<crate::commands::run::RunTransport>,
    /// With --layout processes: the per-turn decision deadline.
    #[arg(long, value_name = "N", default_value_t = 2000, allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u64>)]
    pub deadline_ms: u64,
    /// With --layout processes: the game id of the processes (job J's
    /// set K is `ID-J-K`; a fresh one when absent).
    #[arg(long, value_name = "ID")]
    pub game: Option<String>,
    #[command(flatten)]
    pub processes: crate::layout_args::LayoutArgs,
}

/// `--layout` of `peg sweep`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum SweepLayout {
    InProcess,
    Processes,
}

/// What makes each job's [`sweep::Layout`] (`--layout`): with
/// `processes`, job `j`'s processes take game ids `ID-j-SET`.
fn layout_maker(args: &SweepArgs) -> Result<impl Fn(usize) -> sweep::Layout + Sync + use<>> {
    let launch = match args.layout {
        SweepLayout::InProcess => None,
        SweepLayout::Processes => {
            peg_ipc::install_stop_signals();
            Some(args.processes.launch(
                &crate::layout_args::game_id(args.game.as_deref())?,
                std::time::Duration::from_millis(args.deadline_ms),
            )?)
        }
    };
    let transport = crate::layout_args::transport(args.transport);
    Ok(move |job: usize| match &launch {
        None => sweep::Layout::InProcess,
        Some(l) => sweep::Layout::Processes(peg_supervisor::processes::Processes::new(
            transport,
            peg_supervisor::processes::Launch {
                game: format!("{}-{job}", l.game),
                ..l.clone()
            },
        )),
    })
}

/// `K/N` with 1 <= K <= N.
fn parse_shard(s: &str) -> Result<(u64, u64), String> {
    let bad = || format!("`{s}`: expected K/N with 1 <= K <= N, e.g. 2/4");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let (k, n): (u64, u64) = (
        k.trim().parse().map_err(|_| bad())?,
        n.trim().parse().map_err(|_| bad())?,
    );
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok((k, n))
}

pub fn run(args: SweepArgs) -> Result<ExitCode> {
    let jobs = match args.jobs {
        Some(0) => bail!("--jobs: must be at least 1"),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    if args.deadline_ms == 0 {
        bail!("--deadline-ms: must be at least 1");
    }
    if (args.transport.is_some() || args.game.is_some()) && args.layout != SweepLayout::Processes {
        bail!("--transport and --game: name agent processes; give --layout processes too");
    }
    crate::layout_args::check_listen(&args.processes, args.transport, jobs)?;
    let new_layout = layout_maker(&args)?;
    let sweep = Sweep::load(&args.sweep, args.dem.as_deref())?;
    let mut header = sweep.header();
    let mut games = sweep.games();
    if let Some((k, n)) = args.shard {
        games.retain(|g| g.in_shard(k, n));
    }
    if !args.merge.is_empty() {
        return merge(&sweep, &games, &args, &header);
    }
    let out_name = args.out.display().to_string();
    let existing = match sweep::read_csv(&args.out, &header) {
        Err(SweepError::Foreign { .. })
            if sweep::read_csv(&args.out, &sweep.legacy_header()).is_ok() =>
        {
            // Written by a peg without the reference columns: go on in
            // the file's own columns rather than refuse its rows.
            header = sweep.legacy_header();
            eprintln!(
                "note: {out_name}: written by an older peg without the reference columns \
                 (ROLE.reference_violations ... ROLE.safest_violations); its new rows leave \
                 them out too (write to a new file to get them)"
            );
            sweep::read_csv(&args.out, &header)?
        }
        r => r?,
    };
    if existing.torn {
        eprintln!(
            "note: {out_name}: dropped a torn last line (a run that was stopped); its game plays again"
        );
    }
    let pending: Vec<&Game> = games
        .iter()
        .filter(|g| g.keys.iter().any(|k| !existing.keys.contains(k)))
        .collect();
    let say = |s: &str| say(&args, s);

    let mut failed = 0usize;
    if args.no_run {
        if !existing.has_header {
            bail!("--no-run: {out_name} holds no results of this sweep yet");
        }
    } else if pending.is_empty() {
        say(&format!(
            "{}: all {} games already in {out_name}",
            sweep.file,
            games.len()
        ));
    } else {
        let total = games.len();
        failed = play(
            &sweep,
            &pending,
            total,
            jobs,
            args.skip_unplayable,
            &args.out,
            &header,
            &existing,
            &say,
            &new_layout,
        )?;
    }

    if args.summary {
        summary(&sweep, &games, &args, &header)?;
    }
    Ok(if failed > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// Plays `pending` on `jobs` threads, appending their rows; returns how
/// many games failed (reported on stderr, left out of the file).
#[allow(clippy::too_many_arguments)]
fn play(
    sweep: &Sweep,
    pending: &[&Game],
    total: usize,
    jobs: usize,
    skip_unplayable: bool,
    out: &Path,
    header: &[String],
    existing: &sweep::Existing,
    say: &dyn Fn(&str),
    new_layout: &(dyn Fn(usize) -> sweep::Layout + Sync),
) -> Result<usize> {
    // The games of this run: the whole sweep, or the shard's.
    let before = total - pending.len();
    let started = Instant::now();
    // Every terrain is built (and so checked) before the file is touched.
    let terrains = sweep.prepare_terrains(pending, jobs, skip_unplayable)?;
    let (skipped, pending): (Vec<&Game>, Vec<&Game>) = pending
        .iter()
        .partition(|g| terrains.refusal(sweep, g).is_some());
    for g in &skipped {
        eprintln!(
            "skipped: {}: {}: {}",
            sweep.file,
            sweep.describe(g),
            terrains.refusal(sweep, g).unwrap_or_default()
        );
    }
    let pending = &pending[..];
    let mut csv = CsvOut::open(out, header, existing)?;
    let bar = if std::io::stderr().is_terminal() {
        let b = indicatif::ProgressBar::new(pending.len() as u64);
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{bar:30} {pos}/{len} games  {per_sec}  ETA {eta}  [{elapsed_precise}]",
        ) {
            b.set_style(style);
        }
        b
    } else {
        indicatif::ProgressBar::hidden()
    };
    let mut write_error: Option<SweepError> = None;
    let mut failures: Vec<SweepError> = Vec::new();
    let mut played = 0usize;
    sweep::run_parallel_with(
        pending,
        jobs,
        new_layout,
        |layout, g| sweep.play(g, &terrains, layout),
        |i, r| {
            let g = pending[i];
            match r {
                Ok(results) => {
                    let rows: Vec<Vec<String>> = results
                        .iter()
                        .enumerate()
                        .filter(|(run, _)| {
                            g.keys.get(*run).is_some_and(|k| !existing.keys.contains(k))
                        })
                        .map(|(run, res)| sweep.row_in(header, g, run, res))
                        .collect();
                    if let Err(e) = csv.append(&rows) {
                        write_error = Some(e);
                        return false;
                    }
                    played += 1;
                }
                Err(e) => {
                    bar.suspend(|| eprintln!("error: {e}"));
                    failures.push(e);
                }
            }
            bar.inc(1);
            true
        },
    );
    bar.finish_and_clear();
    if let Some(e) = write_error {
        return Err(e.into());
    }
    csv.sync()?;
    let secs = started.elapsed().as_secs_f64();
    let mut line = format!(
        "{}: {total} games, {before} already in {}; played {played} in {secs:.1} s ({:.2} games/s, {jobs} job{})",
        sweep.file,
        out.display(),
        played as f64 / secs.max(1e-9),
        if jobs == 1 { "" } else { "s" }
    );
    if !skipped.is_empty() {
        let _ = write!(line, ", {} skipped (unplayable terrain)", skipped.len());
    }
    if terrains.shared() > 0 {
        let _ = write!(
            line,
            ", {} shared terrain{}",
            terrains.shared(),
            plural(terrains.shared())
        );
    }
    say(&line);
    if !failures.is_empty() {
        eprintln!(
            "{} game{} failed and {} not in {}; running the sweep again retries them",
            failures.len(),
            plural(failures.len()),
            if failures.len() == 1 { "is" } else { "are" },
            out.display()
        );
    }
    Ok(failures.len())
}

/// The index of the `trajectory_hash` column.
fn hash_column(header: &[String]) -> Option<usize> {
    header.iter().position(|h| h == "trajectory_hash")
}

/// `--merge`: the rows of `--out` and of every part, one per game of the
/// sweep, written over `--out` at once (a temporary file renamed), then
/// the summary when asked for. Exit 1 while games are missing.
fn merge(sweep: &Sweep, games: &[Game], args: &SweepArgs, header: &[String]) -> Result<ExitCode> {
    let out_name = args.out.display().to_string();
    // Not while a `peg sweep` appends to --out (its lock is the same one),
    // from before --out is read to after it is replaced.
    let _lock = sweep::lock_results_file(&args.out)?;
    let mut files: Vec<(String, sweep::Existing)> = Vec::new();
    for part in &args.merge {
        let name = part.display().to_string();
        if !part.is_file() {
            bail!("--merge {name}: no such results file");
        }
        files.push((name, sweep::read_csv(part, header)?));
    }
    // --out's own rows count too: merging into a file never loses rows.
    files.push((out_name.clone(), sweep::read_csv(&args.out, header)?));
    for (name, ex) in &files {
        if ex.torn {
            eprintln!("note: {name}: dropped a torn last line (a run that was stopped)");
        }
    }
    let merged = sweep::in_sweep_order(
        games,
        files
            .iter()
            .flat_map(|(name, ex)| ex.rows.iter().map(move |r| (name.as_str(), r))),
        hash_column(header),
    )?;
    let mut rows: Vec<Vec<String>> = vec![header.to_vec()];
    rows.extend(
        merged
            .rows
            .iter()
            .map(|r| r.iter().map(str::to_string).collect()),
    );
    let (dir, name) = split_path(&args.out)?;
    crate::output::write_all_atomically(&dir, &[(&name, &sweep::encode_rows(&rows))])?;
    let total: usize = games.iter().map(|g| g.keys.len()).sum();
    let mut line = format!(
        "{}: merged {} file{} into {out_name}: {} of {total} rows",
        sweep.file,
        args.merge.len(),
        plural(args.merge.len()),
        merged.rows.len()
    );
    if merged.duplicates > 0 {
        let _ = write!(
            line,
            ", {} duplicate{} dropped",
            merged.duplicates,
            plural(merged.duplicates)
        );
    }
    if merged.foreign > 0 {
        let _ = write!(
            line,
            ", {} row{} of games not in this sweep left out",
            merged.foreign,
            plural(merged.foreign)
        );
    }
    say(args, &line);
    if merged.missing > 0 {
        eprintln!(
            "{out_name}: {} row{} of this sweep missing (a shard not finished, or not merged); `peg sweep {} --out {out_name}` plays them",
            merged.missing,
            plural(merged.missing),
            args.sweep.display()
        );
    }
    if args.summary {
        summary(sweep, games, args, header)?;
    }
    Ok(if merged.missing > 0 {
        ExitCode::from(1)
    } else {
        ExitCode::SUCCESS
    })
}

/// A line of the run's report: on stdout, or on stderr with `--json`
/// (stdout is then the summary alone).
fn say(args: &SweepArgs, s: &str) {
    if args.json {
        eprintln!("{s}");
    } else {
        println!("{s}");
    }
}

fn plural(n: usize) -> &'static str {
    if n == 1 { "" } else { "s" }
}

/// `--summary`: the rows of this sweep's games, grouped, as a table (or
/// JSON) and a chart.
fn summary(sweep: &Sweep, games: &[Game], args: &SweepArgs, header: &[String]) -> Result<()> {
    let out_name = args.out.display().to_string();
    let ex = sweep::read_csv(&args.out, header)?;
    // Rows in the sweep's own order (the file is in completion order), one per key.
    let merged = sweep::in_sweep_order(
        games,
        ex.rows.iter().map(|r| (out_name.as_str(), r)),
        hash_column(header),
    )?;
    if merged.foreign > 0 {
        eprintln!(
            "note: {out_name}: {} row{} of games not in this sweep{} (another grid, or a changed base scenario?) left out of the summary",
            merged.foreign,
            plural(merged.foreign),
            if args.shard.is_some() {
                " or not in this shard"
            } else {
                ""
            }
        );
    }
    let rows = merged.rows;
    let by: Vec<String> = if args.by.is_empty() {
        let mut by: Vec<String> = sweep.params.clone();
        if sweep.runs.is_some() {
            by.push("run".into());
        }
        by
    } else {
        args.by.clone()
    };
    let s = sweep::summarise(header, &rows, &by)?;
    let chart_path = args.chart.clone().unwrap_or_else(|| {
        let stem = args
            .out
            .file_stem()
            .map_or_else(|| "sweep".into(), |s| s.to_string_lossy().into_owned());
        args.out.with_file_name(format!("{stem}.summary.png"))
    });
    let png = peg_viz::encode_png(&chart(sweep, &s, rows.len()))?;
    let (dir, name) = split_path(&chart_path)?;
    crate::output::write_all_atomically(&dir, &[(&name, &png)])?;
    if args.json {
        println!("{}", serde_json::to_string_pretty(&s)?);
        eprintln!("wrote {}", chart_path.display());
    } else {
        print!("{}", table(sweep, &s, rows.len()));
        println!("wrote {}", chart_path.display());
    }
    Ok(())
}

fn split_path(p: &Path) -> Result<(PathBuf, String)> {
    let name = p
        .file_name()
        .with_context(|| format!("--chart {}: not a file name", p.display()))?
        .to_string_lossy()
        .into_owned();
    let dir = p
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
    Ok((dir, name))
}

fn group_label(by: &[String], values: &[String]) -> String {
    if by.is_empty() {
        return "all games".into();
    }
    by.iter()
        .zip(values)
        .map(|(k, v)| format!("{k}={}", if v.is_empty() { "(base)" } else { v }))
        .collect::<Vec<_>>()
        .join(", ")
}

fn num(v: Option<f64>) -> String {
    v.map_or_else(|| "-".into(), |x| format!("{x:.3}"))
}

fn interval(ci: Option<[f64; 2]>) -> String {
    ci.map_or_else(|| "-".into(), |[a, b]| format!("[{a:.3}, {b:.3}]"))
}

/// The summary as text: one block per group, a line per result column.
fn table(sweep: &Sweep, s: &Summary, rows: usize) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{}: {rows} rows in {} group{}{}; mean, sd and 95 % CI (Student t); rates with Wilson 95 % CI",
        sweep.file,
        s.groups.len(),
        plural(s.groups.len()),
        if s.by.is_empty() {
            String::new()
        } else {
            format!(" by {}", s.by.join(", "))
        }
    );
    for g in &s.groups {
        let _ = writeln!(out, "\n{} ({} rows)", group_label(&s.by, &g.values), g.n);
        let _ = writeln!(
            out,
            "  {:<28} {:>5} {:>12} {:>12}  95 % CI",
            "column", "n", "mean", "sd"
        );
        for r in &g.rates {
            let _ = writeln!(
                out,
                "  {:<28} {:>5} {:>12} {:>12}  {}",
                r.column,
                r.n,
                num(r.rate),
                format!("({} of {})", r.k, r.n),
                interval(r.ci95)
            );
        }
        for st in &g.stats {
            let _ = writeln!(
                out,
                "  {:<28} {:>5} {:>12} {:>12}  {}",
                st.column,
                st.n,
                num(st.mean),
                num(st.sd),
                interval(st.ci95)
            );
        }
    }
    out
}

/// The chart: capture and arrival rates, ticks, and each agent's path
/// length and violations, one row per group with its 95 % interval.
fn chart(sweep: &Sweep, s: &Summary, rows: usize) -> image::RgbImage {
    use peg_viz::chart::{IntervalPanel, IntervalRow};
    let mut panels = Vec::new();
    let label = |g: &sweep::GroupSummary| {
        if s.by.is_empty() {
            "all games".to_string()
        } else {
            g.values
                .iter()
                .map(|v| if v.is_empty() { "(base)" } else { v.as_str() })
                .collect::<Vec<_>>()
                .join(", ")
        }
    };
    let pursuit = sweep
        .roles
        .contains(&peg_world::scenario::AgentRole::Pursuer);
    let mut rates = vec![("outcome=reached", "arrival rate (outcome reached)")];
    if pursuit {
        rates.insert(0, ("outcome=captured", "capture rate"));
    }
    // One row per group: its mean (or rate) and 95 % interval, NaN where absent.
    type Estimate = (Option<f64>, Option<[f64; 2]>);
    let group_rows = |value: &dyn Fn(&sweep::GroupSummary) -> Estimate| {
        s.groups
            .iter()
            .map(|g| {
                let (mean, ci) = value(g);
                IntervalRow {
                    label: label(g),
                    mean: mean.unwrap_or(f64::NAN),
                    lo: ci.map_or(f64::NAN, |c| c[0]),
                    hi: ci.map_or(f64::NAN, |c| c[1]),
                }
            })
            .collect()
    };
    for (col, title) in rates {
        panels.push(IntervalPanel {
            title: title.into(),
            range: Some((0.0, 1.0)),
            rows: group_rows(&|g| {
                let r = g.rate(col);
                (r.and_then(|r| r.rate), r.and_then(|r| r.ci95))
            }),
        });
    }
    let mut stats = vec![("ticks".to_string(), "ticks".to_string())];
    for r in &sweep.roles {
        stats.push((
            format!("{}.path_length", r.name()),
            format!("{} path length (moves)", r.name()),
        ));
        stats.push((
            format!("{}.violations", r.name()),
            format!("{} violations", r.name()),
        ));
    }
    for (col, title) in stats {
        panels.push(IntervalPanel {
            title,
            range: None,
            rows: group_rows(&|g| {
                let st = g.stat(&col);
                (st.and_then(|s| s.mean), st.and_then(|s| s.ci95))
            }),
        });
    }
    let by = if s.by.is_empty() {
        "all games in one group".to_string()
    } else {
        format!("groups by {}", s.by.join(", "))
    };
    peg_viz::chart::interval_chart(
        &format!("{}: {rows} rows, {} groups", sweep.file, s.groups.len()),
        &format!("{by}; dots are means (rates), bars 95 % intervals (Student t; Wilson)"),
        &panels,
    )
}
