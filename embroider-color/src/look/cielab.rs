//! Colour maths on precomputed values: CIE L\*a\*b\* of linear-light sRGB and CIEDE2000
//! between two L\*a\*b\* colours, as `palette` computes them.

/// CIE L\*a\*b\* (D65) of a linear-light sRGB colour, as `palette` computes it (the sRGB
/// primaries' matrix to XYZ, then the CIE 1976 formulas).
pub(super) fn lab(c: [f64; 3]) -> [f64; 3] {
    let [r, g, b] = c;
    let x = 0.4124564 * r + 0.3575761 * g + 0.1804375 * b;
    let y = 0.2126729 * r + 0.7151522 * g + 0.0721750 * b;
    let z = 0.0193339 * r + 0.1191920 * g + 0.9503041 * b;
    let f = |t: f64| {
        const E: f64 = 216.0 / 24389.0;
        const K: f64 = 24389.0 / 27.0;
        if t > E {
            t.cbrt()
        } else {
            (K * t + 16.0) / 116.0
        }
    };
    let (fx, fy, fz) = (f(x / 0.95047), f(y), f(z / 1.08883));
    [116.0 * fy - 16.0, 500.0 * (fx - fy), 200.0 * (fy - fz)]
}

/// CIEDE2000 (Sharma, Wu and Dalal 2005) between two L\*a\*b\* colours, written out so the
/// search runs on precomputed Lab values (checked against `palette`'s in the tests).
pub(super) fn ciede2000(p: &[f64; 3], q: &[f64; 3]) -> f64 {
    use std::f64::consts::PI;
    const P25_7: f64 = 6_103_515_625.0; // 25^7
    let (l1, a1, b1) = (p[0], p[1], p[2]);
    let (l2, a2, b2) = (q[0], q[1], q[2]);
    let c1 = a1.hypot(b1);
    let c2 = a2.hypot(b2);
    let cb = 0.5 * (c1 + c2);
    let cb7 = cb.powi(7);
    let g = 0.5 * (1.0 - (cb7 / (cb7 + P25_7)).sqrt());
    let a1p = (1.0 + g) * a1;
    let a2p = (1.0 + g) * a2;
    let c1p = a1p.hypot(b1);
    let c2p = a2p.hypot(b2);
    let hue = |b: f64, a: f64| {
        if a == 0.0 && b == 0.0 {
            0.0
        } else {
            let h = b.atan2(a);
            if h < 0.0 { h + 2.0 * PI } else { h }
        }
    };
    let h1p = hue(b1, a1p);
    let h2p = hue(b2, a2p);
    let dl = l2 - l1;
    let dc = c2p - c1p;
    let cc = c1p * c2p;
    let dh = if cc == 0.0 {
        0.0
    } else {
        let d = h2p - h1p;
        if d > PI {
            d - 2.0 * PI
        } else if d < -PI {
            d + 2.0 * PI
        } else {
            d
        }
    };
    let dhh = 2.0 * cc.sqrt() * (0.5 * dh).sin();
    let lbp = 0.5 * (l1 + l2);
    let cbp = 0.5 * (c1p + c2p);
    let hbp = if cc == 0.0 {
        h1p + h2p
    } else if (h1p - h2p).abs() <= PI {
        0.5 * (h1p + h2p)
    } else if h1p + h2p < 2.0 * PI {
        0.5 * (h1p + h2p + 2.0 * PI)
    } else {
        0.5 * (h1p + h2p - 2.0 * PI)
    };
    let deg = PI / 180.0;
    let t = 1.0 - 0.17 * (hbp - 30.0 * deg).cos()
        + 0.24 * (2.0 * hbp).cos()
        + 0.32 * (3.0 * hbp + 6.0 * deg).cos()
        - 0.20 * (4.0 * hbp - 63.0 * deg).cos();
    let x = (hbp / deg - 275.0) / 25.0;
    let dtheta = 30.0 * deg * (-x * x).exp();
    let cbp7 = cbp.powi(7);
    let rc = 2.0 * (cbp7 / (cbp7 + P25_7)).sqrt();
    let l50 = (lbp - 50.0) * (lbp - 50.0);
    let sl = 1.0 + 0.015 * l50 / (20.0 + l50).sqrt();
    let sc = 1.0 + 0.045 * cbp;
    let sh = 1.0 + 0.015 * cbp * t;
    let rt = -(2.0 * dtheta).sin() * rc;
    let (fl, fc, fh) = (dl / sl, dc / sc, dhh / sh);
    (fl * fl + fc * fc + fh * fh + rt * fc * fh).max(0.0).sqrt()
}
