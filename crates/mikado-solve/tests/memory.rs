//! The solvers' memory between solves (issue 12: a restored simulation continues bit for bit):
//! Newton carries its last Levenberg shift, the others nothing; bad memories are refused and
//! leave the solver as it was.

use mikado_solve::{Fire, FireSettings, Incremental, Newton, NonlinearSolver, SolveError};

#[test]
fn newton_keeps_its_last_shift_and_refuses_a_bad_one() {
    let mut newton = Newton::default();
    assert_eq!(newton.memory(), vec![0.0]);
    newton.set_memory(&[2.5e-3]).unwrap();
    assert_eq!(newton.memory(), vec![2.5e-3]);
    for bad in [&[-1.0][..], &[f64::NAN], &[f64::INFINITY]] {
        assert!(matches!(
            newton.set_memory(bad),
            Err(SolveError::BadSetting {
                name: "last_shift",
                ..
            })
        ));
    }
    assert!(matches!(
        newton.set_memory(&[]),
        Err(SolveError::Length {
            expected: 1,
            found: 0,
            ..
        })
    ));
    assert_eq!(
        newton.memory(),
        vec![2.5e-3],
        "a refused memory changes nothing"
    );
}

#[test]
fn fire_and_the_incremental_scheme_carry_nothing() {
    let mut fire = Fire::new(FireSettings::default());
    let mut inc = Incremental::new();
    for s in [&mut fire as &mut dyn NonlinearSolver, &mut inc] {
        assert!(s.memory().is_empty());
        s.set_memory(&[]).unwrap();
        assert!(matches!(
            s.set_memory(&[1.0]),
            Err(SolveError::Length {
                expected: 0,
                found: 1,
                ..
            })
        ));
    }
}
