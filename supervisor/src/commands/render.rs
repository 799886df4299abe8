//! `peg render`: terrain pictures only (CONTRACT).

use crate::output::write_all_atomically;
use crate::scenario_args::ScenarioArgs;
use anyhow::Result;
use peg_viz::{Marker, MarkerKind};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Debug, clap::Args)]
pub struct RenderArgs {
    #[command(flatten)]
    pub scenario: ScenarioArgs,
    /// Folder for `terrain.png` (2D map) and `terrain3d.png` (3D view).
    #[arg(long, value_name = "DIR", required_unless_present = "print_scenario")]
    pub out: Option<PathBuf>,
}

pub fn run(args: RenderArgs) -> Result<ExitCode> {
    let r = args.scenario.resolve(None)?;
    if args.scenario.print_scenario {
        print!("{}", r.scenario.to_toml());
        return Ok(ExitCode::SUCCESS);
    }
    let out = args.out.expect("clap requires --out");
    let started = std::time::Instant::now();
    let terrain = peg_world::build_terrain(&r.scenario, &r.label)?;
    tracing::info!(
        elapsed_ms = started.elapsed().as_millis() as u64,
        "terrain built"
    );
    let markers = markers(&r.scenario);
    let view = terrain.view();
    let map = peg_viz::encode_png(&peg_viz::terrain_map(view, &markers))?;
    let relief = peg_viz::encode_png(&peg_viz::terrain_3d(view, &markers))?;
    write_all_atomically(&out, &[("terrain.png", &map), ("terrain3d.png", &relief)])?;
    let c = view.census();
    println!(
        "{}: {} x {} cells, {:.1}% go, {:.1}% slow-go, {:.1}% no-go, {} type-1 and {} type-2 obstacles",
        r.label,
        view.width(),
        view.height(),
        100.0 * c.go as f64 / (view.width() as f64 * view.height() as f64),
        100.0 * c.slow_go as f64 / (view.width() as f64 * view.height() as f64),
        100.0 * c.no_go as f64 / (view.width() as f64 * view.height() as f64),
        c.type1,
        c.type2
    );
    println!("regions: {}", region_note(&r.scenario));
    println!("terrain sha256 {}", view.digest());
    println!(
        "wrote {} and {}",
        out.join("terrain.png").display(),
        out.join("terrain3d.png").display()
    );
    Ok(ExitCode::SUCCESS)
}

/// Where the regions of the picture came from, for the summary line.
fn region_note(s: &peg_world::Scenario) -> String {
    use peg_world::scenario::RegionSource;
    let t = &s.terrain;
    match t.region_source() {
        RegionSource::Layer => format!(
            "from the layer {}",
            t.regions
                .as_deref()
                .unwrap_or(std::path::Path::new("?"))
                .display()
        ),
        RegionSource::Slope => format!(
            "derived from the DEM: slope >= {} % slow-go, >= {} % no-go; at or below {} m and no data: no-go",
            t.derive.slow_go_slope, t.derive.no_go_slope, t.derive.sea_level
        ),
        RegionSource::Generator => "generated (seeded blobs)".to_string(),
    }
}

/// Start and destination markers of the agents that play in the scenario's mode.
pub fn markers(s: &peg_world::Scenario) -> Vec<Marker> {
    let agents = s.game_agents().unwrap_or_default();
    let mut m = Vec::new();
    for a in agents {
        m.push(Marker {
            cell: a.start,
            kind: MarkerKind::Start,
            label: a.role.name().to_string(),
        });
        if let Some(d) = a.destination {
            m.push(Marker {
                cell: d,
                kind: MarkerKind::Destination,
                label: a.role.name().to_string(),
            });
        }
    }
    m
}
