//! Steps 5 and 6 of the tone extraction: the layers (flat, or the dominant end as the
//! background) with the rule giving each pixel's `t`, and the tone grid with its ring of
//! neighbour means.

use super::BoxPixels;
use super::axis::{Ends, Projection};
use crate::color::Color;
use crate::mask::PixelMask;
use crate::par::{self, BLOCK_ROWS};
use embroider_core::{GridSpec, ScalarGrid, pt};

/// How a pixel's tone `t` follows from its projection `p`.
#[derive(Debug, Clone, Copy)]
pub(super) enum ToneRule {
    /// A flat region: `t = 0`.
    Flat,
    /// `t = (p - p_lo) / (p_hi - p_lo)`, exactly 0 at the pixels that define `p_lo`;
    /// `inv` is `1 / (p_hi - p_lo)`.
    FromLo { p_lo: f64, inv: f64 },
    /// `t = (p_hi - p) / (p_hi - p_lo)`, when the far end is the background.
    FromHi { p_hi: f64, inv: f64 },
}

impl ToneRule {
    /// `t` of the pixel of colour `c`, clamped to `[0, 1]`.
    pub(super) fn t(&self, proj: &Projection, c: &[u8; 3]) -> f64 {
        match *self {
            ToneRule::Flat => 0.0,
            ToneRule::FromLo { p_lo, inv } => ((proj.at(c) - p_lo) * inv).clamp(0.0, 1.0),
            ToneRule::FromHi { p_hi, inv } => ((p_hi - proj.at(c)) * inv).clamp(0.0, 1.0),
        }
    }
}

/// Steps 5 and 6's outcome: the background, the foreground (none for a flat region),
/// the mean `t` over the region and its rule.
pub(super) struct Layers {
    pub(super) s1: Color,
    pub(super) s2: Option<Color>,
    pub(super) foreground_share: f64,
    pub(super) rule: ToneRule,
}

impl Layers {
    /// Step 5: a flat region is one colour, its mean, with `t = 0`.
    pub(super) fn flat(mean: Color) -> Layers {
        Layers {
            s1: mean,
            s2: None,
            foreground_share: 0.0,
            rule: ToneRule::Flat,
        }
    }
}

/// Step 6: the end whose colour dominates the region's `pixels` pixels (those `inside`
/// holds; mean `t <= 0.5`) is the background `s1`, the other the foreground `s2`.
pub(super) fn two_layers(
    px: &BoxPixels<'_>,
    inside: &[bool],
    pixels: usize,
    proj: &Projection,
    ends: &Ends,
) -> Layers {
    let inv = 1.0 / (ends.p_hi - ends.p_lo);
    let rising = ToneRule::FromLo {
        p_lo: ends.p_lo,
        inv,
    };
    let parts = par::map_blocks(px.h, BLOCK_ROWS, px.threads, |rows| {
        px.selected(inside, rows)
            .map(|c| rising.t(proj, c))
            .sum::<f64>()
    });
    let share = parts.iter().sum::<f64>() / pixels as f64;
    if share > 0.5 {
        // The far end dominates: it becomes the background s1 and t flips, computed
        // from that end so that its pixels get exactly 0.
        Layers {
            s1: ends.hi,
            s2: Some(ends.lo),
            foreground_share: 1.0 - share,
            rule: ToneRule::FromHi {
                p_hi: ends.p_hi,
                inv,
            },
        }
    } else {
        Layers {
            s1: ends.lo,
            s2: Some(ends.hi),
            foreground_share: share,
            rule: rising,
        }
    }
}

/// The tone grid of `mask` (see [`RegionTone::tone`](super::RegionTone::tone)): the box
/// plus 2 nodes on every side, node `(i, j)` at the centre of box pixel `(i - 2, j - 2)`,
/// the mask's nodes holding `tone(k)` of box pixel `k` (row-major) and the ring around
/// them the mean of their neighbours ([`tone_row`]).
pub(crate) fn tone_grid(
    mask: &PixelMask,
    threads: usize,
    tone: impl Fn(usize) -> f64 + Sync,
) -> ScalarGrid {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let (gw, gh) = (w + 4, h + 4);
    // Every node is written here, so the grid starts as zeros (untouched pages, filled by
    // the threads that write them).
    let mut values = vec![0.0f64; gw * gh];
    // The mask padded by 2 on every side, in grid layout.
    let mut pad = vec![false; gw * gh];
    for (y, row) in mask.inside().chunks_exact(w).enumerate() {
        pad[(y + 2) * gw + 2..(y + 2) * gw + 2 + w].copy_from_slice(row);
    }
    par::map_blocks_mut(&mut values, gw, gh, BLOCK_ROWS, threads, |rows, g| {
        for (gy, g) in rows.zip(g.chunks_exact_mut(gw)) {
            tone_row(g, gy, &pad, gw, |gx, gy| tone((gy - 2) * w + gx - 2));
        }
    });
    let spec = GridSpec {
        origin: pt(f64::from(mask.x0()) - 1.5, f64::from(mask.y0()) - 1.5),
        spacing: 1.0,
        nx: gw,
        ny: gh,
    };
    ScalarGrid { spec, values }
}

/// Grid row `gy` of the tone (node `(gx, gy)` is box pixel `(gx - 2, gy - 2)`; `pad` is
/// the mask in grid layout, false on the 2-node margin): mask nodes hold `t` of their
/// pixel (`tone(gx, gy)`), the ring of nodes just outside the mask the mean of their
/// 8-neighbours in the mask (so bilinear lookups reach the outline), every other node NaN.
/// The neighbours are summed in a fixed order, so every node is a function of the input
/// alone.
fn tone_row(g: &mut [f64], gy: usize, pad: &[bool], gw: usize, tone: impl Fn(usize, usize) -> f64) {
    let gh = pad.len() / gw;
    // The outermost rows and columns have no mask neighbour (the margin is 2 nodes wide).
    if gy == 0 || gy + 1 >= gh {
        g.fill(f64::NAN);
        return;
    }
    let (up, row, down) = (
        &pad[(gy - 1) * gw..gy * gw],
        &pad[gy * gw..(gy + 1) * gw],
        &pad[(gy + 1) * gw..(gy + 2) * gw],
    );
    for (gx, o) in g.iter_mut().enumerate() {
        if row[gx] {
            *o = tone(gx, gy);
            continue;
        }
        *o = f64::NAN;
        if gx == 0 || gx + 1 >= gw {
            continue;
        }
        let near = [
            (up[gx - 1], gx - 1, gy - 1),
            (up[gx], gx, gy - 1),
            (up[gx + 1], gx + 1, gy - 1),
            (row[gx - 1], gx - 1, gy),
            (row[gx + 1], gx + 1, gy),
            (down[gx - 1], gx - 1, gy + 1),
            (down[gx], gx, gy + 1),
            (down[gx + 1], gx + 1, gy + 1),
        ];
        if near.iter().any(|n| n.0) {
            let (mut s, mut c) = (0.0, 0u32);
            for &(inside, nx, ny) in &near {
                if inside {
                    s += tone(nx, ny);
                    c += 1;
                }
            }
            *o = s / f64::from(c);
        }
    }
}
