//! `peg replay FILE.jsonl [--check] [--out DIR] [--mcap FILE.mcap]`
//! (CONTRACT, "Commands"; `docs/replay.md`): re-renders a recorded game,
//! checks it against a re-simulation, exports it as MCAP.
//!
//! Without any of `--check`, `--out` and `--mcap` the pictures go beside
//! the replay file. Bad files exit 2 naming the line; a check that finds a
//! difference exits 1 naming the tick.

use crate::output::write_all_atomically;
use anyhow::{Context, Result, bail};
use peg_supervisor::mcap_export;
use peg_supervisor::replay::{self, CheckError, Verdict};
use peg_viz::replay::{AnimOptions, distance_chart, game_gif, replay_map};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct ReplayArgs {
    /// The replay file (`replay.jsonl` of `peg run --out`).
    #[arg(value_name = "FILE.jsonl")]
    pub file: PathBuf,
    /// Play the game again from the header and exit 1 on the first tick that differs.
    #[arg(long)]
    pub check: bool,
    /// Write map.png, distance.png (pursuit games) and game.gif into DIR
    /// (default, when neither --check nor --mcap is given: the replay file's folder).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Export the game as an MCAP log (terrain grid, positions, tick records).
    #[arg(long, value_name = "FILE.mcap")]
    pub mcap: Option<PathBuf>,
    /// Ticks per frame of game.gif (default: chosen so that a game has at most 200 frames).
    #[arg(long, value_name = "N", allow_negative_numbers = true, value_parser = crate::scenario_args::non_negative::<u32>)]
    pub every: Option<u32>,
    /// Leave game.gif out (map.png and distance.png only).
    #[arg(long)]
    pub no_gif: bool,
}

pub fn run(args: ReplayArgs) -> Result<ExitCode> {
    if args.every == Some(0) {
        bail!("--every: must be at least 1 tick per frame");
    }
    let label = args.file.display().to_string();
    let rec = replay::load(&args.file)?;
    let out = match (&args.out, args.check || args.mcap.is_some()) {
        (Some(d), _) => Some(d.clone()),
        (None, true) => None,
        (None, false) => Some(
            args.file
                .parent()
                .filter(|p| !p.as_os_str().is_empty())
                .map_or_else(|| PathBuf::from("."), Path::to_path_buf),
        ),
    };

    let mut code = ExitCode::SUCCESS;
    if args.check {
        match replay::check(&rec, &label) {
            Ok(Verdict::Same { ticks }) => println!(
                "{label}: the game plays again the same: {ticks} ticks, {}, trajectory sha256 {}",
                rec.end.outcome.name(),
                rec.end.trajectory_hash
            ),
            Ok(Verdict::Differs { tick, what }) => {
                let at = if tick == 0 {
                    "before the first tick".to_string()
                } else if tick as usize > rec.ticks.len() {
                    "at the end".to_string()
                } else {
                    // Header is line 1, tick n is line n + 1.
                    format!("at tick {tick} (line {})", tick + 1)
                };
                eprintln!("{label}: differs from a new game {at}: {what}");
                code = ExitCode::from(1);
            }
            Err(CheckError::Cannot(why)) => bail!("{label}: --check: {why}"),
            Err(e) => return Err(e).context(format!("{label}: --check")),
        }
    }
    if out.is_none() && args.mcap.is_none() {
        return Ok(code);
    }

    // The pictures and the log need the terrain: built from the header's
    // scenario, and it must be the one the game was played on.
    let scenario = replay::scenario(&rec.header, &label)?;
    let terrain = peg_world::build_terrain(&scenario, &label)?;
    let digest = terrain.view().digest();
    if digest != rec.header.terrain_sha256 {
        bail!(
            "{label}: the header's scenario builds another terrain (sha256 {digest}, \
             recorded {}): a file it imports has changed or moved",
            rec.header.terrain_sha256
        );
    }
    if let Some(path) = &args.mcap {
        let bytes = mcap_export::export(&rec, terrain.view())?;
        let dir = path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .map_or_else(|| PathBuf::from("."), Path::to_path_buf);
        let name = path
            .file_name()
            .and_then(|n| n.to_str())
            .context("--mcap: needs a file name")?;
        write_all_atomically(&dir, &[(name, &bytes)])?;
        println!("wrote {} ({} bytes)", path.display(), bytes.len());
    }
    if let Some(dir) = &out {
        let pic = replay::picture(&rec, &terrain, &scenario.name);
        let map = peg_viz::encode_png(&replay_map(&pic))?;
        let dist = distance_chart(&pic)
            .map(|img| peg_viz::encode_png(&img))
            .transpose()?;
        let opts = AnimOptions {
            every: args.every.unwrap_or(0),
            ..AnimOptions::default()
        };
        let gif = (!args.no_gif).then(|| game_gif(&pic, &opts)).transpose()?;
        let mut files: Vec<(&str, &[u8])> = vec![("map.png", &map)];
        if let Some(d) = &dist {
            files.push(("distance.png", d));
        }
        if let Some(g) = &gif {
            files.push(("game.gif", g));
        }
        write_all_atomically(dir, &files)?;
        for (name, bytes) in &files {
            let extra = if *name == "game.gif" {
                format!(
                    ", {} frames, one every {} ticks",
                    opts.frame_ticks(pic.ticks).len(),
                    opts.step(pic.ticks)
                )
            } else {
                String::new()
            };
            println!(
                "wrote {} ({} bytes{extra})",
                dir.join(name).display(),
                bytes.len()
            );
        }
    }
    Ok(code)
}
