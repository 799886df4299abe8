//! `peg fis export|eval` (CONTRACT, `docs/cli.md`: "peg fis"; SPEC §5.1).

use anyhow::{Context, anyhow, bail};
use peg_agent::fuzzy::{EvalOptions, Evaluator, Fis, NoFire, Sampling, parse_fis_bytes, systems};
use std::fmt::Write as _;
use std::path::PathBuf;
use std::process::ExitCode;

/// Fuzzy inference systems: export the built-in ones, evaluate a .fis file.
#[derive(Debug, clap::Args)]
pub struct FisArgs {
    #[command(subcommand)]
    command: FisCommand,
}

#[derive(Debug, clap::Subcommand)]
enum FisCommand {
    /// Write the five built-in systems as fis1.fis .. fis5.fis into DIR.
    Export {
        /// Output folder (created if missing).
        dir: PathBuf,
    },
    /// Evaluate a .fis file; prints one line of outputs per input row.
    Eval(EvalArgs),
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum Grid {
    /// MATLAB: linspace(lo, hi, N) with both ends (default N = 101).
    Matlab,
    /// fuzzylite: midpoint rule with N samples (default N = 100, as fuzzylite 6 imports a .fis).
    Midpoint,
}

#[derive(Debug, Clone, Copy, clap::ValueEnum)]
enum NoFireArg {
    /// The midpoint of the output range (MATLAB).
    Midpoint,
    /// nan (fuzzylite, Octave).
    Nan,
}

#[derive(Debug, clap::Args)]
struct EvalArgs {
    /// The .fis file.
    file: PathBuf,
    /// One row of inputs, space-separated: "v1 v2 ...".
    #[arg(
        long,
        allow_hyphen_values = true,
        conflicts_with = "inputs",
        required_unless_present = "inputs"
    )]
    input: Option<String>,
    /// A file with one row of inputs per line (a first line of names is skipped).
    /// Values outside an input's range are clamped to it (a warning says so);
    /// nan and inf are errors.
    #[arg(long)]
    inputs: Option<PathBuf>,
    /// Sample grid for defuzzification.
    #[arg(long, value_enum, default_value_t = Grid::Matlab)]
    grid: Grid,
    /// Number of sample points (default 101 for matlab, 100 for midpoint).
    #[arg(long, allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<usize>)]
    points: Option<usize>,
    /// Output value where no rule fired.
    #[arg(long, value_enum, default_value_t = NoFireArg::Midpoint)]
    no_fire: NoFireArg,
    /// Defuzzify this output on the circle (angles in degrees), as the agents do for goal-steer. Repeatable.
    #[arg(long)]
    circular: Vec<String>,
    /// Rules fire only with activation >= this (fuzzylite 6 uses 1e-6).
    #[arg(long, default_value_t = 0.0)]
    activation_threshold: f64,
}

/// Runs `peg fis ...`. Errors are bad input (exit 2, printed by main).
pub fn run(args: FisArgs) -> anyhow::Result<ExitCode> {
    match args.command {
        FisCommand::Export { dir } => export(&dir),
        FisCommand::Eval(a) => eval(&a),
    }
}

fn export(dir: &std::path::Path) -> anyhow::Result<ExitCode> {
    let texts: Vec<String> = (1..=5)
        .map(|n| {
            systems::generate(n)
                .to_fis_string()
                .map_err(|e| anyhow!("fis{n}: {e}"))
        })
        .collect::<anyhow::Result<_>>()?;
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    for (n, text) in (1..=5).zip(texts) {
        let p = dir.join(format!("fis{n}.fis"));
        std::fs::write(&p, text).with_context(|| format!("cannot write {}", p.display()))?;
    }
    Ok(ExitCode::SUCCESS)
}

fn parse_row(line: &str) -> Result<Vec<f64>, String> {
    line.split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .map(|t| {
            t.parse::<f64>()
                .map_err(|_| format!("'{t}' is not a number"))
        })
        .collect()
}

/// A line of names: every token is something other than a number.
fn is_names(line: &str) -> bool {
    line.split(|c: char| c.is_whitespace() || c == ',')
        .filter(|t| !t.is_empty())
        .all(|t| t.parse::<f64>().is_err())
}

/// MATLAB's rules for a row of inputs: NaN or infinite is an error; a value
/// outside its input's range is clamped to it, with a warning.
fn into_ranges(fis: &Fis, label: &str, row: &mut [f64]) -> anyhow::Result<()> {
    for (k, (x, var)) in row.iter_mut().zip(&fis.inputs).enumerate() {
        let [lo, hi] = var.range;
        let name = &var.name;
        if !x.is_finite() {
            bail!(
                "{label}: input {} `{name}` is {x}; expected a number in [{lo}, {hi}]",
                k + 1
            );
        }
        if *x < lo || *x > hi {
            let c = x.clamp(lo, hi);
            eprintln!(
                "warning: {label}: input {} `{name}` = {x} is outside its range \
                 [{lo}, {hi}]; clamped to {c}",
                k + 1
            );
            *x = c;
        }
    }
    Ok(())
}

fn fmt_value(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else {
        format!("{x}")
    }
}

fn eval(a: &EvalArgs) -> anyhow::Result<ExitCode> {
    let bytes =
        std::fs::read(&a.file).with_context(|| format!("cannot read {}", a.file.display()))?;
    let fis = parse_fis_bytes(&bytes).map_err(|e| anyhow!("{}: {e}", a.file.display()))?;
    let points = a.points.unwrap_or(match a.grid {
        Grid::Matlab => 101,
        Grid::Midpoint => 100,
    });
    let mut opts = EvalOptions {
        sampling: match a.grid {
            Grid::Matlab => Sampling::Matlab(points),
            Grid::Midpoint => Sampling::Midpoint(points),
        },
        no_fire: match a.no_fire {
            NoFireArg::Midpoint => NoFire::Midpoint,
            NoFireArg::Nan => NoFire::Nan,
        },
        activation_threshold: a.activation_threshold,
        circular: Vec::new(),
    };
    for name in &a.circular {
        let Some(i) = fis.output_index(name) else {
            let names: Vec<&str> = fis.outputs.iter().map(|v| v.name.as_str()).collect();
            bail!(
                "--circular {name}: no such output (outputs: {})",
                names.join(", ")
            );
        };
        opts = opts.with_circular(i);
    }
    let ev = Evaluator::new(&fis, opts).map_err(|e| anyhow!("{e}"))?;
    let n_in = fis.inputs.len();
    // Each row with where it came from, for messages.
    let mut rows: Vec<(String, Vec<f64>)> = Vec::new();
    if let Some(s) = &a.input {
        let row = parse_row(s).map_err(|m| anyhow!("--input: {m}"))?;
        if row.len() != n_in {
            bail!("--input: {} values for {n_in} inputs", row.len());
        }
        rows.push(("--input".into(), row));
    } else if let Some(p) = &a.inputs {
        let text =
            std::fs::read_to_string(p).with_context(|| format!("cannot read {}", p.display()))?;
        let mut first = true;
        for (i, line) in text.lines().enumerate() {
            if line.trim().is_empty() || line.trim_start().starts_with('#') {
                continue;
            }
            let label = format!("{}: line {}", p.display(), i + 1);
            // Only a first line of names (no token a number) is a header:
            // a first row with a typo is an error, not dropped.
            if std::mem::take(&mut first) && is_names(line) {
                continue;
            }
            match parse_row(line) {
                Ok(row) if row.len() == n_in => rows.push((label, row)),
                Ok(row) => bail!("{label}: {} values for {n_in} inputs", row.len()),
                Err(m) => bail!("{label}: {m}"),
            }
        }
    }
    let mut out = String::new();
    let mut y = vec![0.0; fis.outputs.len()];
    for (label, row) in &mut rows {
        into_ranges(&fis, label, row)?;
        let report = ev.evaluate(row, &mut y);
        if !report.all_fired() {
            let silent: Vec<&str> = (0..fis.outputs.len())
                .filter(|&o| !report.fired(o))
                .map(|o| fis.outputs[o].name.as_str())
                .collect();
            eprintln!(
                "warning: {label}: no rule fired for {}; printed {} (--no-fire)",
                silent.join(", "),
                match a.no_fire {
                    NoFireArg::Midpoint => "the midpoint of its range",
                    NoFireArg::Nan => "nan",
                }
            );
        }
        let v: Vec<String> = y.iter().map(|&x| fmt_value(x)).collect();
        let _ = writeln!(out, "{}", v.join(" "));
    }
    use std::io::Write as _;
    let mut stdout = std::io::stdout().lock();
    if stdout
        .write_all(out.as_bytes())
        .and_then(|_| stdout.flush())
        .is_err()
    {
        return Ok(ExitCode::from(1));
    }
    Ok(ExitCode::SUCCESS)
}
