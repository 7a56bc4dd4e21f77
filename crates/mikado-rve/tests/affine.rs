//! A prescribed affine deformation x_n = F X_n of a network with hinged crosslinks, rotations set
//! to each filament's chord rotation: zero bending energy, and the analytically summed stress.
//! Along the affine path every chord is d_e = F d0_e, so with T_e = EA (l_e − l0)/l0
//! (reference: the element's stretching law, mikado-beam docs)
//!
//!   dE/dQ = Σ_e T_e ∂l_e/∂Q,   W = (1/A) Σ_e T_e d_e ⊗ d_e / l_e,
//!   dE/dU2 / lx = W_yy,  dE/dU12 / lx = W_xy,  dE/dU1 / ly = W_xx − (U12/ly) W_xy.
//!
//! Tolerances: the sums agree up to round-off: the elements' local rotations φ are ~1e-16 rad
//! instead of 0, which gives the shortest elements (l0 ~ 1e-3) transverse forces ~6EI φ/l0²;
//! observed ~1e-11 relative, accepted 1e-9 relative. The total derivative by
//! central differences with h = 1e-6 along a path whose energy has third derivative
//! ≲ EA·Σ l0 ≲ 1e3 has error ≲ 1e-10, compared at 1e-6 relative.
use mikado_core::ElementId;
use mikado_network::CrosslinkKind;
use mikado_rve::{MacroSet, NetworkProblem};
use mikado_testkit::*;
use proptest::prelude::*;

fn analytic(p: &NetworkProblem, q: [f64; 3]) -> ([f64; 3], [[f64; 2]; 2]) {
    let [lx0, ly0] = p.dof_map().reference_box();
    let (lx, ly) = (lx0 + q[0], ly0 + q[1]);
    let ea = p.section().ea;
    let mut de = [0.0; 3];
    let mut w = [[0.0; 2]; 2];
    for e in 0..p.n_elements() {
        let g = p.element_geometry(ElementId::new(e)).unwrap();
        let d0 = [g.length * g.angle.cos(), g.length * g.angle.sin()];
        let d = [d0[0] * lx / lx0 + q[2] * d0[1] / ly0, d0[1] * ly / ly0];
        let l = d[0].hypot(d[1]);
        let t = ea * (l - g.length) / g.length;
        de[0] += t * d[0] * d0[0] / (lx0 * l);
        de[1] += t * d[1] * d0[1] / (ly0 * l);
        de[2] += t * d[0] * d0[1] / (ly0 * l);
        for i in 0..2 {
            for j in 0..2 {
                w[i][j] += t * d[i] * d[j] / (l * lx * ly);
            }
        }
    }
    (de, w)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 16, .. ProptestConfig::default() })]

    #[test]
    fn affine_deformation_gives_the_analytic_stress(
        seed in 0u64..4,
        u1 in -0.2f64..0.2, u2 in -0.2f64..0.2, u12 in -0.6f64..0.6,
    ) {
        let mesh = rve_mesh(30, 2.0, seed, CrosslinkKind::Hinged, 2);
        prop_assume!(mesh.elements.len() > 20);
        let p = NetworkProblem::new(&mesh, section(0.03), MacroSet::ALL).unwrap();
        let q = [u1, u2, u12];
        let x = p.affine_state(q).unwrap();
        let en = p.energies(&x).unwrap();
        prop_assert!(en.bend <= 1e-20 * (1.0 + en.stretch), "bending {} stretch {}", en.bend, en.stretch);
        // Every chord is F d0.
        let [lx0, ly0] = mesh.box_size;
        for e in 0..p.n_elements() {
            let id = ElementId::new(e);
            let g = p.element_geometry(id).unwrap();
            let d0 = [g.length * g.angle.cos(), g.length * g.angle.sin()];
            let d = p.element_chord(&x, id).unwrap();
            let fd = [d0[0] * (lx0 + u1) / lx0 + u12 * d0[1] / ly0, d0[1] * (ly0 + u2) / ly0];
            prop_assert!((d[0] - fd[0]).abs() < 1e-12 && (d[1] - fd[1]).abs() < 1e-12);
        }
        let (de, w_an) = analytic(&p, q);
        // Virial = analytic sum.
        let w = p.virial_stress(&x).unwrap();
        let ws = w_an.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
        for i in 0..2 {
            for j in 0..2 {
                prop_assert!((w[i][j] - w_an[i][j]).abs() <= 1e-9 * ws + 1e-15, "W[{i}][{j}] {} vs {} (min l0 {})", w[i][j], w_an[i][j], (0..p.n_elements()).map(|e| p.element_geometry(ElementId::new(e)).unwrap().length).fold(1.0f64, f64::min));
            }
        }
        // Total derivative along the affine path by central differences.
        let h = 1e-6;
        let ds = de.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for k in 0..3 {
            let mut qp = q;
            qp[k] += h;
            let mut qm = q;
            qm[k] -= h;
            let ep = p.energy(&p.affine_state(qp).unwrap()).unwrap();
            let em = p.energy(&p.affine_state(qm).unwrap()).unwrap();
            let fd = (ep - em) / (2.0 * h);
            prop_assert!((fd - de[k]).abs() <= 1e-6 * ds + 1e-12, "dE/dQ{k}: FD {fd} vs {}", de[k]);
        }
        // The stress components of the analytic formula.
        let (lx, ly) = (lx0 + u1, ly0 + u2);
        prop_assert!((de[1] / lx - w_an[1][1]).abs() <= 1e-12 * ws + 1e-15);
        prop_assert!((de[2] / lx - w_an[0][1]).abs() <= 1e-12 * ws + 1e-15);
        prop_assert!((de[0] / ly - (w_an[0][0] - u12 / ly * w_an[0][1])).abs() <= 1e-12 * ws + 1e-15);
    }
}

/// `max_local_rotation`: zero at the reference state and along an affine path with the rotations
/// set to the chord rotations (hinged crosslinks, the state above: φ ~ 1e-16), invariant under a
/// rigid rotation of every node rotation together with the chords (here: only the rotations move,
/// so it measures exactly the added rotation).
#[test]
fn max_local_rotation_measures_end_rotation_from_the_chord() {
    let mesh = rve_mesh(30, 2.0, 1, CrosslinkKind::Hinged, 2);
    let p = NetworkProblem::new(&mesh, section(0.03), MacroSet::ALL).unwrap();
    let x0 = p.zero_state();
    let (m0, e0) = p.max_local_rotation(&x0).unwrap();
    assert_eq!(m0, 0.0);
    assert!(e0.is_some());
    let x = p.affine_state([0.1, -0.05, 0.3]).unwrap();
    let (m, _) = p.max_local_rotation(&x).unwrap();
    // Round-off of the chord angle: a few ε_mach.
    assert!(m < 1e-12, "affine state: max |φ| = {m}");
    // Rotate every rotation unknown by 0.25 rad more: each element end now sits 0.25 rad off its
    // chord (the chords did not move), so the maximum is 0.25 up to the affine state's round-off.
    let mut y = x.clone();
    let map = p.dof_map();
    for r in 0..map.n_rotations() {
        if let Some(i) = map.rotation_unknown(mikado_core::RotationId::new(r)) {
            y[i] += 0.25;
        }
    }
    let (m1, _) = p.max_local_rotation(&y).unwrap();
    assert!((m1 - 0.25).abs() < 1e-12, "max |φ| = {m1}, expected 0.25");
    // Every element is 0.25 off: all of them beyond 0.2, none beyond 0.3.
    assert_eq!(p.fraction_rotated_beyond(&y, 0.2).unwrap(), 1.0);
    assert_eq!(p.fraction_rotated_beyond(&y, 0.3).unwrap(), 0.0);
    assert_eq!(p.fraction_rotated_beyond(&x, 0.2).unwrap(), 0.0);
}
