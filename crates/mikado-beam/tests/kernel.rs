//! Property tests of the corotational element: derivatives by central differences, symmetry,
//! rigid-motion invariance, the small-displacement limit against the thesis's linear stiffness
//! (eqs. 3.9–3.15, built independently here), and the energy split.
//!
//! States are generated in the corotated form — a random chord rotation ψ (up to ±3π, so total
//! rotations far past a half turn), a stretch λ of the chord, local end rotations φ (|φ| ≤ 2.5,
//! well inside the ψ branch cut at a mean local rotation of ±π), and a random translation — over
//! reference angles in (−π, π] that include angles at ±π exactly.

use mikado_beam::{
    corotational, corotational_with, energy_with, evaluate, force_with, kinematics,
    linear_force_increment, linear_rotated, local_state_with, AxialStrain, BeamGeometry, Matrix6,
    Need, PreparedGeometry, Vector6,
};
use mikado_core::Section;
use nalgebra::{Matrix3, SMatrix};
use proptest::prelude::*;
use std::f64::consts::PI;

/// A reference geometry, a section and a state `u` built from its corotated description.
#[derive(Clone, Debug)]
struct Case {
    g: BeamGeometry,
    s: Section,
    u: Vector6,
    m: AxialStrain,
}

fn angle() -> impl Strategy<Value = f64> {
    prop_oneof![
        1 => Just(PI),
        1 => Just(-PI + 1e-12),
        1 => (PI - 1e-3)..PI,
        4 => -PI..PI,
    ]
}

prop_compose! {
    fn case()(
        l0 in 0.3f64..3.0,
        alpha0 in angle(),
        ei in 1e-3f64..1.0,
        psi in -3.0 * PI..3.0 * PI,
        stretch in 0.7f64..1.3,
        phi_a in -2.5f64..2.5,
        phi_b in -2.5f64..2.5,
        tx in -2.0f64..2.0,
        ty in -2.0f64..2.0,
        measure in 0usize..3,
    ) -> Case {
        let g = BeamGeometry::new(l0, alpha0).unwrap();
        let s = Section::new(1.0, ei).unwrap();
        let d0 = [l0 * alpha0.cos(), l0 * alpha0.sin()];
        let d = [stretch * l0 * (alpha0 + psi).cos(), stretch * l0 * (alpha0 + psi).sin()];
        let u = Vector6::new(
            tx,
            ty,
            psi + phi_a,
            tx + d[0] - d0[0],
            ty + d[1] - d0[1],
            psi + phi_b,
        );
        let m = [AxialStrain::ChordWithBowing, AxialStrain::Chord, AxialStrain::ArcLength][measure];
        Case { g, s, u, m }
    }
}

fn energy_total(c: &Case, u: &Vector6) -> f64 {
    energy_with(&c.g, &c.s, u, c.m).total()
}

fn eval(c: &Case, u: &Vector6) -> mikado_beam::BeamEval {
    corotational_with(&c.g, &c.s, u, c.m)
}

/// Central-difference step. The error of a central difference is `h²/6 · |third derivative|`
/// (truncation) plus about `ε_mach · |value| / h` (round-off). With the chord length at least
/// `0.7 · 0.3` and unit-order stiffnesses, third derivatives of the energy are below ~10³, so
/// `h = 1e-5` gives truncation ≲ 2·10⁻⁸ and round-off ≲ 10⁻¹⁰ relative to the values; the
/// tolerance 1e-6 · max(1, |value|) has a factor ~50 of margin and still catches any wrong
/// term (those are O(1) errors).
const H: f64 = 1e-5;
const TOL: f64 = 1e-6;

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn force_is_the_gradient_of_the_energy(c in case()) {
        let ev = eval(&c, &c.u);
        let scale = ev.force.amax().max(1.0);
        for i in 0..6 {
            let mut up = c.u;
            up[i] += H;
            let mut um = c.u;
            um[i] -= H;
            let fd = (energy_total(&c, &up) - energy_total(&c, &um)) / (2.0 * H);
            prop_assert!((fd - ev.force[i]).abs() <= TOL * scale,
                "dof {}: fd {} vs force {}", i, fd, ev.force[i]);
        }
    }

    #[test]
    fn tangent_is_the_jacobian_of_the_force(c in case()) {
        let ev = eval(&c, &c.u);
        let scale = ev.tangent.amax().max(1.0);
        for j in 0..6 {
            let mut up = c.u;
            up[j] += H;
            let mut um = c.u;
            um[j] -= H;
            let fd = (eval(&c, &up).force - eval(&c, &um).force)
                / (2.0 * H);
            for i in 0..6 {
                prop_assert!((fd[i] - ev.tangent[(i, j)]).abs() <= TOL * scale,
                    "K[{},{}]: fd {} vs tangent {}", i, j, fd[i], ev.tangent[(i, j)]);
            }
        }
    }

    #[test]
    fn force_only_path_matches_the_full_kernel_bit_for_bit(c in case()) {
        let ev = eval(&c, &c.u);
        let fo = force_with(&c.g, &c.s, &c.u, c.m);
        // Same arithmetic on both paths (the arc-length kernel shares its gradient part).
        prop_assert_eq!(fo.force, ev.force);
        prop_assert_eq!(fo.energy_stretch, ev.energy_stretch);
        prop_assert_eq!(fo.energy_bend, ev.energy_bend);
    }

    /// The reference chord cached by `PreparedGeometry` is the one the kernels compute from
    /// length and angle, so every kernel gives the same bits with either, also with a branch
    /// hint set after preparing.
    #[test]
    fn prepared_geometry_gives_bit_identical_results(c in case(), hint in -4.0f64..4.0) {
        let (s0, c0) = c.g.angle.sin_cos();
        let mut p = PreparedGeometry::new(c.g);
        prop_assert_eq!(c.g.chord(), [c.g.length * c0, c.g.length * s0]);
        prop_assert_eq!(p.geometry(), &c.g);
        for g in [c.g, BeamGeometry { branch: Some(hint), ..c.g }] {
            p.set_branch(g.branch);
            for need in [Need::Energy, Need::Force, Need::Tangent] {
                prop_assert_eq!(
                    evaluate(&p, &c.s, &c.u, c.m, need),
                    evaluate(&g, &c.s, &c.u, c.m, need)
                );
            }
            prop_assert_eq!(kinematics(&p, &c.u), kinematics(&g, &c.u));
            prop_assert_eq!(
                local_state_with(&p, &c.s, &c.u, c.m),
                local_state_with(&g, &c.s, &c.u, c.m)
            );
        }
    }

    #[test]
    fn tangent_is_symmetric(c in case()) {
        let k = eval(&c, &c.u).tangent;
        // Built from symmetric outer products: symmetric up to round-off of one addition.
        prop_assert!((k - k.transpose()).amax() <= 1e-14 * k.amax());
    }

    #[test]
    fn energy_parts_add_up_and_match_the_energy_only_path(c in case()) {
        let ev = eval(&c, &c.u);
        let en = energy_with(&c.g, &c.s, &c.u, c.m);
        // Same arithmetic on both paths: bit-identical.
        prop_assert_eq!(ev.energy_stretch, en.stretch);
        prop_assert_eq!(ev.energy_bend, en.bend);
        prop_assert_eq!(ev.energy(), en.stretch + en.bend);
        // Each part against its formula from the local quantities.
        let loc = local_state_with(&c.g, &c.s, &c.u, c.m);
        let l0 = c.g.length;
        let es = 0.5 * c.s.ea * l0 * loc.strain * loc.strain;
        let eb = 0.5 * (loc.moment_a * loc.phi_a + loc.moment_b * loc.phi_b);
        prop_assert!((es - en.stretch).abs() <= 1e-12 * (1.0 + es));
        prop_assert!((eb - en.bend).abs() <= 1e-12 * (1.0 + eb));
        prop_assert!(en.stretch >= 0.0 && en.bend >= 0.0);
    }

    #[test]
    fn rigid_motion_of_the_reference_is_stress_free(
        l0 in 0.3f64..3.0, alpha0 in angle(), omega in -3.0 * PI..3.0 * PI,
        tx in -5.0f64..5.0, ty in -5.0f64..5.0,
    ) {
        let g = BeamGeometry::new(l0, alpha0).unwrap();
        let s = Section::new(1.0, 0.1).unwrap();
        let u = rigid(&g, &Vector6::zeros(), omega, [tx, ty]);
        let ev = corotational(&g, &s, &u);
        // Round-off of the rotated positions: ~1e-16 · (|t| + l0) per coordinate.
        prop_assert!(ev.energy() <= 1e-26, "energy {}", ev.energy());
        prop_assert!(ev.force.amax() <= 1e-12, "force {}", ev.force);
    }

    #[test]
    fn rigid_motion_of_a_deformed_state_is_objective(
        c in case(), omega in -3.0 * PI..3.0 * PI, tx in -5.0f64..5.0, ty in -5.0f64..5.0,
    ) {
        let ev = eval(&c, &c.u);
        let moved = rigid(&c.g, &c.u, omega, [tx, ty]);
        let ev2 = eval(&c, &moved);
        // Energy unchanged; force rotated with the body (moments unchanged).
        let scale = 1e-11 * (1.0 + ev.energy());
        prop_assert!((ev.energy() - ev2.energy()).abs() <= scale);
        let r = block_rotation(omega);
        let fscale = 1e-10 * ev.force.amax().max(1.0);
        prop_assert!((r * ev.force - ev2.force).amax() <= fscale);
        let kscale = 1e-10 * ev.tangent.amax().max(1.0);
        prop_assert!((r * ev.tangent * r.transpose() - ev2.tangent).amax() <= kscale);
    }

    #[test]
    fn internal_force_is_self_equilibrated(c in case()) {
        // Σ fx = Σ fy = 0 and Σ moments about a = 0 (eq. 3.6): the force is orthogonal to the
        // infinitesimal rigid motions of the current configuration.
        let f = eval(&c, &c.u).force;
        let scale = 1e-12 * f.amax().max(1.0);
        let d = [c.g.length * c.g.angle.cos() + c.u[3] - c.u[0],
                 c.g.length * c.g.angle.sin() + c.u[4] - c.u[1]];
        prop_assert!((f[0] + f[3]).abs() <= scale);
        prop_assert!((f[1] + f[4]).abs() <= scale);
        prop_assert!((f[2] + f[5] + d[0] * f[4] - d[1] * f[3]).abs() <= 10.0 * scale);
    }

    #[test]
    fn small_displacement_limit_is_the_linear_stiffness(
        l0 in 0.3f64..3.0, alpha0 in angle(), ea in 0.1f64..10.0, ei in 1e-4f64..1.0,
    ) {
        let g = BeamGeometry::new(l0, alpha0).unwrap();
        let s = Section::new(ea, ei).unwrap();
        let lin = thesis_stiffness(l0, alpha0, &s);
        let k = corotational(&g, &s, &Vector6::zeros()).tangent;
        let scale = 1e-12 * lin.amax();
        prop_assert!((k - lin).amax() <= scale, "corotational at 0:\n{}\nthesis:\n{}", k, lin);
        let k = linear_rotated(&g, &s, &Vector6::zeros());
        prop_assert!((k - lin).amax() <= scale);
    }

    #[test]
    fn linear_variant_is_the_thesis_stiffness_of_the_current_chord(c in case()) {
        let d = [c.g.length * c.g.angle.cos() + c.u[3] - c.u[0],
                 c.g.length * c.g.angle.sin() + c.u[4] - c.u[1]];
        let l = d[0].hypot(d[1]);
        let beta = d[1].atan2(d[0]);
        let lin = thesis_stiffness(l, beta, &c.s);
        let k = linear_rotated(&c.g, &c.s, &c.u);
        prop_assert!((k - lin).amax() <= 1e-12 * lin.amax());
        let du = Vector6::new(0.1, -0.2, 0.3, 0.05, 0.4, -0.1);
        let df = linear_force_increment(&c.g, &c.s, &c.u, &du);
        prop_assert!((df - lin * du).amax() <= 1e-12 * (lin * du).amax().max(1.0));
    }
}

/// The DOFs of the state `u` moved by the rigid motion `x ↦ R(ω) x + t` (positions about the
/// reference position of node a at the origin), `θ ↦ θ + ω`.
fn rigid(g: &BeamGeometry, u: &Vector6, omega: f64, t: [f64; 2]) -> Vector6 {
    let (s, c) = omega.sin_cos();
    let xa = [u[0], u[1]];
    let xb0 = [g.length * g.angle.cos(), g.length * g.angle.sin()];
    let xb = [xb0[0] + u[3], xb0[1] + u[4]];
    let rot = |x: [f64; 2]| [c * x[0] - s * x[1] + t[0], s * x[0] + c * x[1] + t[1]];
    let (ya, yb) = (rot(xa), rot(xb));
    Vector6::new(
        ya[0],
        ya[1],
        u[2] + omega,
        yb[0] - xb0[0],
        yb[1] - xb0[1],
        u[5] + omega,
    )
}

fn block_rotation(omega: f64) -> Matrix6 {
    let (s, c) = omega.sin_cos();
    let mut r = Matrix6::zeros();
    for n in 0..2 {
        let o = 3 * n;
        r[(o, o)] = c;
        r[(o, o + 1)] = -s;
        r[(o + 1, o)] = s;
        r[(o + 1, o + 1)] = c;
        r[(o + 2, o + 2)] = 1.0;
    }
    r
}

/// The thesis's linear element, built literally from eqs. 3.9, 3.11, 3.12 and 3.15 in the
/// thesis's DOFs `[u_x, u_y, lφ]` per node, then converted to plain rotations `φ` by the
/// diagonal scaling `D = diag(1, 1, l, 1, 1, l)`: `K_φ = D (Tᵀ Bᵀ Ŝ B T) D`, where `B` maps the
/// local DOFs to the generalised strains (3.9) and `Ŝ` is the constitutive matrix (3.11).
fn thesis_stiffness(l: f64, beta: f64, s: &Section) -> Matrix6 {
    // ε = B û with û = [ux1, uy1, lφ1, ux2, uy2, lφ2] (local axes):
    // ε1 = ux2 − ux1, ε2 = uy1 − uy2 + lφ1, ε3 = lφ2 − lφ1.
    #[rustfmt::skip]
    let b = SMatrix::<f64, 3, 6>::from_row_slice(&[
        -1.0, 0.0, 0.0, 1.0, 0.0, 0.0,
        0.0, 1.0, 1.0, 0.0, -1.0, 0.0,
        0.0, 0.0, -1.0, 0.0, 0.0, 1.0,
    ]);
    // Ŝ = (E/l³) [[A l², 0, 0], [0, 12 I, 6 I], [0, 6 I, 4 I]].
    let e_l3 = 1.0 / (l * l * l);
    #[rustfmt::skip]
    let s_hat = Matrix3::from_row_slice(&[
        s.ea * l * l * e_l3, 0.0, 0.0,
        0.0, 12.0 * s.ei * e_l3, 6.0 * s.ei * e_l3,
        0.0, 6.0 * s.ei * e_l3, 4.0 * s.ei * e_l3,
    ]);
    // The local stiffness in the virtual-work form δwᵢ = δεᵀσ: K̂ = Bᵀ Ŝ B.
    let k_local = b.transpose() * s_hat * b;
    // Global = R(β) local per node (3.12), so local = R(β)ᵀ global: T = blockdiag(R(β)ᵀ).
    let t = block_rotation(beta).transpose();
    let k_lphi = t.transpose() * k_local * t;
    let mut d = Matrix6::identity();
    d[(2, 2)] = l;
    d[(5, 5)] = l;
    d * k_lphi * d
}
