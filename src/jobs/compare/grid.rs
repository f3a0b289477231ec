//! Composition of comparison images: labelled cells in a grid under a title bar, text drawn
//! with ab_glyph (coverage-blended, anti-aliased) in the embedded DejaVu Sans, difference
//! images, and a small rasteriser for the IK line drawings (thick anti-aliased lines, dots,
//! crosses).

use crate::jobs::plot::FONT;
use crate::passes::draw::CLEAR;
use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use image::{Rgba, RgbaImage};

/// Background of the title bar and caption strips.
pub const STRIP_BG: [u8; 3] = [28, 30, 36];
/// Caption label and figure colours.
const LABEL_FG: [u8; 3] = [245, 245, 245];
const FIGURE_FG: [u8; 3] = [175, 190, 210];
/// Gap between cells and around the grid, pixels.
const GAP: u32 = 6;

/// One cell of a comparison grid: an image with a caption strip under it.
#[derive(Clone, Debug)]
pub struct Cell {
    pub image: RgbaImage,
    /// First caption line (what the variant is).
    pub label: String,
    /// Second caption line (figures: triangles, GPU times, errors).
    pub figures: String,
}

fn font() -> FontRef<'static> {
    FontRef::try_from_slice(FONT).expect("embedded DejaVu Sans parses")
}

/// Width in pixels of `text` at `px` pixels.
pub fn text_width(text: &str, px: f32) -> f32 {
    let f = font();
    let s = f.as_scaled(PxScale::from(px));
    let mut w = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let g = s.glyph_id(c);
        if let Some(p) = prev {
            w += s.kern(p, g);
        }
        w += s.h_advance(g);
        prev = Some(g);
    }
    w
}

/// Draw `text` with its top-left corner at (x, y), `px` pixels high, blending `color` over
/// the image by glyph coverage. Clipped to the image; text past `max_w` is cut with "…".
pub fn draw_text(img: &mut RgbaImage, x: f32, y: f32, px: f32, text: &str, color: [u8; 3], max_w: f32) {
    let text = fit(text, px, max_w);
    let f = font();
    let s = f.as_scaled(PxScale::from(px));
    let baseline = y + s.ascent();
    let mut pen = x;
    let mut prev = None;
    for c in text.chars() {
        let id = s.glyph_id(c);
        if let Some(p) = prev {
            pen += s.kern(p, id);
        }
        let glyph = id.with_scale_and_position(PxScale::from(px), ab_glyph::point(pen, baseline));
        pen += s.h_advance(id);
        prev = Some(id);
        let Some(outline) = f.outline_glyph(glyph) else { continue };
        let b = outline.px_bounds();
        outline.draw(|gx, gy, cov| {
            let (px_, py_) = (b.min.x as i64 + gx as i64, b.min.y as i64 + gy as i64);
            blend(img, px_, py_, color, cov);
        });
    }
}

/// `text`, shortened with an ellipsis until it fits `max_w` pixels.
fn fit(text: &str, px: f32, max_w: f32) -> String {
    if text_width(text, px) <= max_w {
        return text.to_string();
    }
    let mut chars: Vec<char> = text.chars().collect();
    while !chars.is_empty() {
        chars.pop();
        let s: String = chars.iter().collect::<String>() + "…";
        if text_width(&s, px) <= max_w {
            return s;
        }
    }
    String::new()
}

/// Blend `color` over pixel (x, y) with coverage `a` in [0, 1]; outside the image: nothing.
pub fn blend(img: &mut RgbaImage, x: i64, y: i64, color: [u8; 3], a: f32) {
    if x < 0 || y < 0 || x >= img.width() as i64 || y >= img.height() as i64 {
        return;
    }
    let a = a.clamp(0.0, 1.0);
    let p = img.get_pixel_mut(x as u32, y as u32);
    for c in 0..3 {
        p.0[c] = (p.0[c] as f32 * (1.0 - a) + color[c] as f32 * a).round() as u8;
    }
    p.0[3] = 255;
}

/// Caption strip height for cells of this width.
fn caption_px(cell_w: u32) -> (f32, f32, u32) {
    let label = (cell_w as f32 / 18.0).clamp(12.0, 20.0);
    let figures = (label * 0.8).max(11.0);
    (label, figures, (label * 1.35 + figures * 1.35 + 10.0).ceil() as u32)
}

/// A grid of cells, `rows` of them (each row may have its own length), under a title bar.
/// Every cell gets the size of the largest image; smaller images are centred.
pub fn compose(title: &str, rows: &[Vec<Cell>]) -> RgbaImage {
    let cw = rows.iter().flatten().map(|c| c.image.width()).max().unwrap_or(64);
    let ch = rows.iter().flatten().map(|c| c.image.height()).max().unwrap_or(64);
    let cols = rows.iter().map(|r| r.len()).max().unwrap_or(1).max(1) as u32;
    let (label_px, fig_px, strip) = caption_px(cw);
    let title_px = (label_px * 1.25).max(16.0);
    let title_h = (title_px * 1.6).ceil() as u32;
    let min_w = (text_width(title, title_px) + 2.0 * GAP as f32).ceil() as u32;
    let w = (cols * cw + (cols + 1) * GAP).max(min_w);
    let h = title_h + rows.len() as u32 * (ch + strip + GAP) + GAP;
    let mut img = RgbaImage::from_pixel(w, h, Rgba([STRIP_BG[0], STRIP_BG[1], STRIP_BG[2], 255]));
    draw_text(&mut img, GAP as f32 * 2.0, (title_h as f32 - title_px) * 0.45, title_px, title, LABEL_FG, w as f32);
    for (r, row) in rows.iter().enumerate() {
        let y0 = title_h + r as u32 * (ch + strip + GAP);
        for (c, cell) in row.iter().enumerate() {
            let x0 = GAP + c as u32 * (cw + GAP);
            let (ox, oy) = ((cw - cell.image.width()) / 2, (ch - cell.image.height()) / 2);
            image::imageops::overlay(&mut img, &cell.image, (x0 + ox) as i64, (y0 + oy) as i64);
            let ty = (y0 + ch) as f32 + 4.0;
            let max = cw as f32 - 8.0;
            draw_text(&mut img, x0 as f32 + 4.0, ty, label_px, &cell.label, LABEL_FG, max);
            draw_text(&mut img, x0 as f32 + 4.0, ty + label_px * 1.35, fig_px, &cell.figures, FIGURE_FG, max);
        }
    }
    img
}

/// |a - b| per channel, amplified by `gain` and clamped; alpha opaque.
pub fn diff_image(a: &RgbaImage, b: &RgbaImage, gain: f32) -> RgbaImage {
    assert_eq!(a.dimensions(), b.dimensions(), "difference of images of different sizes");
    RgbaImage::from_fn(a.width(), a.height(), |x, y| {
        let (p, q) = (a.get_pixel(x, y).0, b.get_pixel(x, y).0);
        let d = |c: usize| ((p[c] as f32 - q[c] as f32).abs() * gain).min(255.0) as u8;
        Rgba([d(0), d(1), d(2), 255])
    })
}

/// The renderer's clear colour as the sRGB bytes it reads back.
pub fn clear_srgb() -> [u8; 3] {
    let enc = |c: f32| {
        let s = if c <= 0.0031308 { c * 12.92 } else { 1.055 * c.powf(1.0 / 2.4) - 0.055 };
        (s * 255.0).round() as u8
    };
    [enc(CLEAR[0]), enc(CLEAR[1]), enc(CLEAR[2])]
}

/// Per pixel: is it background (the clear colour, within 2 per channel)?
pub fn background_mask(img: &RgbaImage) -> Vec<bool> {
    let bg = clear_srgb();
    img.pixels().map(|p| (0..3).all(|c| (p.0[c] as i32 - bg[c] as i32).abs() <= 2)).collect()
}

/// Mean absolute difference (0..255, over RGB) of the pixels where `mask` is true; 0 if none.
pub fn mean_abs_diff(a: &RgbaImage, b: &RgbaImage, mask: &[bool]) -> f64 {
    assert_eq!(a.dimensions(), b.dimensions());
    let (mut sum, mut n) = (0f64, 0u64);
    for ((p, q), &m) in a.pixels().zip(b.pixels()).zip(mask) {
        if m {
            sum += (0..3).map(|c| (p.0[c] as f64 - q.0[c] as f64).abs()).sum::<f64>() / 3.0;
            n += 1;
        }
    }
    if n == 0 {
        0.0
    } else {
        sum / n as f64
    }
}

/// Pixels that are character (not background) in `a` or in `b`.
pub fn character_mask(a: &RgbaImage, b: &RgbaImage) -> Vec<bool> {
    background_mask(a).iter().zip(background_mask(b)).map(|(x, y)| !(*x && y)).collect()
}

/// Background in both.
pub fn shared_background_mask(a: &RgbaImage, b: &RgbaImage) -> Vec<bool> {
    background_mask(a).iter().zip(background_mask(b)).map(|(x, y)| *x && y).collect()
}

/// A thick anti-aliased line from `p` to `q` (pixel coordinates), `width` pixels wide, with
/// round caps.
pub fn draw_line(img: &mut RgbaImage, p: (f32, f32), q: (f32, f32), width: f32, color: [u8; 3]) {
    let r = width * 0.5;
    let (x0, x1) = ((p.0.min(q.0) - r - 1.0).floor() as i64, (p.0.max(q.0) + r + 1.0).ceil() as i64);
    let (y0, y1) = ((p.1.min(q.1) - r - 1.0).floor() as i64, (p.1.max(q.1) + r + 1.0).ceil() as i64);
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let len2 = (dx * dx + dy * dy).max(1e-9);
    for y in y0.max(0)..=y1.min(img.height() as i64 - 1) {
        for x in x0.max(0)..=x1.min(img.width() as i64 - 1) {
            let (cx, cy) = (x as f32 + 0.5, y as f32 + 0.5);
            let t = (((cx - p.0) * dx + (cy - p.1) * dy) / len2).clamp(0.0, 1.0);
            let (ex, ey) = (cx - (p.0 + t * dx), cy - (p.1 + t * dy));
            let d = (ex * ex + ey * ey).sqrt();
            let cov = (r + 0.5 - d).clamp(0.0, 1.0);
            if cov > 0.0 {
                blend(img, x, y, color, cov);
            }
        }
    }
}

/// A filled anti-aliased disc.
pub fn draw_dot(img: &mut RgbaImage, c: (f32, f32), radius: f32, color: [u8; 3]) {
    draw_line(img, c, c, radius * 2.0, color);
}

/// An "x" cross centred on `c`, arms `size` pixels from the centre.
pub fn draw_cross(img: &mut RgbaImage, c: (f32, f32), size: f32, width: f32, color: [u8; 3]) {
    draw_line(img, (c.0 - size, c.1 - size), (c.0 + size, c.1 + size), width, color);
    draw_line(img, (c.0 - size, c.1 + size), (c.0 + size, c.1 - size), width, color);
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_draws_antialiased_pixels() {
        let mut img = RgbaImage::from_pixel(120, 30, Rgba([0, 0, 0, 255]));
        draw_text(&mut img, 2.0, 2.0, 18.0, "Horde 42", [255, 255, 255], 200.0);
        let lit = img.pixels().filter(|p| p.0[0] > 0).count();
        let partial = img.pixels().filter(|p| p.0[0] > 0 && p.0[0] < 255).count();
        assert!(lit > 60, "{lit} pixels lit");
        assert!(partial > 10, "no anti-aliased edge pixels ({partial})");
    }

    #[test]
    fn compose_sizes_cells_and_titles() {
        let cell = |w, h| Cell { image: RgbaImage::new(w, h), label: "a".into(), figures: "b".into() };
        let img = compose("title", &[vec![cell(50, 40), cell(60, 30)], vec![cell(10, 10)]]);
        assert!(img.width() >= 2 * 60 + 3 * GAP);
        assert!(img.height() > 2 * 40);
    }
}
