//! The pixels of an image that belong to a region.
//!
//! Coordinates follow Labelme: continuous pixel coordinates, pixel `(i, j)` covers
//! `[i, i + 1) x [j, j + 1)` and its centre is `(i + 0.5, j + 0.5)`. A pixel belongs to the
//! region when its centre lies inside the outline (scanline rule, even-odd, half-open in x
//! so that two regions sharing an edge never both claim a pixel).

use crate::error::Error;
use embroider_core::Region;

/// The pixels whose centres lie inside a region's outline, over the tight box of those
/// pixels, clipped to the image. Built only by [`PixelMask::rasterize`], so the box always
/// lies inside the image and holds at least one pixel.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct PixelMask {
    x0: u32,
    y0: u32,
    width: u32,
    height: u32,
    image_width: u32,
    image_height: u32,
    inside: Vec<bool>,
}

impl PixelMask {
    /// Image column of the box's first column.
    pub fn x0(&self) -> u32 {
        self.x0
    }

    /// Image row of the box's first row.
    pub fn y0(&self) -> u32 {
        self.y0
    }

    /// Columns in the box.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Rows in the box.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// Width and height of the image the mask was built for.
    pub fn image_size(&self) -> (u32, u32) {
        (self.image_width, self.image_height)
    }

    /// Row-major membership over the box, `width * height` entries, index
    /// `(y - y0) * width + (x - x0)`.
    pub fn inside(&self) -> &[bool] {
        &self.inside
    }

    /// Rasterises `region` (in pixel coordinates) over an image of the given size.
    ///
    /// Fails with [`Error::EmptyMask`] when no pixel centre of the image lies inside, and
    /// with [`Error::EmptyImage`] for an image without pixels.
    pub fn rasterize(
        region: &Region,
        image_width: u32,
        image_height: u32,
    ) -> Result<PixelMask, Error> {
        if image_width == 0 || image_height == 0 {
            return Err(Error::EmptyImage {
                width: image_width,
                height: image_height,
            });
        }
        let bb = region.bbox();
        let empty = || Error::EmptyMask {
            width: image_width,
            height: image_height,
            x0: bb.min.x,
            y0: bb.min.y,
            x1: bb.max.x,
            y1: bb.max.y,
        };
        // Rows whose centre line y = j + 0.5 can meet the outline.
        let j_lo = (bb.min.y - 0.5).ceil().max(0.0);
        let j_hi = (bb.max.y - 0.5).floor().min(f64::from(image_height) - 1.0);
        if j_hi < j_lo {
            return Err(empty());
        }
        let (j_lo, j_hi) = (j_lo as u32, j_hi as u32);
        // Spans per row, as half-open column ranges [a, b).
        let mut spans: Vec<(u32, u32, u32)> = Vec::new();
        let mut xs: Vec<f64> = Vec::new();
        for j in j_lo..=j_hi {
            let y = f64::from(j) + 0.5;
            xs.clear();
            // Every ring's edges: the even-odd rule leaves the holes out.
            for (a, b) in region.edges() {
                // Half-open in y: a vertex exactly on the line counts for one edge only.
                if (a.y > y) != (b.y > y) {
                    xs.push(a.x + (y - a.y) / (b.y - a.y) * (b.x - a.x));
                }
            }
            xs.sort_by(f64::total_cmp);
            for pair in xs.chunks_exact(2) {
                // Pixel i is inside when pair[0] <= i + 0.5 < pair[1].
                let a = (pair[0] - 0.5).ceil().max(0.0);
                let b = (pair[1] - 0.5).ceil().min(f64::from(image_width));
                if b > a {
                    spans.push((j, a as u32, b as u32));
                }
            }
        }
        if spans.is_empty() {
            return Err(empty());
        }
        let x0 = spans.iter().map(|s| s.1).min().unwrap_or(0);
        let x1 = spans.iter().map(|s| s.2).max().unwrap_or(0);
        let y0 = spans.first().map_or(0, |s| s.0);
        let y1 = spans.last().map_or(0, |s| s.0) + 1;
        let (width, height) = (x1 - x0, y1 - y0);
        let mut inside = vec![false; width as usize * height as usize];
        for &(j, a, b) in &spans {
            let row = (j - y0) as usize * width as usize;
            inside[row + (a - x0) as usize..row + (b - x0) as usize].fill(true);
        }
        Ok(PixelMask {
            x0,
            y0,
            width,
            height,
            image_width,
            image_height,
            inside,
        })
    }

    /// Number of pixels in the mask.
    pub fn count(&self) -> usize {
        self.inside.iter().filter(|&&b| b).count()
    }

    /// Whether image pixel `(x, y)` belongs to the mask.
    pub fn contains(&self, x: i64, y: i64) -> bool {
        let (lx, ly) = (x - i64::from(self.x0), y - i64::from(self.y0));
        if lx < 0 || ly < 0 || lx >= i64::from(self.width) || ly >= i64::from(self.height) {
            return false;
        }
        self.inside[ly as usize * self.width as usize + lx as usize]
    }

    /// The mask without its pixels that touch (8-neighbourhood) a pixel of the image outside
    /// the mask, applied `steps` times. Neighbours beyond the image border do not count:
    /// the image edge is not a colour boundary. Used to keep the colour statistics off the
    /// outline, where pixels mix in the neighbouring region's colour (anti-aliasing in the
    /// image, or an outline drawn a pixel off).
    pub fn eroded(&self, steps: u32) -> PixelMask {
        let (w, h) = (self.width as usize, self.height as usize);
        let (pw, ph) = (w + 2, h + 2);
        // Padded copy: the ring around the box is "inside" where it lies beyond the image
        // (no colour boundary there) and outside where it is image.
        let left_open = self.x0 == 0;
        let top_open = self.y0 == 0;
        let right_open = self.x0 + self.width == self.image_width;
        let bottom_open = self.y0 + self.height == self.image_height;
        let mut cur = vec![false; pw * ph];
        for (x, c) in cur[..pw].iter_mut().enumerate() {
            *c = top_open || (x == 0 && left_open) || (x == pw - 1 && right_open);
        }
        for (x, c) in cur[(ph - 1) * pw..].iter_mut().enumerate() {
            *c = bottom_open || (x == 0 && left_open) || (x == pw - 1 && right_open);
        }
        for (row, src) in cur[pw..(ph - 1) * pw]
            .chunks_exact_mut(pw)
            .zip(self.inside.chunks_exact(w))
        {
            row[0] = left_open;
            row[1..=w].copy_from_slice(src);
            row[pw - 1] = right_open;
        }
        let mut horiz = vec![false; pw * ph];
        for _ in 0..steps {
            // A 3 x 3 minimum as two 3-tap passes; the padding ring itself stays fixed.
            for (row, out) in cur.chunks_exact(pw).zip(horiz.chunks_exact_mut(pw)) {
                out[0] = row[0];
                out[pw - 1] = row[pw - 1];
                for (o, ((a, b), c)) in out[1..pw - 1]
                    .iter_mut()
                    .zip(row.iter().zip(&row[1..]).zip(&row[2..]))
                {
                    *o = *a & *b & *c;
                }
            }
            for y in 1..ph - 1 {
                let (above, here, below) = (
                    &horiz[(y - 1) * pw..y * pw],
                    &horiz[y * pw..(y + 1) * pw],
                    &horiz[(y + 1) * pw..(y + 2) * pw],
                );
                let out = &mut cur[y * pw + 1..(y + 1) * pw - 1];
                for (o, ((a, b), c)) in out
                    .iter_mut()
                    .zip(above[1..].iter().zip(&here[1..]).zip(&below[1..]))
                {
                    *o = *a & *b & *c;
                }
            }
        }
        let mut inside = vec![false; w * h];
        for (dst, row) in inside.chunks_exact_mut(w).zip(cur[pw..].chunks_exact(pw)) {
            dst.copy_from_slice(&row[1..=w]);
        }
        PixelMask {
            x0: self.x0,
            y0: self.y0,
            width: self.width,
            height: self.height,
            image_width: self.image_width,
            image_height: self.image_height,
            inside,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use embroider_core::pt;

    fn rect(x0: f64, y0: f64, x1: f64, y1: f64) -> Region {
        Region::new(vec![pt(x0, y0), pt(x1, y0), pt(x1, y1), pt(x0, y1)]).unwrap()
    }

    #[test]
    fn pixel_aligned_rectangle_holds_exactly_its_pixels() {
        let m = PixelMask::rasterize(&rect(2.0, 3.0, 7.0, 5.0), 10, 10).unwrap();
        assert_eq!((m.x0, m.y0, m.width, m.height), (2, 3, 5, 2));
        assert_eq!(m.count(), 10);
        assert!(m.contains(2, 3) && m.contains(6, 4));
        assert!(!m.contains(7, 4) && !m.contains(1, 3));
    }

    #[test]
    fn neighbours_sharing_an_edge_partition_the_pixels() {
        let a = PixelMask::rasterize(&rect(0.0, 0.0, 4.3, 6.0), 10, 10).unwrap();
        let b = PixelMask::rasterize(&rect(4.3, 0.0, 9.0, 6.0), 10, 10).unwrap();
        for x in 0..10 {
            for y in 0..6 {
                assert!(!(a.contains(x, y) && b.contains(x, y)));
                assert_eq!(a.contains(x, y) || b.contains(x, y), x < 9);
            }
        }
    }

    #[test]
    fn clipped_to_image_and_empty_outside() {
        let m = PixelMask::rasterize(&rect(-5.0, -5.0, 3.0, 2.0), 4, 4).unwrap();
        assert_eq!((m.x0, m.y0, m.width, m.height), (0, 0, 3, 2));
        assert!(matches!(
            PixelMask::rasterize(&rect(20.0, 20.0, 30.0, 30.0), 4, 4),
            Err(Error::EmptyMask { .. })
        ));
        // A sliver between pixel centres.
        assert!(PixelMask::rasterize(&rect(1.6, 0.0, 2.4, 4.0), 4, 4).is_err());
    }

    #[test]
    fn erosion_spares_the_image_border() {
        let m = PixelMask::rasterize(&rect(0.0, 0.0, 6.0, 6.0), 10, 6).unwrap();
        let e = m.eroded(1);
        // Column 5 touches column 6 (outside the mask, inside the image): removed. Rows 0
        // and 5 touch only the image border: kept.
        assert!(e.contains(0, 0) && e.contains(4, 5));
        assert!(!e.contains(5, 2));
        assert_eq!(e.count(), 30);
    }
}
