//! `Report::at` gives, from one gradient-only pass, exactly (bit for bit) what the separate
//! reporting calls give: the same kernels summed in the same order. Checked on an RVE with a
//! macro term, the same with penalty ties, and a unit cell, each in a deformed state, and with
//! every axial strain measure.
use mikado_network::CrosslinkKind;
use mikado_rve::{
    AxialStrain, MacroEval, MacroSet, MacroState, MacroTerm, NetworkProblem, Periodicity, Report,
};
use mikado_testkit::*;

/// A smooth energy on the macro state, so that total and network stress differ.
struct Term;
impl MacroTerm for Term {
    fn eval(&self, s: &MacroState) -> MacroEval {
        let (lx, ly, u12) = (s.lx(), s.ly(), s.q[2]);
        MacroEval {
            energy: 0.3 * (lx * ly - 4.0).powi(2) + 0.1 * u12 * u12,
            grad: [
                0.6 * (lx * ly - 4.0) * ly,
                0.6 * (lx * ly - 4.0) * lx,
                0.2 * u12,
            ],
            hess: [[0.0; 3]; 3],
        }
    }
}

/// Small deterministic perturbation of every unknown on top of an affine state.
fn deformed(p: &NetworkProblem, q: [f64; 3]) -> Vec<f64> {
    let mut x = p.affine_state(q).unwrap();
    for (i, v) in x.iter_mut().enumerate() {
        *v += 0.005 * (1.3 * i as f64 + 0.7).sin();
    }
    x
}

fn assert_report_is_the_separate_calls(p: &NetworkProblem, x: &[f64]) {
    let r = Report::at(p, x).unwrap();
    assert_eq!(r.stress, p.stress(x).unwrap());
    assert_eq!(r.network_stress, p.network_stress(x).unwrap());
    assert_eq!(r.conjugate_forces, p.conjugate_forces(x).unwrap());
    assert_eq!(
        r.network_conjugate_forces,
        p.network_conjugate_forces(x).unwrap()
    );
    assert_eq!(r.energies, p.energies(x).unwrap());
    assert_eq!(r.strains, p.strains(x).unwrap());
    // Not vacuous: the state is stressed and bent.
    assert!(r.energies.bend > 0.0 && r.energies.stretch > 0.0);
    assert!(r.network_stress.tau != 0.0);
}

#[test]
fn the_report_is_the_separate_calls_bit_for_bit() {
    let mesh = rve_mesh(30, 2.0, 1, CrosslinkKind::Rigid, 2);
    for periodicity in [
        Periodicity::Exact,
        Periodicity::PenaltyTie { stiffness: 50.0 },
    ] {
        let p = NetworkProblem::builder(&mesh, section(1e-2))
            .macros(MacroSet::ALL)
            .periodicity(periodicity)
            .macro_term(Box::new(Term))
            .build()
            .unwrap();
        let x = deformed(&p, [0.05, -0.02, 0.2]);
        assert_report_is_the_separate_calls(&p, &x);
        let r = Report::at(&p, &x).unwrap();
        assert!(r.energies.macro_term > 0.0 && r.stress != r.network_stress);
        if periodicity != Periodicity::Exact {
            assert!(r.energies.tie > 0.0);
        }
    }
    let cell = unit_cell_mesh(30, 2.0, 2, CrosslinkKind::Hinged, 2);
    let macros = MacroSet {
        u1: false,
        u2: false,
        u12: true,
    };
    let p = NetworkProblem::new(&cell, section(1e-2), macros).unwrap();
    assert_report_is_the_separate_calls(&p, &deformed(&p, [0.0, 0.0, 0.3]));
}

/// `Report::at` once evaluated the elements with the default axial strain measure whatever the
/// problem's, so a `chord` or `bowing` run reported the arc-length stress. Each measure must
/// give its own numbers, and they must differ in a bent state (else the check is vacuous).
#[test]
fn the_report_uses_the_problems_axial_strain_measure() {
    let mesh = rve_mesh(30, 2.0, 1, CrosslinkKind::Rigid, 2);
    let mut taus = Vec::new();
    for measure in [
        AxialStrain::Chord,
        AxialStrain::ChordWithBowing,
        AxialStrain::ArcLength,
    ] {
        let p = NetworkProblem::builder(&mesh, section(1e-2))
            .macros(MacroSet::ALL)
            .axial_strain(measure)
            .build()
            .unwrap();
        let x = deformed(&p, [0.05, -0.02, 0.2]);
        assert_report_is_the_separate_calls(&p, &x);
        taus.push(Report::at(&p, &x).unwrap().stress.tau);
    }
    assert!(
        taus[0] != taus[1] && taus[1] != taus[2] && taus[0] != taus[2],
        "{taus:?}"
    );
}

/// `element_local` once used the default (arc-length) measure whatever the problem's, so the
/// facade's `ElementForces::axial` of a `chord` run was not the force that run's elements carry.
/// With the chord measure the strain is `(l − l0)/l0` exactly (to round-off of the division),
/// and `N = EA ε`; in a bent state the arc-length strain differs from it.
#[test]
fn element_local_uses_the_problems_axial_strain_measure() {
    use mikado_core::ElementId;
    let mesh = rve_mesh(30, 2.0, 1, CrosslinkKind::Rigid, 2);
    let build = |measure| {
        NetworkProblem::builder(&mesh, section(1e-2))
            .macros(MacroSet::ALL)
            .axial_strain(measure)
            .build()
            .unwrap()
    };
    let chord = build(AxialStrain::Chord);
    let arc = build(AxialStrain::ArcLength);
    let x = deformed(&chord, [0.05, -0.02, 0.2]);
    let mut differ = 0;
    for e in (0..chord.n_elements()).map(ElementId::new) {
        let l0 = chord.element_geometry(e).unwrap().length;
        let c = chord.element_local(&x, e).unwrap();
        let expected = (c.length - l0) / l0;
        assert!(
            (c.strain - expected).abs() <= 1e-14 * (1.0 + expected.abs()),
            "{e}"
        );
        assert_eq!(c.axial_force, chord.ea() * c.strain);
        differ += usize::from(arc.element_local(&x, e).unwrap().strain != c.strain);
    }
    assert!(
        differ > chord.n_elements() / 2,
        "{differ} of {}",
        chord.n_elements()
    );
}
