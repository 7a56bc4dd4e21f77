//! Independent reference solutions of the inextensible elastica, used by the beam validation
//! tests: the cantilever under a dead tip load by shooting on the exact ODE (RK4), and the
//! buckled pinned/clamped column from complete elliptic integrals (AGM).
//!
//! Nothing here uses mikado: these are the references the finite elements are checked against.

use std::f64::consts::PI;

/// Tip of a cantilever (length 1, clamped at the origin along e1) under a dead downward tip load
/// with `α = P L² / EI`, all lengths divided by `L`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CantileverTip {
    /// Downward tip deflection `v/L`.
    pub deflection: f64,
    /// Horizontal shortening `u/L` (tip moves back toward the wall).
    pub shortening: f64,
    /// Tip rotation (radians, magnitude, clockwise).
    pub rotation: f64,
}

/// Right-hand side of the (extensible) elastica in the reference arc length s ∈ [0, 1], with φ
/// the clockwise tangent angle and y downward. Moment balance `EI φ' = P (x_L − x(s))` gives
/// `φ'' = −α x'`; the axial force is `N = P sin φ` (tension), the stretch `1 + ε` with
/// `ε = N/EA = α c sin φ`, `c = EI/(EA L²)`, and `x' = (1 + ε) cos φ`, `y' = (1 + ε) sin φ`.
/// `c = 0` is the inextensible elastica `φ'' = −α cos φ`.
fn rhs(alpha: f64, c: f64, s: [f64; 4]) -> [f64; 4] {
    let (sn, cs) = s[0].sin_cos();
    let stretch = 1.0 + alpha * c * sn;
    [s[1], -alpha * stretch * cs, stretch * cs, stretch * sn]
}

/// Integrates from s = 0 to 1 with `n` RK4 steps from `φ(0) = 0`, `φ'(0) = kappa0`.
fn shoot(alpha: f64, c: f64, kappa0: f64, n: usize) -> [f64; 4] {
    let h = 1.0 / n as f64;
    let mut y = [0.0, kappa0, 0.0, 0.0];
    let add = |y: [f64; 4], k: [f64; 4], f: f64| {
        [
            y[0] + f * k[0],
            y[1] + f * k[1],
            y[2] + f * k[2],
            y[3] + f * k[3],
        ]
    };
    for _ in 0..n {
        let k1 = rhs(alpha, c, y);
        let k2 = rhs(alpha, c, add(y, k1, 0.5 * h));
        let k3 = rhs(alpha, c, add(y, k2, 0.5 * h));
        let k4 = rhs(alpha, c, add(y, k3, h));
        for i in 0..4 {
            y[i] += h / 6.0 * (k1[i] + 2.0 * k2[i] + 2.0 * k3[i] + k4[i]);
        }
    }
    y
}

/// The inextensible cantilever elastica ([`cantilever_tip_load_extensible`] with `c = 0`).
pub fn cantilever_tip_load(alpha: f64) -> CantileverTip {
    cantilever_tip_load_extensible(alpha, 0.0)
}

/// The cantilever elastica with axial compliance `c = EI/(EA L²)`, by shooting on the initial
/// curvature `φ'(0) ∈ [0, α(1 + αc)]` (bisection) with 4000 RK4 steps. RK4's error is
/// `O(h⁴) ≈ 4·10⁻¹⁵` times derivatives of order `α²` here, far below the finite-element errors
/// it is compared with (≥ 10⁻⁹).
///
/// Bracket: at `φ'(0) = 0`, `φ'(1) = −α ∫x' < 0`; at `φ'(0) = α(1 + αc) ≥ α x_L`,
/// `φ'(1) = φ'(0) − α x_L ≥ 0`.
pub fn cantilever_tip_load_extensible(alpha: f64, c: f64) -> CantileverTip {
    assert!(alpha > 0.0 && c >= 0.0);
    let n = 4000;
    let (mut lo, mut hi) = (0.0, alpha * (1.0 + alpha * c));
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if shoot(alpha, c, mid, n)[1] < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
        if hi - lo <= 1e-15 * alpha {
            break;
        }
    }
    let y = shoot(alpha, c, 0.5 * (lo + hi), n);
    CantileverTip {
        deflection: y[3],
        shortening: 1.0 - y[2],
        rotation: y[0],
    }
}

/// Complete elliptic integrals `K(k)` and `E(k)` of modulus `k ∈ [0, 1)` by the
/// arithmetic-geometric mean (quadratic convergence; exact to round-off).
pub fn elliptic_ke(k: f64) -> (f64, f64) {
    assert!((0.0..1.0).contains(&k));
    let (mut a, mut b) = (1.0_f64, (1.0 - k * k).sqrt());
    let mut c = k;
    let mut sum = 0.5 * c * c; // Σ 2^{n−1} c_n², n = 0
    let mut pow = 0.5;
    for _ in 0..40 {
        let an = 0.5 * (a + b);
        let bn = (a * b).sqrt();
        c = 0.5 * (a - b);
        pow *= 2.0;
        sum += pow * c * c;
        a = an;
        b = bn;
        if c.abs() < 1e-17 {
            break;
        }
    }
    let kk = PI / (2.0 * a);
    (kk, kk * (1.0 - sum))
}

/// Post-buckled inextensible column (pinned–pinned, or clamped–clamped by the same half-wave
/// argument) for the modulus `k = sin(θ0/2)`, θ0 the rotation at an inflection point (the ends
/// of a pinned column): `P/P_cr = (2K(k)/π)²`, end shortening `Δ/L = 2(1 − E(k)/K(k))`, and the
/// mid-span deflection `δ/L = k/K(k)`, relative to the ends. The latter holds for both columns:
/// with `λ = √(P/EI)`, the wave amplitude about the line of action is `2k/λ`; the pinned column
/// (`L = 2K/λ`) has its ends on that line, the clamped one (`L = 4K/λ`) has its ends and its middle
/// on opposite crests, `4k/λ` apart.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BuckledColumn {
    /// Load ratio `P/P_cr`.
    pub load_ratio: f64,
    /// End shortening over length.
    pub shortening: f64,
    /// Mid-span deflection relative to the ends, over length (pinned or clamped).
    pub deflection: f64,
}

/// The buckled column for the inflection rotation `theta0` (radians, in (0, π)).
pub fn buckled_column(theta0: f64) -> BuckledColumn {
    let k = (0.5 * theta0).sin();
    let (kk, ee) = elliptic_ke(k);
    BuckledColumn {
        load_ratio: (2.0 * kk / PI).powi(2),
        shortening: 2.0 * (1.0 - ee / kk),
        deflection: k / kk,
    }
}

/// Self-checks of the references against published values.
mod checks {
    use super::*;

    /// Mattiasson (1981), Int. J. Numer. Meth. Eng. 17, table for the cantilever with a tip
    /// load: `PL²/EI = 1`: `u/L = 0.05643`, `v/L = 0.30172`, `θ = 0.46135`; `PL²/EI = 10`:
    /// `u/L = 0.55500`, `v/L = 0.81061`, `θ = 1.43029`. Tables give 5 digits: tolerance 1e-5.
    #[test]
    fn elastica_reference_matches_the_published_table() {
        let t = cantilever_tip_load(1.0);
        assert!((t.shortening - 0.05643).abs() < 1e-5, "{t:?}");
        assert!((t.deflection - 0.30172).abs() < 1e-5, "{t:?}");
        assert!((t.rotation - 0.46135).abs() < 1e-5, "{t:?}");
        let t = cantilever_tip_load(10.0);
        assert!((t.shortening - 0.55500).abs() < 1e-5, "{t:?}");
        assert!((t.deflection - 0.81061).abs() < 1e-5, "{t:?}");
        assert!((t.rotation - 1.43029).abs() < 1e-5, "{t:?}");
    }

    /// `K(0) = E(0) = π/2`; `K(1/√2) = 1.854074677301372`, `E(1/√2) = 1.350643881047675`
    /// (Abramowitz & Stegun table 17.1); AGM is exact to round-off.
    #[test]
    fn elliptic_integrals_match_tabulated_values() {
        let (k, e) = elliptic_ke(0.0);
        assert!((k - PI / 2.0).abs() < 1e-15 && (e - PI / 2.0).abs() < 1e-15);
        let (k, e) = elliptic_ke(0.5f64.sqrt());
        assert!((k - 1.854074677301372).abs() < 1e-14, "{k}");
        assert!((e - 1.350643881047675).abs() < 1e-14, "{e}");
        // Small-deflection limit: P/Pcr → 1 + θ0²/8.
        let b = buckled_column(1e-3);
        assert!((b.load_ratio - 1.0 - 1e-6 / 8.0).abs() < 1e-12);
    }
}
