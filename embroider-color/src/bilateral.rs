//! The optional edge-preserving denoiser of section 4.3 ("we provide the option to denoise
//! the image using a bilateral filter [TM98]").
//!
//! Tomasi and Manduchi's filter: each pixel becomes the average of its neighbours weighted
//! by a spatial Gaussian and a Gaussian of the colour difference, so noise is smoothed while
//! edges, where the colour jumps, are kept. Here the neighbourhood is restricted to the
//! region's own pixels, so colours from across the outline never leak in, and the colour
//! difference is measured in gamma-encoded sRGB, which is closer to perceptual spacing than
//! linear light.

use crate::mask::PixelMask;
use crate::par;
use embroider_core::Error as CoreError;
use embroider_core::internals::{require_positive, require_range};
use image::RgbImage;
use std::cmp::Ordering;
use std::ops::Range;

/// Parameters of the bilateral filter. The paper gives none; the defaults are chosen on the
/// synthetic noise tests described in `docs/color.md`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[non_exhaustive]
pub struct BilateralParams {
    /// Standard deviation of the spatial Gaussian, in pixels; the window reaches
    /// `ceil(2 sigma)` pixels to each side. Default: 2.0 px. Range `(0, 8]`.
    pub sigma_spatial: f64,
    /// Standard deviation of the range Gaussian, as a Euclidean distance of 8-bit sRGB
    /// triples divided by 255 (so 0.1 is about 25 codes). Default: 0.1. Range `(0, 2]`.
    pub sigma_range: f64,
}

impl Default for BilateralParams {
    fn default() -> BilateralParams {
        BilateralParams::DEFAULT
    }
}

embroider_core::setters!(BilateralParams {
    with_sigma_spatial => sigma_spatial: f64,
    with_sigma_range => sigma_range: f64,
});

impl BilateralParams {
    /// The defaults written on each field.
    pub const DEFAULT: BilateralParams = BilateralParams {
        sigma_spatial: 2.0,
        sigma_range: 0.1,
    };

    /// Rejects NaN, non-positive and oversized values.
    pub fn validate(&self) -> Result<(), CoreError> {
        require_positive("sigma_spatial", self.sigma_spatial)?;
        require_range("sigma_spatial", self.sigma_spatial, 0.0, 8.0)?;
        require_positive("sigma_range", self.sigma_range)?;
        require_range("sigma_range", self.sigma_range, 0.0, 2.0)
    }
}

/// Filters the mask's pixels; returns their filtered colours in the mask's box layout
/// (entries outside the mask hold the unfiltered pixel, and are not used).
///
/// The filter runs separably, a horizontal pass and then a vertical one, each with the
/// range weight taken against the pass's own centre colour (the separable approximation of
/// Pham and van Vliet, ICME 2005): `2 (2r + 1)` taps per pixel instead of `(2r + 1)^2`,
/// with the same edge-preserving behaviour on the evaluation of `docs/color.md`.
///
/// For speed (all of it exact, so the output is bit-identical to the per-pixel formula,
/// which a unit test checks):
/// * the colour planes are stored separately as `f32` and each pass loops over a row one
///   tap offset at a time, so the compiler vectorises the loops; the range Gaussian
///   `exp(-x)` is evaluated as `(1 - x / 256)^256` (eight squarings, within 3 % of the
///   exponential wherever the weight exceeds 0.02, exactly 1 at `x = 0`, and 0 beyond
///   `x = 256`);
/// * the range weight of a pair of pixels is symmetric (the squared difference is the
///   same either way round, exactly), so it is computed once per pair and used by both
///   pixels: `r` range weights per pixel and pass instead of `2r + 1`; the centre tap's is
///   exactly 1 and is not computed; the spatial weights are a table;
/// * the two passes are fused and streamed: each row is converted to `f32` once, filtered
///   horizontally into a ring of `2r + 1` rows, and the vertical pass reads that ring, so
///   the working set stays in cache and no image-sized float buffer is allocated;
/// * each row is computed only from its first to its last mask pixel, the other outputs
///   meeting weight 0 in the next pass;
/// * the rows are split into bands shared by at most `threads` threads; a band recomputes
///   the `r` horizontal rows it shares with its neighbour, with the same arithmetic in the
///   same order, and every output pixel is written by exactly one band, so the output is
///   the same whatever the number of threads.
pub(crate) fn filter(
    image: &RgbImage,
    mask: &PixelMask,
    params: &BilateralParams,
    threads: usize,
) -> Vec<[u8; 3]> {
    let (w, h) = (mask.width() as usize, mask.height() as usize);
    let r = (2.0 * params.sigma_spatial).ceil() as usize;
    let spatial: Vec<f32> = (0..=2 * r)
        .map(|i| {
            let d = i as f64 - r as f64;
            (-(d * d) / (2.0 * params.sigma_spatial * params.sigma_spatial)).exp() as f32
        })
        .collect();
    let s255 = params.sigma_range * 255.0;
    let kernel = Kernel {
        w,
        h,
        r,
        spatial: &spatial,
        k: (1.0 / (2.0 * s255 * s255 * 256.0)) as f32,
        raw: image.as_raw(),
        iw: image.width() as usize,
        x0: mask.x0() as usize,
        y0: mask.y0() as usize,
        inside: mask.inside(),
    };
    let mut out = vec![[0u8; 3]; w * h];
    // Four bands per thread, so that the queue of `map_blocks_mut` can balance them; the
    // output does not depend on the bands.
    let band = h.div_ceil(4 * threads.max(1));
    par::map_blocks_mut(&mut out, w, h, band, threads, |rows, out| {
        kernel.band(rows.start, out);
    });
    out
}

struct Kernel<'a> {
    /// The mask's box.
    w: usize,
    h: usize,
    /// Window radius.
    r: usize,
    spatial: &'a [f32],
    /// `1 / (2 sigma_range^2 256)`, sigma in 8-bit codes.
    k: f32,
    /// The image's interleaved bytes and width, and the box's corner in it.
    raw: &'a [u8],
    iw: usize,
    x0: usize,
    y0: usize,
    /// The mask over the box.
    inside: &'a [bool],
}

/// One tap of a pass over a row, aligned with the output row: the three colour planes, the
/// mask, the range weights against the centre (`None` for the centre tap itself, whose
/// range weight is exactly 1) and the spatial weight.
type Tap<'a> = ([&'a [f32]; 3], &'a [f32], Option<&'a [f32]>, f32);

/// Where a filtered row goes.
enum Dst<'a> {
    /// Float planes (the horizontal pass).
    Planes([&'a mut [f32]; 3]),
    /// Final 8-bit colours, written only inside the mask (the vertical pass).
    Bytes(&'a mut [[u8; 3]], &'a [bool]),
}

/// One row of three colour planes and the mask (1 inside, 0 outside; it multiplies the
/// weights so the loops do not branch).
struct Row {
    c: [Vec<f32>; 3],
    m: Vec<f32>,
}

impl Row {
    fn zeros(n: usize) -> Row {
        Row {
            c: [vec![0.0; n], vec![0.0; n], vec![0.0; n]],
            m: vec![0.0; n],
        }
    }

    /// The `n` colour values from `at`.
    #[inline(always)]
    fn colours(&self, at: usize, n: usize) -> [&[f32]; 3] {
        [
            &self.c[0][at..at + n],
            &self.c[1][at..at + n],
            &self.c[2][at..at + n],
        ]
    }
}

impl Kernel<'_> {
    /// Filters the rows `y0..` of the box whose output is `out` (whole rows).
    ///
    /// Rows are indexed with `r` rows of padding above the box (padded row `Y` is box row
    /// `Y - r`); padding rows are the zero row, outside the mask. The range weight of a
    /// pair of pixels is symmetric (the squared colour difference is the same either way
    /// round, exactly), so it is computed once per pair and used by both pixels: per pass
    /// `r` range weights per pixel instead of `2r + 1`.
    fn band(&self, y0: usize, out: &mut [[u8; 3]]) {
        let (w, h, r) = (self.w, self.h, self.r);
        let y1 = y0 + out.len() / w;
        // The input row with r columns of zero padding on each side (outside the mask),
        // and its range weights: `hr[d - 1][j]` pairs padded columns j and j + d.
        let pw = w + 2 * r;
        let mut src = Row::zeros(pw);
        let mut hr: Vec<Vec<f32>> = (1..=r).map(|d| vec![0.0; pw - d]).collect();
        // Horizontally filtered rows: padded row Y at slot Y % (2r + 1).
        let mut mid: Vec<Row> = (0..=2 * r).map(|_| Row::zeros(w)).collect();
        let zero = Row::zeros(w);
        // Vertical range weights: `vr[Y % (r + 1)][d - 1]` pairs padded rows Y and Y + d.
        let mut vr: Vec<Vec<Vec<f32>>> = (0..=r).map(|_| vec![vec![0.0; w]; r]).collect();
        let mut acc = Acc::default();
        let mut next_mid = y0.max(r);
        let mut next_vr = y0;
        for y in y0 + r..y1 + r {
            while next_vr <= y {
                // The pairs of row next_vr need the rows up to next_vr + r.
                while next_mid < (h + r).min(next_vr + r + 1) {
                    self.horizontal(
                        next_mid - r,
                        &mut src,
                        &mut hr,
                        &mut acc,
                        &mut mid[next_mid % (2 * r + 1)],
                    );
                    next_mid += 1;
                }
                let a = self.padded(&mid, &zero, next_vr).colours(0, w);
                for (d, dst) in vr[next_vr % (r + 1)].iter_mut().enumerate() {
                    let b = self.padded(&mid, &zero, next_vr + d + 1).colours(0, w);
                    self.range_row(a, b, dst);
                }
                next_vr += 1;
            }
            let taps = self.vertical_taps(y, &mid, &zero, &vr);
            let centre = self.padded(&mid, &zero, y);
            let by = y - r;
            let row_out = &mut out[(by - y0) * w..(by - y0 + 1) * w];
            // Pixels outside the mask keep their colour.
            self.copy_unfiltered(by, row_out);
            let inside = &self.inside[by * w..(by + 1) * w];
            self.row(
                self.span(by),
                centre.colours(0, w),
                &taps,
                &mut acc,
                Dst::Bytes(row_out, inside),
            );
        }
    }

    /// Padded row `yy` of the horizontally filtered rows: slot `yy % (2r + 1)` of `mid`,
    /// or the zero row for the padding above and below the box.
    fn padded<'m>(&self, mid: &'m [Row], zero: &'m Row, yy: usize) -> &'m Row {
        let (h, r) = (self.h, self.r);
        if yy < r || yy >= h + r {
            zero
        } else {
            &mid[yy % (2 * r + 1)]
        }
    }

    /// The taps of the vertical pass for padded row `y`: the rows `y - r ..= y + r` of
    /// the ring `mid` and their range weights against row `y` from `vr` (see
    /// [`Kernel::band`]).
    fn vertical_taps<'m>(
        &self,
        y: usize,
        mid: &'m [Row],
        zero: &'m Row,
        vr: &'m [Vec<Vec<f32>>],
    ) -> Vec<Tap<'m>> {
        let r = self.r;
        (self.spatial.iter().enumerate())
            .map(|(o, &s)| {
                let row = self.padded(mid, zero, y + o - r);
                let rw = match o.cmp(&r) {
                    Ordering::Less => Some(&vr[(y - (r - o)) % (r + 1)][r - o - 1][..]),
                    Ordering::Equal => None,
                    Ordering::Greater => Some(&vr[y % (r + 1)][o - r - 1][..]),
                };
                (row.colours(0, self.w), &row.m[..], rw, s)
            })
            .collect()
    }

    /// Box row `by` of the image, unfiltered, into `row_out`.
    fn copy_unfiltered(&self, by: usize, row_out: &mut [[u8; 3]]) {
        let w = self.w;
        let o = 3 * ((by + self.y0) * self.iw + self.x0);
        for (d, p) in row_out
            .iter_mut()
            .zip(self.raw[o..o + 3 * w].chunks_exact(3))
        {
            *d = [p[0], p[1], p[2]];
        }
    }

    /// The horizontal pass over box row `y`, into `dst`.
    fn horizontal(
        &self,
        y: usize,
        src: &mut Row,
        hr: &mut [Vec<f32>],
        acc: &mut Acc,
        dst: &mut Row,
    ) {
        let (w, r) = (self.w, self.r);
        self.load(y, src);
        let span = self.span(y);
        // The pairs reaching the span: padded columns span.start.. up to span.end + r.
        for (d, out) in hr.iter_mut().enumerate() {
            let n = (span.end + r).min(out.len()).saturating_sub(span.start);
            let a = span.start;
            self.range_row(
                src.colours(a, n),
                src.colours(a + d + 1, n),
                &mut out[a..a + n],
            );
        }
        dst.m.copy_from_slice(&src.m[r..r + w]);
        let taps: Vec<Tap<'_>> = (self.spatial.iter().enumerate())
            .map(|(o, &s)| {
                let rw = match o.cmp(&r) {
                    Ordering::Less => Some(&hr[r - o - 1][o..o + w]),
                    Ordering::Equal => None,
                    Ordering::Greater => Some(&hr[o - r - 1][r..r + w]),
                };
                (src.colours(o, w), &src.m[o..o + w], rw, s)
            })
            .collect();
        let [d0, d1, d2] = &mut dst.c;
        self.row(
            span,
            src.colours(r, w),
            &taps,
            acc,
            Dst::Planes([d0, d1, d2]),
        );
    }

    /// Range weights of the pixel pairs `(a[i], b[i])`.
    fn range_row(&self, a: [&[f32]; 3], b: [&[f32]; 3], out: &mut [f32]) {
        let n = out.len();
        let (a0, a1, a2) = (&a[0][..n], &a[1][..n], &a[2][..n]);
        let (b0, b1, b2) = (&b[0][..n], &b[1][..n], &b[2][..n]);
        for i in 0..n {
            // The tap minus the centre, as in the direct formula; the sign does not
            // change the square.
            let d0 = b0[i] - a0[i];
            let d1 = b1[i] - a1[i];
            let d2 = b2[i] - a2[i];
            out[i] = self.range(d0 * d0 + d1 * d1 + d2 * d2);
        }
    }

    /// The columns from the first to the last mask pixel of box row `y` (empty if none).
    fn span(&self, y: usize) -> Range<usize> {
        let row = &self.inside[y * self.w..(y + 1) * self.w];
        match (row.iter().position(|&b| b), row.iter().rposition(|&b| b)) {
            (Some(a), Some(b)) => a..b + 1,
            _ => 0..0,
        }
    }

    /// Box row `y` into the middle of the padded row `src`.
    fn load(&self, y: usize, src: &mut Row) {
        let (w, r) = (self.w, self.r);
        let o = 3 * ((y + self.y0) * self.iw + self.x0);
        let pix = &self.raw[o..o + 3 * w];
        let [s0, s1, s2] = &mut src.c;
        for ((((p, a), b), c), (m, &inside)) in pix
            .chunks_exact(3)
            .zip(&mut s0[r..r + w])
            .zip(&mut s1[r..r + w])
            .zip(&mut s2[r..r + w])
            .zip(
                src.m[r..r + w]
                    .iter_mut()
                    .zip(&self.inside[y * w..(y + 1) * w]),
            )
        {
            *a = f32::from(p[0]);
            *b = f32::from(p[1]);
            *c = f32::from(p[2]);
            *m = f32::from(u8::from(inside));
        }
    }

    /// `exp(-dd / (2 sigma^2))` as `(1 - dd k)^256`.
    #[inline(always)]
    fn range(&self, dd: f32) -> f32 {
        let mut t = (1.0 - dd * self.k).max(0.0);
        for _ in 0..8 {
            t *= t;
        }
        t
    }

    /// Filters one row, one tap at a time over the whole row (simple loops over slices,
    /// which the compiler vectorises), accumulating in `acc`; every pixel still sums its
    /// taps in the same order, so the result is that of the per-pixel formula.
    ///
    /// Only the columns `span` are computed (the row's mask pixels lie there): the other
    /// outputs are never read with a nonzero weight, so they may hold any finite value.
    fn row(
        &self,
        span: Range<usize>,
        c: [&[f32]; 3],
        taps: &[Tap<'_>],
        acc: &mut Acc,
        dst: Dst<'_>,
    ) {
        let (lo, n) = (span.start, span.len());
        let [a0, a1, a2, ws] = &mut acc.0;
        for a in [&mut *a0, &mut *a1, &mut *a2, &mut *ws] {
            a.resize(n, 0.0);
        }
        let (a0, a1, a2, ws) = (&mut a0[..n], &mut a1[..n], &mut a2[..n], &mut ws[..n]);
        for (k, &(v, m, rw, s)) in taps.iter().enumerate() {
            let v = [
                &v[0][span.clone()],
                &v[1][span.clone()],
                &v[2][span.clone()],
            ];
            let m = &m[span.clone()];
            // The first tap stores instead of adding to zero (the same value: its terms
            // are not negative, and 0 + x = x exactly).
            let a = [&mut *a0, &mut *a1, &mut *a2, &mut *ws];
            match (rw, k == 0) {
                (Some(rw), true) => tap::<true, false>(s, m, &rw[span.clone()], v, a),
                (Some(rw), false) => tap::<false, false>(s, m, &rw[span.clone()], v, a),
                (None, true) => tap::<true, true>(s, m, m, v, a),
                (None, false) => tap::<false, true>(s, m, m, v, a),
            }
        }
        // Pixels without weight keep their value, and so do those whose weight is below
        // the smallest normal float, where 1 / ws would overflow: their output must stay
        // finite, as it meets weight 0 in the next pass, and 0 x inf is NaN. Only pixels
        // outside the mask can have such weights (a mask pixel's own tap weighs 1).
        let c = [&c[0][lo..lo + n], &c[1][lo..lo + n], &c[2][lo..lo + n]];
        let a = [&a0[..], &a1[..], &a2[..]];
        match dst {
            Dst::Planes(o) => write_planes(o, lo, ws, a, c),
            Dst::Bytes(out, inside) => {
                write_bytes(&mut out[lo..lo + n], &inside[lo..lo + n], ws, a, c)
            }
        }
    }
}

/// The reciprocal of a pixel's weight sum `ws`, and whether the pixel keeps its own
/// value instead (a weight below the smallest normal float, see [`Kernel::row`]).
#[inline(always)]
fn normaliser(ws: f32) -> (f32, bool) {
    let inv = if ws >= f32::MIN_POSITIVE {
        1.0 / ws
    } else {
        0.0
    };
    (inv, ws < f32::MIN_POSITIVE)
}

/// The horizontal pass's output: the sums `a` over the weights `ws`, or the centre
/// colours `c`, into the planes `o` from column `lo`.
#[inline(always)]
fn write_planes(o: [&mut [f32]; 3], lo: usize, ws: &[f32], a: [&[f32]; 3], c: [&[f32]; 3]) {
    let n = ws.len();
    let [o0, o1, o2] = o;
    let (o0, o1, o2) = (
        &mut o0[lo..lo + n],
        &mut o1[lo..lo + n],
        &mut o2[lo..lo + n],
    );
    let (a0, a1, a2) = (&a[0][..n], &a[1][..n], &a[2][..n]);
    let (c0, c1, c2) = (&c[0][..n], &c[1][..n], &c[2][..n]);
    for i in 0..n {
        let (inv, keep) = normaliser(ws[i]);
        o0[i] = if keep { c0[i] } else { a0[i] * inv };
        o1[i] = if keep { c1[i] } else { a1[i] * inv };
        o2[i] = if keep { c2[i] } else { a2[i] * inv };
    }
}

/// The vertical pass's output: the sums `a` over the weights `ws`, or the centre colours
/// `c`, rounded to 8 bits into `out` where `inside` holds.
#[inline(always)]
fn write_bytes(out: &mut [[u8; 3]], inside: &[bool], ws: &[f32], a: [&[f32]; 3], c: [&[f32]; 3]) {
    let n = ws.len();
    let (out, inside) = (&mut out[..n], &inside[..n]);
    let (a0, a1, a2) = (&a[0][..n], &a[1][..n], &a[2][..n]);
    let (c0, c1, c2) = (&c[0][..n], &c[1][..n], &c[2][..n]);
    for i in 0..n {
        if inside[i] {
            let (inv, keep) = normaliser(ws[i]);
            let res = [
                if keep { c0[i] } else { a0[i] * inv },
                if keep { c1[i] } else { a1[i] * inv },
                if keep { c2[i] } else { a2[i] * inv },
            ];
            // Values lie in [0, 255]: adding 0.5 and truncating rounds.
            out[i] = [
                (res[0] + 0.5) as u8,
                (res[1] + 0.5) as u8,
                (res[2] + 0.5) as u8,
            ];
        }
    }
}

/// Adds one tap to the accumulators `a` (three colour sums and the weight sum), or stores
/// it when `FIRST`. The weight is `s m rw`, or `s m` for the `CENTRE` tap, whose range
/// weight is exp(0) = 1 exactly.
#[inline(always)]
fn tap<const FIRST: bool, const CENTRE: bool>(
    s: f32,
    m: &[f32],
    rw: &[f32],
    v: [&[f32]; 3],
    a: [&mut [f32]; 4],
) {
    let n = m.len();
    let (rw, v0, v1, v2) = (&rw[..n], &v[0][..n], &v[1][..n], &v[2][..n]);
    let [a0, a1, a2, ws] = a;
    let (a0, a1, a2, ws) = (&mut a0[..n], &mut a1[..n], &mut a2[..n], &mut ws[..n]);
    for i in 0..n {
        let wgt = if CENTRE { s * m[i] } else { s * m[i] * rw[i] };
        if FIRST {
            a0[i] = wgt * v0[i];
            a1[i] = wgt * v1[i];
            a2[i] = wgt * v2[i];
            ws[i] = wgt;
        } else {
            a0[i] += wgt * v0[i];
            a1[i] += wgt * v1[i];
            a2[i] += wgt * v2[i];
            ws[i] += wgt;
        }
    }
}

/// Per-row accumulators of the three colour sums and the weight sum.
#[derive(Default)]
struct Acc([Vec<f32>; 4]);

#[cfg(test)]
mod tests;
