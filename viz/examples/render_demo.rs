//! Renders terrain pictures for eyeballing and timing:
//! `cargo run -p peg-viz --release --example render_demo -- [SIDE|WxH|preset:NAME[@SIDE]] [OUT_DIR]`.
//! A number renders the synthetic demo terrain of that side; `preset:default`
//! renders a built-in scenario's generated terrain with its agents.
use peg_viz::{Marker, MarkerKind};
use std::time::Instant;

fn main() {
    let mut args = std::env::args().skip(1);
    let what = args.next().unwrap_or_else(|| "300".to_string());
    let out = args.next().unwrap_or_else(|| "/tmp/peg-viz".to_string());
    std::fs::create_dir_all(&out).expect("output directory");
    let (terrain, markers, title) = if let Some(spec) = what.strip_prefix("preset:") {
        // `preset:NAME` or `preset:NAME@SIDE` (the preset's scenario on a SIDE x SIDE grid).
        let (name, side) = match spec.split_once('@') {
            Some((n, s)) => (n, Some(s.parse::<u32>().expect("side"))),
            None => (spec, None),
        };
        let mut s = peg_world::presets::preset(name).expect("known preset");
        if let Some(side) = side {
            let f = side as f32 / s.terrain.width.max(1) as f32;
            let sc = |c: peg_world::Cell| {
                peg_world::Cell::new((c.x as f32 * f) as i32, (c.y as f32 * f) as i32)
            };
            s.terrain.width = side;
            s.terrain.height = side;
            for a in [
                &mut s.agents.rover,
                &mut s.agents.evader,
                &mut s.agents.pursuer,
            ]
            .into_iter()
            .flatten()
            {
                a.start = a.start.map(sc);
                a.destination = a.destination.map(sc);
            }
        }
        let t = peg_world::build_terrain(&s, name).expect("terrain");
        let mut m = Vec::new();
        for a in s.game_agents().expect("agents") {
            m.push(Marker::new(a.start, MarkerKind::Start, a.role.name()));
            if let Some(d) = a.destination {
                m.push(Marker::new(d, MarkerKind::Destination, a.role.name()));
            }
        }
        (t, m, format!("Preset {name}"))
    } else {
        let (w, h) = match what.split_once('x') {
            Some((a, b)) => (a.parse().expect("width"), b.parse().expect("height")),
            None => {
                let s: u32 = what.parse().expect("a side length or WxH");
                (s, s)
            }
        };
        (
            peg_viz::demo::synthetic_terrain(w, h, 7),
            peg_viz::demo::demo_markers(w, h),
            format!("Demo {w} x {h}"),
        )
    };
    let t0 = Instant::now();
    let map = peg_viz::terrain_map_titled(terrain.view(), &markers, &title);
    let t1 = Instant::now();
    let v3 = peg_viz::terrain_3d(terrain.view(), &markers);
    let t2 = Instant::now();
    let a = peg_viz::encode_png(&map).expect("png");
    let b = peg_viz::encode_png(&v3).expect("png");
    let t3 = Instant::now();
    std::fs::write(format!("{out}/terrain.png"), a).expect("write");
    std::fs::write(format!("{out}/terrain3d.png"), b).expect("write");
    println!(
        "{what}: map {:?} ({}x{}), 3d {:?} ({}x{}), png (both) {:?}",
        t1 - t0,
        map.width(),
        map.height(),
        t2 - t1,
        v3.width(),
        v3.height(),
        t3 - t2
    );
}
