//! PNG backend: rasterises a [`Scene`] (anti-aliased lines, a built-in 5x7 bitmap font) and
//! encodes it as an 8-bit RGB PNG with a small deflate encoder (fixed Huffman codes, run
//! matches). Everything is integer or plain f64 arithmetic in a fixed order: deterministic.

use super::{dist, Anchor, Color, Prim, Scene, Stroke, Text};

/// The glyphs, 5 columns x 7 rows, `#` = ink. Characters without a glyph draw as `?`.
const GLYPHS: &[(char, [&str; 7])] = &[
    (' ', [".....", ".....", ".....", ".....", ".....", ".....", "....."]),
    ('!', ["..#..", "..#..", "..#..", "..#..", "..#..", ".....", "..#.."]),
    ('"', [".#.#.", ".#.#.", ".....", ".....", ".....", ".....", "....."]),
    ('#', [".#.#.", ".#.#.", "#####", ".#.#.", "#####", ".#.#.", ".#.#."]),
    ('$', ["..#..", ".####", "#.#..", ".###.", "..#.#", "####.", "..#.."]),
    ('%', ["##...", "##..#", "...#.", "..#..", ".#...", "#..##", "...##"]),
    ('&', [".##..", "#..#.", "#.#..", ".#...", "#.#.#", "#..#.", ".##.#"]),
    ('\'', ["..#..", "..#..", ".....", ".....", ".....", ".....", "....."]),
    ('(', ["...#.", "..#..", ".#...", ".#...", ".#...", "..#..", "...#."]),
    (')', [".#...", "..#..", "...#.", "...#.", "...#.", "..#..", ".#..."]),
    ('*', [".....", "..#..", "#.#.#", ".###.", "#.#.#", "..#..", "....."]),
    ('+', [".....", "..#..", "..#..", "#####", "..#..", "..#..", "....."]),
    (',', [".....", ".....", ".....", ".....", ".##..", "..#..", ".#..."]),
    ('-', [".....", ".....", ".....", "#####", ".....", ".....", "....."]),
    ('.', [".....", ".....", ".....", ".....", ".....", ".##..", ".##.."]),
    ('/', [".....", "....#", "...#.", "..#..", ".#...", "#....", "....."]),
    ('0', [".###.", "#...#", "#..##", "#.#.#", "##..#", "#...#", ".###."]),
    ('1', ["..#..", ".##..", "..#..", "..#..", "..#..", "..#..", ".###."]),
    ('2', [".###.", "#...#", "....#", "...#.", "..#..", ".#...", "#####"]),
    ('3', ["#####", "...#.", "..#..", "...#.", "....#", "#...#", ".###."]),
    ('4', ["...#.", "..##.", ".#.#.", "#..#.", "#####", "...#.", "...#."]),
    ('5', ["#####", "#....", "####.", "....#", "....#", "#...#", ".###."]),
    ('6', ["..##.", ".#...", "#....", "####.", "#...#", "#...#", ".###."]),
    ('7', ["#####", "....#", "...#.", "..#..", ".#...", ".#...", ".#..."]),
    ('8', [".###.", "#...#", "#...#", ".###.", "#...#", "#...#", ".###."]),
    ('9', [".###.", "#...#", "#...#", ".####", "....#", "...#.", ".##.."]),
    (':', [".....", ".##..", ".##..", ".....", ".##..", ".##..", "....."]),
    (';', [".....", ".##..", ".##..", ".....", ".##..", "..#..", ".#..."]),
    ('<', ["...#.", "..#..", ".#...", "#....", ".#...", "..#..", "...#."]),
    ('=', [".....", ".....", "#####", ".....", "#####", ".....", "....."]),
    ('>', [".#...", "..#..", "...#.", "....#", "...#.", "..#..", ".#..."]),
    ('?', [".###.", "#...#", "....#", "...#.", "..#..", ".....", "..#.."]),
    ('@', [".###.", "#...#", "....#", ".##.#", "#.#.#", "#.#.#", ".###."]),
    ('A', [".###.", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"]),
    ('B', ["####.", "#...#", "#...#", "####.", "#...#", "#...#", "####."]),
    ('C', [".###.", "#...#", "#....", "#....", "#....", "#...#", ".###."]),
    ('D', ["###..", "#..#.", "#...#", "#...#", "#...#", "#..#.", "###.."]),
    ('E', ["#####", "#....", "#....", "####.", "#....", "#....", "#####"]),
    ('F', ["#####", "#....", "#....", "####.", "#....", "#....", "#...."]),
    ('G', [".###.", "#...#", "#....", "#.###", "#...#", "#...#", ".####"]),
    ('H', ["#...#", "#...#", "#...#", "#####", "#...#", "#...#", "#...#"]),
    ('I', [".###.", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."]),
    ('J', ["..###", "...#.", "...#.", "...#.", "...#.", "#..#.", ".##.."]),
    ('K', ["#...#", "#..#.", "#.#..", "##...", "#.#..", "#..#.", "#...#"]),
    ('L', ["#....", "#....", "#....", "#....", "#....", "#....", "#####"]),
    ('M', ["#...#", "##.##", "#.#.#", "#.#.#", "#...#", "#...#", "#...#"]),
    ('N', ["#...#", "#...#", "##..#", "#.#.#", "#..##", "#...#", "#...#"]),
    ('O', [".###.", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."]),
    ('P', ["####.", "#...#", "#...#", "####.", "#....", "#....", "#...."]),
    ('Q', [".###.", "#...#", "#...#", "#...#", "#.#.#", "#..#.", ".##.#"]),
    ('R', ["####.", "#...#", "#...#", "####.", "#.#..", "#..#.", "#...#"]),
    ('S', [".####", "#....", "#....", ".###.", "....#", "....#", "####."]),
    ('T', ["#####", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."]),
    ('U', ["#...#", "#...#", "#...#", "#...#", "#...#", "#...#", ".###."]),
    ('V', ["#...#", "#...#", "#...#", "#...#", "#...#", ".#.#.", "..#.."]),
    ('W', ["#...#", "#...#", "#...#", "#.#.#", "#.#.#", "#.#.#", ".#.#."]),
    ('X', ["#...#", "#...#", ".#.#.", "..#..", ".#.#.", "#...#", "#...#"]),
    ('Y', ["#...#", "#...#", ".#.#.", "..#..", "..#..", "..#..", "..#.."]),
    ('Z', ["#####", "....#", "...#.", "..#..", ".#...", "#....", "#####"]),
    ('[', [".###.", ".#...", ".#...", ".#...", ".#...", ".#...", ".###."]),
    ('\\', [".....", "#....", ".#...", "..#..", "...#.", "....#", "....."]),
    (']', [".###.", "...#.", "...#.", "...#.", "...#.", "...#.", ".###."]),
    ('^', ["..#..", ".#.#.", "#...#", ".....", ".....", ".....", "....."]),
    ('_', [".....", ".....", ".....", ".....", ".....", ".....", "#####"]),
    ('`', [".#...", "..#..", ".....", ".....", ".....", ".....", "....."]),
    ('a', [".....", ".....", ".###.", "....#", ".####", "#...#", ".####"]),
    ('b', ["#....", "#....", "#.##.", "##..#", "#...#", "#...#", "####."]),
    ('c', [".....", ".....", ".###.", "#....", "#....", "#...#", ".###."]),
    ('d', ["....#", "....#", ".##.#", "#..##", "#...#", "#...#", ".####"]),
    ('e', [".....", ".....", ".###.", "#...#", "#####", "#....", ".###."]),
    ('f', ["..##.", ".#..#", ".#...", "###..", ".#...", ".#...", ".#..."]),
    ('g', [".....", ".####", "#...#", "#...#", ".####", "....#", ".###."]),
    ('h', ["#....", "#....", "#.##.", "##..#", "#...#", "#...#", "#...#"]),
    ('i', ["..#..", ".....", ".##..", "..#..", "..#..", "..#..", ".###."]),
    ('j', ["...#.", ".....", "..##.", "...#.", "...#.", "#..#.", ".##.."]),
    ('k', ["#....", "#....", "#..#.", "#.#..", "##...", "#.#..", "#..#."]),
    ('l', [".##..", "..#..", "..#..", "..#..", "..#..", "..#..", ".###."]),
    ('m', [".....", ".....", "##.#.", "#.#.#", "#.#.#", "#...#", "#...#"]),
    ('n', [".....", ".....", "#.##.", "##..#", "#...#", "#...#", "#...#"]),
    ('o', [".....", ".....", ".###.", "#...#", "#...#", "#...#", ".###."]),
    ('p', [".....", ".....", "####.", "#...#", "####.", "#....", "#...."]),
    ('q', [".....", ".....", ".##.#", "#..##", ".####", "....#", "....#"]),
    ('r', [".....", ".....", "#.##.", "##..#", "#....", "#....", "#...."]),
    ('s', [".....", ".....", ".###.", "#....", ".###.", "....#", "####."]),
    ('t', [".#...", ".#...", "###..", ".#...", ".#...", ".#..#", "..##."]),
    ('u', [".....", ".....", "#...#", "#...#", "#...#", "#..##", ".##.#"]),
    ('v', [".....", ".....", "#...#", "#...#", "#...#", ".#.#.", "..#.."]),
    ('w', [".....", ".....", "#...#", "#...#", "#.#.#", "#.#.#", ".#.#."]),
    ('x', [".....", ".....", "#...#", ".#.#.", "..#..", ".#.#.", "#...#"]),
    ('y', [".....", ".....", "#...#", "#...#", ".####", "....#", ".###."]),
    ('z', [".....", ".....", "#####", "...#.", "..#..", ".#...", "#####"]),
    ('{', ["...#.", "..#..", "..#..", ".#...", "..#..", "..#..", "...#."]),
    ('|', ["..#..", "..#..", "..#..", "..#..", "..#..", "..#..", "..#.."]),
    ('}', [".#...", "..#..", "..#..", "...#.", "..#..", "..#..", ".#..."]),
    ('~', [".....", ".....", ".#...", "#.#.#", "...#.", ".....", "....."]),
    ('²', [".##..", "...#.", "..#..", ".###.", ".....", ".....", "....."]),
    ('°', [".##..", "#..#.", ".##..", ".....", ".....", ".....", "....."]),
    ('µ', [".....", ".....", "#...#", "#...#", "#..##", "###.#", "#...."]),
];

fn glyph(c: char) -> &'static [&'static str; 7] {
    let find = |c: char| GLYPHS.iter().find(|g| g.0 == c).map(|g| &g.1);
    find(c).or_else(|| find('?')).expect("the font has '?'")
}

/// Advance of one character cell at scale 1 \[px\].
const CELL_W: usize = 6;
/// Height of the glyphs at scale 1 \[px\].
const GLYPH_H: usize = 7;

struct Canvas {
    w: usize,
    h: usize,
    rgb: Vec<u8>,
    /// Coverage of the path being drawn (0..=1), composited when the path is finished.
    cover: Vec<f32>,
}

#[derive(Clone, Copy)]
struct Clip {
    x0: i64,
    y0: i64,
    x1: i64,
    y1: i64,
}

impl Canvas {
    fn new(w: usize, h: usize) -> Canvas {
        Canvas { w, h, rgb: vec![255; w * h * 3], cover: vec![0.0; w * h] }
    }

    fn full(&self) -> Clip {
        Clip { x0: 0, y0: 0, x1: self.w as i64, y1: self.h as i64 }
    }

    fn blend(&mut self, x: usize, y: usize, c: Color, a: f32) {
        let i = (y * self.w + x) * 3;
        for (k, v) in [c.r, c.g, c.b].into_iter().enumerate() {
            let old = self.rgb[i + k] as f32;
            self.rgb[i + k] = (old + (v as f32 - old) * a).round().clamp(0.0, 255.0) as u8;
        }
    }

    fn fill_rect(&mut self, x: f64, y: f64, w: f64, h: f64, c: Color) {
        let x0 = x.round().max(0.0) as usize;
        let y0 = y.round().max(0.0) as usize;
        let x1 = ((x + w).round().max(0.0) as usize).min(self.w);
        let y1 = ((y + h).round().max(0.0) as usize).min(self.h);
        for yy in y0..y1 {
            for xx in x0..x1 {
                self.blend(xx, yy, c, 1.0);
            }
        }
    }

    /// Adds the coverage of a thick segment to the coverage buffer (max, not sum, so joints
    /// are not darker); returns the touched box.
    fn cover_segment(&mut self, a: (f64, f64), b: (f64, f64), width: f64, clip: Clip) -> Clip {
        let r = width / 2.0 + 0.5;
        let x0 = ((a.0.min(b.0) - r).floor() as i64).max(clip.x0);
        let y0 = ((a.1.min(b.1) - r).floor() as i64).max(clip.y0);
        let x1 = ((a.0.max(b.0) + r).ceil() as i64 + 1).min(clip.x1);
        let y1 = ((a.1.max(b.1) + r).ceil() as i64 + 1).min(clip.y1);
        let (dx, dy) = (b.0 - a.0, b.1 - a.1);
        let len2 = dx * dx + dy * dy;
        for y in y0.max(0)..y1 {
            for x in x0.max(0)..x1 {
                let (px, py) = (x as f64 + 0.5, y as f64 + 0.5);
                let t = if len2 > 0.0 {
                    (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = dist(px - a.0 - t * dx, py - a.1 - t * dy);
                let c = (width / 2.0 + 0.5 - d).clamp(0.0, 1.0) as f32;
                let k = y as usize * self.w + x as usize;
                if c > self.cover[k] {
                    self.cover[k] = c;
                }
            }
        }
        Clip { x0, y0, x1, y1 }
    }

    fn composite(&mut self, bbox: Clip, color: Color) {
        for y in bbox.y0.max(0)..bbox.y1.max(0) {
            for x in bbox.x0.max(0)..bbox.x1.max(0) {
                let k = y as usize * self.w + x as usize;
                let c = self.cover[k];
                if c > 0.0 {
                    self.blend(x as usize, y as usize, color, c);
                    self.cover[k] = 0.0;
                }
            }
        }
    }

    fn stroke_path(&mut self, subpaths: &[Vec<(f64, f64)>], stroke: &Stroke, clip: Clip) {
        let dashes = stroke.line.dashes(stroke.width);
        let mut bbox = Clip { x0: i64::MAX, y0: i64::MAX, x1: i64::MIN, y1: i64::MIN };
        let mut grow = |b: Clip| {
            bbox = Clip {
                x0: bbox.x0.min(b.x0),
                y0: bbox.y0.min(b.y0),
                x1: bbox.x1.max(b.x1),
                y1: bbox.y1.max(b.y1),
            }
        };
        for sp in subpaths {
            if sp.len() == 1 {
                grow(self.cover_segment(sp[0], sp[0], stroke.width, clip));
                continue;
            }
            // Dash state runs on along the whole subpath.
            let (mut di, mut left, mut on) = (0usize, dashes.first().copied().unwrap_or(0.0), true);
            for w in sp.windows(2) {
                let (a, b) = (w[0], w[1]);
                if dashes.is_empty() {
                    grow(self.cover_segment(a, b, stroke.width, clip));
                    continue;
                }
                let len = dist(b.0 - a.0, b.1 - a.1);
                let mut pos = 0.0;
                while pos < len {
                    let step = left.min(len - pos);
                    if on {
                        let p = |s: f64| (a.0 + (b.0 - a.0) * s / len, a.1 + (b.1 - a.1) * s / len);
                        grow(self.cover_segment(p(pos), p(pos + step), stroke.width, clip));
                    }
                    pos += step;
                    left -= step;
                    if left <= 1e-9 {
                        di = (di + 1) % dashes.len();
                        left = dashes[di];
                        on = di % 2 == 0;
                    }
                }
            }
        }
        if bbox.x0 <= bbox.x1 {
            self.composite(bbox, stroke.color);
        }
    }

    fn text(&mut self, t: &Text) {
        let scale = ((t.size / 11.0).round() as usize).max(1);
        let chars: Vec<char> = t.text.chars().collect();
        let width = (chars.len() * CELL_W * scale) as f64;
        let offset = match t.anchor {
            Anchor::Start => 0.0,
            Anchor::Middle => -width / 2.0,
            Anchor::End => -width,
        };
        // Glyph (gx, gy) -> pixel: horizontal text runs right, its baseline at t.y; vertical
        // text runs up, its baseline at t.x.
        let (ox, oy) = (t.x.round() as i64, t.y.round() as i64);
        let off = offset.round() as i64;
        let ink = Color::BLACK;
        for (ci, &c) in chars.iter().enumerate() {
            let g = glyph(c);
            for (gy, row) in g.iter().enumerate() {
                for (gx, bit) in row.bytes().enumerate() {
                    if bit != b'#' {
                        continue;
                    }
                    for sy in 0..scale {
                        for sx in 0..scale + usize::from(t.bold) {
                            let u = off + ((ci * CELL_W + gx) * scale + sx) as i64;
                            let v = ((gy * scale + sy) as i64) - (GLYPH_H * scale) as i64;
                            let (x, y) =
                                if t.vertical { (ox + v, oy - u) } else { (ox + u, oy + v) };
                            if x >= 0 && y >= 0 && (x as usize) < self.w && (y as usize) < self.h {
                                self.blend(x as usize, y as usize, ink, 1.0);
                            }
                        }
                    }
                }
            }
        }
    }
}

impl Scene {
    pub(super) fn to_png(&self) -> Vec<u8> {
        let (w, h) = (self.width.round() as usize, self.height.round() as usize);
        let mut canvas = Canvas::new(w, h);
        let mut clips: Vec<Clip> = Vec::new();
        for p in &self.prims {
            match p {
                Prim::Clip { id, x, y, w, h } => {
                    let c = Clip {
                        x0: x.floor() as i64,
                        y0: y.floor() as i64,
                        x1: (x + w).ceil() as i64,
                        y1: (y + h).ceil() as i64,
                    };
                    if clips.len() <= *id {
                        clips.resize(*id + 1, canvas.full());
                    }
                    clips[*id] = c;
                }
                Prim::Path { subpaths, stroke, clip, .. } => {
                    let c = clip.and_then(|i| clips.get(i).copied()).unwrap_or(canvas.full());
                    canvas.stroke_path(subpaths, stroke, c);
                }
                Prim::Rect { x, y, w, h, fill, stroke } => {
                    if let Some(f) = fill {
                        canvas.fill_rect(*x, *y, *w, *h, *f);
                    }
                    if let Some(s) = stroke {
                        let outline =
                            vec![(*x, *y), (x + w, *y), (x + w, y + h), (*x, y + h), (*x, *y)];
                        let full = canvas.full();
                        canvas.stroke_path(&[outline], s, full);
                    }
                }
                Prim::Text(t) => canvas.text(t),
            }
        }
        encode_png(w, h, &canvas.rgb)
    }
}

// ---------------------------------------------------------------------------------------------
// PNG encoding

fn crc32(data: &[u8]) -> u32 {
    let mut crc = 0xffff_ffffu32;
    for &b in data {
        crc ^= b as u32;
        for _ in 0..8 {
            crc = if crc & 1 != 0 { (crc >> 1) ^ 0xedb8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

fn adler32(data: &[u8]) -> u32 {
    let (mut a, mut b) = (1u32, 0u32);
    for chunk in data.chunks(5552) {
        for &x in chunk {
            a += x as u32;
            b += a;
        }
        a %= 65521;
        b %= 65521;
    }
    (b << 16) | a
}

fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8]) {
    out.extend_from_slice(&(data.len() as u32).to_be_bytes());
    let mut body = Vec::with_capacity(4 + data.len());
    body.extend_from_slice(kind);
    body.extend_from_slice(data);
    out.extend_from_slice(&body);
    out.extend_from_slice(&crc32(&body).to_be_bytes());
}

/// An RGB image as PNG: per row the filter (None, Sub, Up) with the least sum of absolute
/// values, then zlib with [`deflate`].
fn encode_png(w: usize, h: usize, rgb: &[u8]) -> Vec<u8> {
    let stride = w * 3;
    let mut raw = Vec::with_capacity((stride + 1) * h);
    let zero = vec![0u8; stride];
    for y in 0..h {
        let row = &rgb[y * stride..(y + 1) * stride];
        let up = if y > 0 { &rgb[(y - 1) * stride..y * stride] } else { &zero[..] };
        let sub: Vec<u8> =
            (0..stride).map(|i| row[i].wrapping_sub(if i >= 3 { row[i - 3] } else { 0 })).collect();
        let upf: Vec<u8> = (0..stride).map(|i| row[i].wrapping_sub(up[i])).collect();
        let cost = |v: &[u8]| v.iter().map(|&b| (b as i8).unsigned_abs() as u64).sum::<u64>();
        let cands: [(u8, &[u8]); 3] = [(0, row), (1, &sub), (2, &upf)];
        let mut best = cands[0];
        for c in &cands[1..] {
            if cost(c.1) < cost(best.1) {
                best = *c;
            }
        }
        raw.push(best.0);
        raw.extend_from_slice(best.1);
    }
    let mut z = vec![0x78, 0x01];
    z.extend_from_slice(&deflate(&raw));
    z.extend_from_slice(&adler32(&raw).to_be_bytes());

    let mut out = vec![0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a];
    let mut ihdr = Vec::with_capacity(13);
    ihdr.extend_from_slice(&(w as u32).to_be_bytes());
    ihdr.extend_from_slice(&(h as u32).to_be_bytes());
    ihdr.extend_from_slice(&[8, 2, 0, 0, 0]); // 8 bit, RGB, deflate, adaptive filters, no interlace
    chunk(&mut out, b"IHDR", &ihdr);
    chunk(&mut out, b"IDAT", &z);
    chunk(&mut out, b"IEND", &[]);
    out
}

struct BitWriter {
    out: Vec<u8>,
    acc: u64,
    n: u32,
}

impl BitWriter {
    /// Writes the low `n` bits of `v`, least significant first.
    fn bits(&mut self, v: u32, n: u32) {
        self.acc |= (v as u64) << self.n;
        self.n += n;
        while self.n >= 8 {
            self.out.push(self.acc as u8);
            self.acc >>= 8;
            self.n -= 8;
        }
    }

    /// Writes a Huffman code of `n` bits, most significant first.
    fn code(&mut self, code: u32, n: u32) {
        let mut rev = 0;
        for i in 0..n {
            rev |= ((code >> i) & 1) << (n - 1 - i);
        }
        self.bits(rev, n);
    }

    fn finish(mut self) -> Vec<u8> {
        if self.n > 0 {
            self.out.push(self.acc as u8);
        }
        self.out
    }
}

/// Fixed-Huffman literal/length symbol.
fn lit(w: &mut BitWriter, sym: u32) {
    match sym {
        0..=143 => w.code(0x30 + sym, 8),
        144..=255 => w.code(0x190 + sym - 144, 9),
        256..=279 => w.code(sym - 256, 7),
        _ => w.code(0xc0 + sym - 280, 8),
    }
}

const LEN_BASE: [u32; 29] = [
    3, 4, 5, 6, 7, 8, 9, 10, 11, 13, 15, 17, 19, 23, 27, 31, 35, 43, 51, 59, 67, 83, 99, 115, 131,
    163, 195, 227, 258,
];
const LEN_EXTRA: [u32; 29] =
    [0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1, 1, 2, 2, 2, 2, 3, 3, 3, 3, 4, 4, 4, 4, 5, 5, 5, 5, 0];
const DIST_BASE: [u32; 30] = [
    1, 2, 3, 4, 5, 7, 9, 13, 17, 25, 33, 49, 65, 97, 129, 193, 257, 385, 513, 769, 1025, 1537,
    2049, 3073, 4097, 6145, 8193, 12289, 16385, 24577,
];
const DIST_EXTRA: [u32; 30] = [
    0, 0, 0, 0, 1, 1, 2, 2, 3, 3, 4, 4, 5, 5, 6, 6, 7, 7, 8, 8, 9, 9, 10, 10, 11, 11, 12, 12, 13,
    13,
];

fn emit_match(w: &mut BitWriter, len: usize, dist: usize) {
    let (len, dist) = (len as u32, dist as u32);
    let li = LEN_BASE.iter().rposition(|&b| b <= len).expect("len >= 3");
    lit(w, 257 + li as u32);
    w.bits(len - LEN_BASE[li], LEN_EXTRA[li]);
    let di = DIST_BASE.iter().rposition(|&b| b <= dist).expect("dist >= 1");
    w.code(di as u32, 5);
    w.bits(dist - DIST_BASE[di], DIST_EXTRA[di]);
}

/// Raw deflate, one fixed-Huffman block. Matches are searched at a few fixed distances (1, 3:
/// runs of bytes and pixels; the previous position of the same 3 bytes via a small hash table),
/// greedily: simple, deterministic and good on plots (mostly white, long straight runs).
fn deflate(data: &[u8]) -> Vec<u8> {
    const WINDOW: usize = 32768;
    const HASH: usize = 1 << 15;
    let mut w = BitWriter { out: Vec::new(), acc: 0, n: 0 };
    w.bits(1, 1); // final block
    w.bits(1, 2); // fixed Huffman
    let mut head = vec![usize::MAX; HASH];
    let hash = |i: usize| -> usize {
        let v = (data[i] as usize) << 16 | (data[i + 1] as usize) << 8 | data[i + 2] as usize;
        (v.wrapping_mul(2654435761) >> 7) & (HASH - 1)
    };
    let match_len = |i: usize, d: usize| -> usize {
        let max = (data.len() - i).min(258);
        let mut n = 0;
        while n < max && data[i + n] == data[i + n - d] {
            n += 1;
        }
        n
    };
    let mut i = 0;
    while i < data.len() {
        let mut best = (0usize, 0usize);
        if i + 3 <= data.len() {
            let h = hash(i);
            let mut cands = [1usize, 3, 0];
            if head[h] != usize::MAX && i - head[h] <= WINDOW {
                cands[2] = i - head[h];
            }
            for d in cands {
                if d == 0 || d > i {
                    continue;
                }
                let n = match_len(i, d);
                if n > best.0 {
                    best = (n, d);
                }
            }
            head[h] = i;
        }
        if best.0 >= 3 {
            emit_match(&mut w, best.0, best.1);
            // Index the positions inside the match sparsely (start of each 3-byte group).
            let end = i + best.0;
            let mut j = i + 1;
            while j + 3 <= data.len() && j < end {
                head[hash(j)] = j;
                j += 3;
            }
            i = end;
        } else {
            lit(&mut w, data[i] as u32);
            i += 1;
        }
    }
    lit(&mut w, 256);
    w.finish()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn checksums() {
        assert_eq!(crc32(b"123456789"), 0xcbf4_3926);
        assert_eq!(adler32(b"Wikipedia"), 0x11e6_0398);
    }

    #[test]
    fn every_glyph_is_5x7() {
        for (c, g) in GLYPHS {
            for row in g {
                assert_eq!(row.len(), 5, "{c:?}");
                assert!(row.bytes().all(|b| b == b'#' || b == b'.'), "{c:?}");
            }
        }
        for c in ' '..='~' {
            assert!(GLYPHS.iter().any(|g| g.0 == c), "{c:?} missing");
        }
    }
}
