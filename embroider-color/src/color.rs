//! Colours, and the two measures the paper's thread matching uses (section 4.3, "Thread
//! Colors"): the CIEDE2000 difference and the WCAG 2 contrast ratio, both from `palette`.

use palette::color_difference::{Ciede2000, Wcag21RelativeContrast};
use palette::{FromColor, Lab, LinSrgb, Srgb, white_point::D65};
use std::sync::OnceLock;

/// A colour in linear-light sRGB (D65), each channel in `[0, 1]`.
///
/// Linear light is the space where half-toning mixes: a cloth covered to a share `t` by
/// thread `s2` and `1 - t` by thread `s1` looks, from a distance, like
/// `(1 - t) s1 + t s2` in linear light (paper section 4.3, the blend behind `alpha = t / b`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Color {
    /// Linear-light red, green and blue in `[0, 1]`.
    pub linear: [f64; 3],
}

impl Color {
    /// A colour from linear-light channels (clamped to `[0, 1]`; NaN stays NaN so callers
    /// can reject it).
    pub fn from_linear(linear: [f64; 3]) -> Color {
        Color {
            linear: linear.map(|c| if c.is_nan() { c } else { c.clamp(0.0, 1.0) }),
        }
    }

    /// A colour from 8-bit sRGB.
    pub fn from_srgb8(rgb: [u8; 3]) -> Color {
        let lut = srgb_to_linear_lut();
        Color {
            linear: rgb.map(|c| lut[usize::from(c)]),
        }
    }

    /// A colour from gamma-encoded sRGB channels in `[0, 1]`.
    pub fn from_srgb(rgb: [f64; 3]) -> Color {
        let l = Srgb::new(rgb[0], rgb[1], rgb[2]).into_linear::<f64>();
        Color::from_linear([l.red, l.green, l.blue])
    }

    /// The gamma-encoded sRGB channels in `[0, 1]`.
    pub fn srgb(&self) -> [f64; 3] {
        let [r, g, b] = self.linear;
        let s: Srgb<f64> = Srgb::from_linear(LinSrgb::new(r, g, b));
        [s.red, s.green, s.blue]
    }

    /// The nearest 8-bit sRGB colour.
    pub fn srgb8(&self) -> [u8; 3] {
        self.srgb()
            .map(|c| (c.clamp(0.0, 1.0) * 255.0).round() as u8)
    }

    /// `#RRGGBB` of [`Color::srgb8`].
    pub fn hex(&self) -> String {
        let [r, g, b] = self.srgb8();
        format!("#{r:02X}{g:02X}{b:02X}")
    }

    /// CIE L*a*b* (D65) as `palette` computes it.
    pub fn lab(&self) -> Lab<D65, f64> {
        let [r, g, b] = self.linear;
        Lab::from_color(LinSrgb::new(r, g, b))
    }

    /// The WCAG 2 relative luminance in `[0, 1]`.
    pub fn luminance(&self) -> f64 {
        let [r, g, b] = self.linear;
        LinSrgb::new(r, g, b).relative_luminance().luma
    }

    /// Whether every channel is finite.
    pub fn is_finite(&self) -> bool {
        self.linear.iter().all(|c| c.is_finite())
    }
}

/// The CIEDE2000 colour difference dE00 between two colours (`palette`'s implementation).
pub fn delta_e2000(a: Color, b: Color) -> f64 {
    a.lab().difference(b.lab())
}

/// The WCAG 2 contrast ratio `(L_max + 0.05) / (L_min + 0.05)` of two colours, in `[1, 21]`.
pub fn contrast_ratio(a: Color, b: Color) -> f64 {
    contrast_from_luminance(a.luminance(), b.luminance())
}

/// The WCAG 2 contrast ratio from two relative luminances; symmetric in its arguments.
/// This is the formula of `palette`'s `Wcag21RelativeContrast::relative_contrast`, written
/// out so the pair search can run it on precomputed luminances.
#[inline]
pub fn contrast_from_luminance(l1: f64, l2: f64) -> f64 {
    let (lo, hi) = if l1 <= l2 { (l1, l2) } else { (l2, l1) };
    (hi + 0.05) / (lo + 0.05)
}

/// Linear-light value of each 8-bit sRGB code, from `palette`'s transfer function.
pub(crate) fn srgb_to_linear_lut() -> &'static [f64; 256] {
    static LUT: OnceLock<[f64; 256]> = OnceLock::new();
    LUT.get_or_init(|| {
        let mut lut = [0.0; 256];
        for (i, v) in lut.iter_mut().enumerate() {
            *v = Srgb::new(i as u8, 0, 0).into_linear::<f64>().red;
        }
        lut
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn srgb8_round_trips() {
        for v in 0..=255u8 {
            let c = Color::from_srgb8([v, 255 - v, v / 2]);
            assert_eq!(c.srgb8(), [v, 255 - v, v / 2]);
        }
    }

    #[test]
    fn contrast_matches_palette_and_wcag() {
        let black = Color::from_srgb8([0, 0, 0]);
        let white = Color::from_srgb8([255, 255, 255]);
        assert!((contrast_ratio(black, white) - 21.0).abs() < 1e-9);
        assert!((contrast_ratio(white, white) - 1.0).abs() < 1e-12);
        let a = Srgb::new(0.2f64, 0.5, 0.7);
        let b = Srgb::new(0.9f64, 0.1, 0.3);
        let ours = contrast_ratio(
            Color::from_srgb([0.2, 0.5, 0.7]),
            Color::from_srgb([0.9, 0.1, 0.3]),
        );
        assert!((ours - a.relative_contrast(b)).abs() < 1e-12);
    }

    #[test]
    fn ciede2000_reference_pair() {
        // Sharma, Wu and Dalal (2005), test pair 1: Lab (50, 2.6772, -79.7751) and
        // (50, 0, -82.7485) differ by 2.0425. Checked through palette's Lab directly.
        let a: Lab<D65, f64> = Lab::new(50.0, 2.6772, -79.7751);
        let b: Lab<D65, f64> = Lab::new(50.0, 0.0, -82.7485);
        assert!((a.difference(b) - 2.0425).abs() < 1e-4);
        let c = Color::from_srgb8([10, 200, 30]);
        assert_eq!(delta_e2000(c, c), 0.0);
    }
}
