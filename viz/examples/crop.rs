//! Crops and enlarges part of a PNG, for inspecting pictures pixel by pixel:
//! `cargo run -p peg-viz --example crop -- IN.png X Y W H ZOOM OUT.png`.
fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    assert!(a.len() == 7, "usage: IN X Y W H ZOOM OUT");
    let n = |i: usize| a[i].parse::<u32>().expect("number");
    let img = image::open(&a[0]).expect("read png").to_rgb8();
    let (x, y, w, h, z) = (n(1), n(2), n(3), n(4), n(5).max(1));
    let mut out = image::RgbImage::new(w * z, h * z);
    for (ox, oy, p) in out.enumerate_pixels_mut() {
        let (sx, sy) = (x + ox / z, y + oy / z);
        if sx < img.width() && sy < img.height() {
            *p = *img.get_pixel(sx, sy);
        }
    }
    std::fs::write(&a[6], peg_viz::encode_png(&out).expect("png")).expect("write");
}
