//! The macroscopic deformation gradient and its polar decomposition (thesis §6.1.3,
//! eq. 6.7–6.14).
//!
//! # Deformation gradient of the periodic RVE
//! With the macroscopic DOFs `Q = [U1, U2, U12]` of a box `lx0 × ly0` (eq. 4.1–4.3, 4.10a) a
//! periodic image shifted by `(i lx0, j ly0)` in the reference box is shifted by
//! `(i (lx0 + U1) + j U12, j (ly0 + U2))` in the deformed box, so the homogeneous (affine) part of
//! the deformation is
//!
//! ```text
//!     F = [ 1 + U1/lx0    U12/ly0  ]
//!         [ 0             1 + U2/ly0 ]
//! ```
//!
//! which reduces to the simple shear of eq. 6.7, `[[1, Γ], [0, 1]]`, for `U1 = U2 = 0` and
//! `Γ = U12/ly0`. Physical deformations have `det F > 0`.
//!
//! # Polar decomposition
//! `F = R U = V R` (6.8) with `U² = Fᵀ F` (right Cauchy–Green tensor), `V² = F Fᵀ`, and `R` a
//! proper rotation. The principal stretches `λ1 ≥ λ2 > 0` are the square roots of the eigenvalues
//! of `Fᵀ F` (6.10), `u_i` its unit eigenvectors (the principal directions in the reference
//! configuration, 6.11), and `v_i = R u_i = F u_i / λ_i` (6.9) the principal directions in the
//! deformed configuration. `R = Σ v_i ⊗ u_i = F U⁻¹` (6.12–6.13).
//!
//! # Conventions
//! The eigenvectors are axes; their sign is fixed so that `v1` has its angle from e1 in
//! (−90°, 90°] and `(v1, v2)` and `(u1, u2)` are right-handed: `v2 = e3 × v1`, `u2 = e3 × u1`.
//! At `Γ = 0.3` this gives the thesis values `v1 = (0.758, 0.653)` and `v2 = (−0.653, 0.758)`.
//! The reported angles are the axis angles reduced to (−90°, 90°], so 41° and −49° there.

use crate::error::{all_finite, finite, positive, PostError};
use serde::{Deserialize, Serialize};

/// A 2 × 2 matrix stored by rows: `m[i][j]` is row `i`, column `j`.
pub type Mat2 = [[f64; 2]; 2];

/// The macroscopic deformation gradient `F` of the periodic RVE, from the reference box
/// `[lx0, ly0]` and the macro DOFs `Q = [U1, U2, U12]` (module docs).
///
/// Errors if a box side is not finite and > 0, a DOF is not finite, or `det F ≤ 0`.
pub fn deformation_gradient(box_size: [f64; 2], macro_q: [f64; 3]) -> Result<Mat2, PostError> {
    let lx0 = positive("box_size[0] (lx0)", box_size[0])?;
    let ly0 = positive("box_size[1] (ly0)", box_size[1])?;
    let u1 = finite("U1", macro_q[0])?;
    let u2 = finite("U2", macro_q[1])?;
    let u12 = finite("U12", macro_q[2])?;
    let f = [[1.0 + u1 / lx0, u12 / ly0], [0.0, 1.0 + u2 / ly0]];
    validate_gradient(&f)?;
    Ok(f)
}

/// Checks that every entry of `f` is finite and `det F > 0`.
pub fn validate_gradient(f: &Mat2) -> Result<(), PostError> {
    all_finite("F", f.as_flattened())?;
    let det = det(f);
    if det > 0.0 && det.is_finite() {
        Ok(())
    } else {
        Err(PostError::NotOrientationPreserving { det })
    }
}

/// Determinant of a 2 × 2 matrix.
pub fn det(f: &Mat2) -> f64 {
    f[0][0] * f[1][1] - f[0][1] * f[1][0]
}

/// `F · x`.
pub fn apply(f: &Mat2, x: [f64; 2]) -> [f64; 2] {
    [
        f[0][0] * x[0] + f[0][1] * x[1],
        f[1][0] * x[0] + f[1][1] * x[1],
    ]
}

/// Product `a · b`.
pub fn mul(a: &Mat2, b: &Mat2) -> Mat2 {
    let mut m = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            m[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j];
        }
    }
    m
}

/// Transpose.
pub fn transpose(a: &Mat2) -> Mat2 {
    [[a[0][0], a[1][0]], [a[0][1], a[1][1]]]
}

/// Inverse of a matrix with non-zero determinant (the caller checks).
pub(crate) fn inverse(f: &Mat2) -> Mat2 {
    let d = det(f);
    [[f[1][1] / d, -f[0][1] / d], [-f[1][0] / d, f[0][0] / d]]
}

/// An axis angle (radians) reduced to (−π/2, π/2].
pub fn axis_angle(v: [f64; 2]) -> f64 {
    let mut a = v[1].atan2(v[0]);
    let half = std::f64::consts::FRAC_PI_2;
    if a > half {
        a -= std::f64::consts::PI;
    } else if a <= -half {
        a += std::f64::consts::PI;
    }
    a
}

/// Principal stretches and directions of a deformation gradient (module docs for conventions).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Principal {
    /// The major principal stretch λ1 (≥ λ2).
    pub lambda1: f64,
    /// The minor principal stretch λ2 (> 0).
    pub lambda2: f64,
    /// Major principal direction in the reference configuration (unit eigenvector of `FᵀF`).
    pub u1: [f64; 2],
    /// Minor principal direction in the reference configuration, `e3 × u1`.
    pub u2: [f64; 2],
    /// Major principal direction in the deformed configuration, `v1 = R u1`, angle in
    /// (−90°, 90°].
    pub v1: [f64; 2],
    /// Minor principal direction in the deformed configuration, `v2 = R u2 = e3 × v1`.
    pub v2: [f64; 2],
    /// The rotation `R` of the polar decomposition, by rows.
    pub rotation: Mat2,
    /// Axis angle of `v1` from e1 in degrees, in (−90°, 90°].
    pub angle1_deg: f64,
    /// Axis angle of `v2` from e1 in degrees, in (−90°, 90°].
    pub angle2_deg: f64,
}

impl Principal {
    /// The left stretch tensor `V = λ1 v1⊗v1 + λ2 v2⊗v2`.
    pub fn left_stretch(&self) -> Mat2 {
        stretch_tensor(self.lambda1, self.v1, self.lambda2, self.v2)
    }

    /// The right stretch tensor `U = λ1 u1⊗u1 + λ2 u2⊗u2`.
    pub fn right_stretch(&self) -> Mat2 {
        stretch_tensor(self.lambda1, self.u1, self.lambda2, self.u2)
    }
}

fn stretch_tensor(l1: f64, a: [f64; 2], l2: f64, b: [f64; 2]) -> Mat2 {
    let mut m = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            m[i][j] = l1 * a[i] * a[j] + l2 * b[i] * b[j];
        }
    }
    m
}

/// Polar decomposition of `F` (eq. 6.8–6.13): principal stretches and directions.
///
/// The eigenproblem of the symmetric `C = FᵀF = [[a, b], [b, c]]` is solved in closed form:
/// `λ1² = (a + c)/2 + √(((a − c)/2)² + b²)`, `u1 = (cos θ, sin θ)` with `θ = ½ atan2(2b, a − c)`,
/// and `λ2 = det F / λ1` (exact, and accurate when λ2 is small). For an isotropic stretch
/// (`λ1 = λ2`) every direction is principal and `u1 = e1` is returned.
///
/// Errors if an entry of `F` is not finite or `det F ≤ 0`.
pub fn principal(f: &Mat2) -> Result<Principal, PostError> {
    validate_gradient(f)?;
    let c = mul(&transpose(f), f);
    let (a, b, cc) = (c[0][0], c[0][1], c[1][1]);
    let mean = 0.5 * (a + cc);
    let rad = (0.5 * (a - cc)).hypot(b);
    let lambda1 = (mean + rad).sqrt();
    let lambda2 = det(f) / lambda1;
    let theta = 0.5 * (2.0 * b).atan2(a - cc);
    let mut u1 = [theta.cos(), theta.sin()];
    let fu = apply(f, u1);
    let mut v1 = [fu[0] / lambda1, fu[1] / lambda1];
    // Re-normalise v1 against rounding (|F u1| = λ1 exactly in exact arithmetic).
    let nv = v1[0].hypot(v1[1]);
    v1 = [v1[0] / nv, v1[1] / nv];
    if !(v1[0] > 0.0 || (v1[0] == 0.0 && v1[1] > 0.0)) {
        u1 = [-u1[0], -u1[1]];
        v1 = [-v1[0], -v1[1]];
    }
    let u2 = [-u1[1], u1[0]];
    let v2 = [-v1[1], v1[0]];
    let mut rotation = [[0.0; 2]; 2];
    for i in 0..2 {
        for j in 0..2 {
            rotation[i][j] = v1[i] * u1[j] + v2[i] * u2[j];
        }
    }
    Ok(Principal {
        lambda1,
        lambda2,
        u1,
        u2,
        v1,
        v2,
        rotation,
        angle1_deg: axis_angle(v1).to_degrees(),
        angle2_deg: axis_angle(v2).to_degrees(),
    })
}

/// Principal stretches and directions of the RVE deformation `F(box, Q)`
/// ([`deformation_gradient`] then [`principal`]).
pub fn principal_of_macro(box_size: [f64; 2], macro_q: [f64; 3]) -> Result<Principal, PostError> {
    principal(&deformation_gradient(box_size, macro_q)?)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Thesis eq. 6.14: at Γ = 0.3 in simple shear, v1 = (0.758, 0.653), v2 = (−0.653, 0.758),
    /// 41° and −49°. The thesis prints three decimals, so the tolerance is half a unit of the
    /// last printed digit (5e-4) and half a degree for the rounded angles.
    #[test]
    fn thesis_values_at_gamma_0_3() {
        let p = principal_of_macro([1.0, 1.0], [0.0, 0.0, 0.3]).unwrap();
        assert!((p.v1[0] - 0.758).abs() < 5e-4, "{:?}", p.v1);
        assert!((p.v1[1] - 0.653).abs() < 5e-4, "{:?}", p.v1);
        assert!((p.v2[0] + 0.653).abs() < 5e-4, "{:?}", p.v2);
        assert!((p.v2[1] - 0.758).abs() < 5e-4, "{:?}", p.v2);
        assert!((p.angle1_deg - 41.0).abs() < 0.5, "{}", p.angle1_deg);
        assert!((p.angle2_deg + 49.0).abs() < 0.5, "{}", p.angle2_deg);
    }

    /// Eq. 6.10–6.11 closed forms for simple shear, to rounding (1e-12).
    #[test]
    fn simple_shear_closed_form() {
        for &g in &[0.01, 0.3, 1.0, 2.5] {
            let p = principal_of_macro([2.0, 3.0], [0.0, 0.0, 3.0 * g]).unwrap();
            let l1 = g / 2.0 + (g * g / 4.0 + 1.0).sqrt();
            let l2 = -g / 2.0 + (g * g / 4.0 + 1.0).sqrt();
            assert!((p.lambda1 - l1).abs() < 1e-12);
            assert!((p.lambda2 - l2).abs() < 1e-12);
            let n = (1.0 + l1 * l1).sqrt();
            assert!((p.u1[0] - 1.0 / n).abs() < 1e-12 && (p.u1[1] - l1 / n).abs() < 1e-12);
        }
    }

    #[test]
    fn rejects_bad_input() {
        assert!(matches!(
            deformation_gradient([0.0, 1.0], [0.0; 3]),
            Err(PostError::InvalidValue { .. })
        ));
        assert!(matches!(
            deformation_gradient([1.0, 1.0], [-1.0, 0.0, 0.0]),
            Err(PostError::NotOrientationPreserving { .. })
        ));
        assert!(matches!(
            deformation_gradient([1.0, 1.0], [0.0, f64::NAN, 0.0]),
            Err(PostError::InvalidValue { .. })
        ));
        let e = deformation_gradient([1.0, 1.0], [0.0, -2.0, 0.0]).unwrap_err();
        assert!(e.to_string().contains("det F"));
    }

    #[test]
    fn identity_is_isotropic() {
        let p = principal(&[[1.0, 0.0], [0.0, 1.0]]).unwrap();
        assert_eq!((p.lambda1, p.lambda2), (1.0, 1.0));
        assert_eq!(p.v1, [1.0, 0.0]);
        assert_eq!(p.angle2_deg, 90.0);
    }

    proptest! {
        /// Random RVE deformations: v1 ⟂ v2, unit vectors, λ_i² eigenvalues of F Fᵀ, F = V R = R U,
        /// R proper orthogonal, angle conventions. Tolerances: 1e-10 relative to |F|², rounding
        /// of a few dozen flops on entries of order 1.
        #[test]
        fn polar_decomposition(u1 in -0.6f64..2.0, u2 in -0.6f64..2.0, u12 in -3.0f64..3.0,
                               lx in 0.5f64..4.0, ly in 0.5f64..4.0) {
            let q = [u1 * lx, u2 * ly, u12 * ly];
            let f = deformation_gradient([lx, ly], q).unwrap();
            let p = principal(&f).unwrap();
            let scale = 1.0 + f.iter().flatten().map(|x| x * x).sum::<f64>();
            let tol = 1e-10 * scale;
            prop_assert!(p.lambda1 >= p.lambda2 && p.lambda2 > 0.0);
            let dot = |a: [f64; 2], b: [f64; 2]| a[0] * b[0] + a[1] * b[1];
            prop_assert!(dot(p.v1, p.v2).abs() < tol);
            prop_assert!((dot(p.v1, p.v1) - 1.0).abs() < tol);
            prop_assert!((dot(p.u1, p.u1) - 1.0).abs() < tol);
            let b = mul(&f, &transpose(&f));
            for (l, v) in [(p.lambda1, p.v1), (p.lambda2, p.v2)] {
                let bv = apply(&b, v);
                prop_assert!((bv[0] - l * l * v[0]).abs() < tol && (bv[1] - l * l * v[1]).abs() < tol);
            }
            let vr = mul(&p.left_stretch(), &p.rotation);
            let ru = mul(&p.rotation, &p.right_stretch());
            let rtr = mul(&transpose(&p.rotation), &p.rotation);
            for i in 0..2 {
                for j in 0..2 {
                    prop_assert!((vr[i][j] - f[i][j]).abs() < tol);
                    prop_assert!((ru[i][j] - f[i][j]).abs() < tol);
                    let id = if i == j { 1.0 } else { 0.0 };
                    prop_assert!((rtr[i][j] - id).abs() < tol);
                }
            }
            prop_assert!((det(&p.rotation) - 1.0).abs() < tol);
            for a in [p.angle1_deg, p.angle2_deg] {
                prop_assert!(a > -90.0 && a <= 90.0);
            }
            prop_assert!(((p.angle1_deg - p.angle2_deg).abs() - 90.0).abs() < 1e-8);
        }
    }
}
