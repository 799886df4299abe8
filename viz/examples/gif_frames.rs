//! Writes frames of an animated GIF as PNG files, to look at them one by one:
//! `cargo run -p peg-viz --example gif_frames -- game.gif OUT_DIR [FRAME ...]`
//! (no frame numbers: the first, a quarter, half, three quarters and the last).

use image::AnimationDecoder;
use image::codecs::gif::GifDecoder;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (Some(file), Some(dir)) = (args.first(), args.get(1)) else {
        eprintln!("usage: gif_frames FILE.gif OUT_DIR [FRAME ...]");
        std::process::exit(2);
    };
    let f = std::io::BufReader::new(std::fs::File::open(file).expect("open the GIF"));
    let frames = GifDecoder::new(f)
        .expect("a GIF")
        .into_frames()
        .collect_frames()
        .expect("frames decode");
    let n = frames.len();
    let mut pick: Vec<usize> = args[2..]
        .iter()
        .map(|s| s.parse().expect("a frame number"))
        .collect();
    if pick.is_empty() {
        pick = vec![0, n / 4, n / 2, 3 * n / 4, n - 1];
    }
    std::fs::create_dir_all(dir).expect("make OUT_DIR");
    println!("{file}: {n} frames");
    for i in pick {
        let Some(fr) = frames.get(i) else { continue };
        let rgb = image::DynamicImage::ImageRgba8(fr.buffer().clone()).to_rgb8();
        let path = format!("{dir}/frame-{i:04}.png");
        rgb.save(&path).expect("write PNG");
        println!("wrote {path}");
    }
}
