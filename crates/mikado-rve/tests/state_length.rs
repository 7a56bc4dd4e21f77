//! Issue 12: every reader of `NetworkProblem` that takes a state `x` refuses a state of the
//! wrong length with `RveError::StateLength { got, expected }` instead of indexing out of
//! bounds (or, for a longer state, silently reading a prefix). One property test per reader
//! family, over all wrong lengths up to twice the right one plus a few, on three problems that
//! take different code paths: an exact periodic RVE with a macro term, the same with penalty
//! ties, and a unit cell (top-plate reactions).
use mikado_network::CrosslinkKind;
use mikado_rve::{
    MacroEval, MacroSet, MacroState, MacroTerm, NetworkProblem, Periodicity, RveError,
};
use mikado_testkit::*;
use proptest::prelude::*;
use std::sync::OnceLock;

/// A smooth macro term, so that the readers that add it take that path too.
struct Term;
impl MacroTerm for Term {
    fn eval(&self, s: &MacroState) -> MacroEval {
        let a = s.lx() * s.ly() - 4.0;
        MacroEval {
            energy: 0.3 * a * a,
            grad: [0.6 * a * s.ly(), 0.6 * a * s.lx(), 0.0],
            hess: [[0.0; 3]; 3],
        }
    }
}

/// The three problems, built once.
fn problems() -> &'static [NetworkProblem] {
    static P: OnceLock<Vec<NetworkProblem>> = OnceLock::new();
    P.get_or_init(|| {
        let mesh = rve_mesh(20, 2.0, 1, CrosslinkKind::Rigid, 1);
        let rve = |periodicity| {
            NetworkProblem::builder(&mesh, section(1e-2))
                .macros(MacroSet::ALL)
                .periodicity(periodicity)
                .macro_term(Box::new(Term))
                .build()
                .unwrap()
        };
        let cell = unit_cell_mesh(20, 2.0, 2, CrosslinkKind::Hinged, 1);
        let shear = MacroSet {
            u1: false,
            u2: false,
            u12: true,
        };
        vec![
            rve(Periodicity::Exact),
            rve(Periodicity::PenaltyTie { stiffness: 50.0 }),
            NetworkProblem::new(&cell, section(1e-2), shear).unwrap(),
        ]
    })
}

/// A state of length `len` (values that would be a valid state if the length were right).
fn state(len: usize) -> Vec<f64> {
    (0..len).map(|i| 1e-3 * (i as f64 + 1.0).sin()).collect()
}

/// The typed length error for a state of length `got` against `p`.
fn is_length(r: RveError, got: usize, p: &NetworkProblem) -> bool {
    let expected = p.zero_state().len();
    r == RveError::StateLength { got, expected }
}

/// The length `k`-th wrong length for `p`: `k` itself, skipping the right one.
fn wrong(k: usize, p: &NetworkProblem) -> usize {
    let n = p.zero_state().len();
    if k >= n {
        k + 1
    } else {
        k
    }
}

/// Lengths to try: 0 ..= 2n + 4, the right length skipped by [`wrong`].
fn lengths() -> impl Strategy<Value = usize> {
    let n = problems()
        .iter()
        .map(|p| p.zero_state().len())
        .max()
        .unwrap();
    0..2 * n + 4
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Stresses: stress, network_stress, stress_bar, top_plate_stress, virial_stress.
    #[test]
    fn stress_readers_refuse_a_wrong_length(k in lengths()) {
        for p in problems() {
            let len = wrong(k, p);
            let x = state(len);
            prop_assert!(is_length(p.stress(&x).unwrap_err(), len, p));
            prop_assert!(is_length(p.network_stress(&x).unwrap_err(), len, p));
            prop_assert!(is_length(p.stress_bar(&x).unwrap_err(), len, p));
            prop_assert!(is_length(p.top_plate_stress(&x).unwrap_err(), len, p));
            prop_assert!(is_length(p.virial_stress(&x).unwrap_err(), len, p));
        }
    }

    /// Forces: conjugate_forces, network_conjugate_forces, node_forces.
    #[test]
    fn force_readers_refuse_a_wrong_length(k in lengths()) {
        for p in problems() {
            let len = wrong(k, p);
            let x = state(len);
            prop_assert!(is_length(p.conjugate_forces(&x).unwrap_err(), len, p));
            prop_assert!(is_length(p.network_conjugate_forces(&x).unwrap_err(), len, p));
            prop_assert!(is_length(p.node_forces(&x).unwrap_err(), len, p));
        }
    }

    /// Kinematics of the box: box_size, macro_state, macro_rate, strains.
    #[test]
    fn macro_readers_refuse_a_wrong_length(k in lengths()) {
        for p in problems() {
            let len = wrong(k, p);
            let x = state(len);
            prop_assert!(is_length(p.box_size(&x).unwrap_err(), len, p));
            prop_assert!(is_length(p.macro_state(&x).unwrap_err(), len, p));
            prop_assert!(is_length(p.macro_rate(&x, &|_| 1.0).unwrap_err(), len, p));
            prop_assert!(is_length(p.strains(&x).unwrap_err(), len, p));
        }
    }

    /// Energies: energy, tie_drift, check_tie_drift.
    #[test]
    fn energy_readers_refuse_a_wrong_length(k in lengths()) {
        for p in problems() {
            let len = wrong(k, p);
            let x = state(len);
            prop_assert!(is_length(p.energy(&x).unwrap_err(), len, p));
            prop_assert!(is_length(p.tie_drift(&x).unwrap_err(), len, p));
            prop_assert!(is_length(p.check_tie_drift(&x).unwrap_err(), len, p));
        }
    }
}

/// The right length still reads: every reader is `Ok` on a state of the right length, and the
/// unit cell alone has top-plate stresses.
#[test]
fn readers_accept_the_right_length() {
    for (i, p) in problems().iter().enumerate() {
        let x = state(p.zero_state().len());
        let s = p.stress(&x).unwrap();
        assert!(s.tau.is_finite());
        assert_eq!(p.top_plate_stress(&x).unwrap().is_some(), i == 2);
        assert!(p.network_stress(&x).is_ok() && p.stress_bar(&x).is_ok());
        assert!(p.virial_stress(&x).is_ok() && p.conjugate_forces(&x).is_ok());
        assert!(p.network_conjugate_forces(&x).is_ok() && p.node_forces(&x).is_ok());
        assert!(p.box_size(&x).is_ok() && p.macro_state(&x).is_ok());
        assert!(p.macro_rate(&x, &|_| 1.0).is_ok() && p.strains(&x).is_ok());
        assert!(p.energy(&x).unwrap() > 0.0 && p.tie_drift(&x).is_ok());
    }
}
