//! What the figure tests share: a pseudo-random sequence, PNG decoding and the check that a
//! series' pixels stay inside its axes.
#![allow(dead_code)] // each test file uses a part

/// A small deterministic pseudo-random sequence in [0, 1).
pub fn lcg(seed: u64) -> impl FnMut() -> f64 {
    let mut s = seed;
    move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (s >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Whether an RGB pixel is `colour`, within 10 a channel (anti-aliasing).
pub fn is_colour(colour: maglev_report::Color) -> impl Fn(&[u8]) -> bool {
    move |p: &[u8]| {
        p[0].abs_diff(colour.r) < 10 && p[1].abs_diff(colour.g) < 10 && p[2].abs_diff(colour.b) < 10
    }
}

/// A PNG's width, height and RGB pixels.
pub fn decode_png(png: &[u8]) -> (usize, usize, Vec<u8>) {
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    let img = image::load_from_memory_with_format(png, image::ImageFormat::Png)
        .expect("a valid PNG")
        .to_rgb8();
    (img.width() as usize, img.height() as usize, img.into_raw())
}

/// The pixels of `png` for which `is_series` holds that lie outside every box (left, top,
/// width, height) widened by `slack` px, and how many lie inside.
pub fn pixels_outside(
    png: &[u8],
    boxes: &[(u32, u32, u32, u32)],
    slack: usize,
    is_series: impl Fn(&[u8]) -> bool,
) -> (Vec<(usize, usize)>, usize) {
    let (w, h, img) = decode_png(png);
    let mut outside = Vec::new();
    let mut inside = 0;
    for y in 0..h {
        for x in 0..w {
            let p = &img[(y * w + x) * 3..(y * w + x) * 3 + 3];
            if !is_series(p) {
                continue;
            }
            let within = boxes.iter().any(|&(l, t, bw, bh)| {
                let (x0, y0) = (l as usize, t as usize);
                let (x1, y1) = (x0 + bw as usize, y0 + bh as usize);
                x + slack >= x0 && x <= x1 + slack && y + slack >= y0 && y <= y1 + slack
            });
            if within {
                inside += 1;
            } else {
                outside.push((x, y));
            }
        }
    }
    (outside, inside)
}
