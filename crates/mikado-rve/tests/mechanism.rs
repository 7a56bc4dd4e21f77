//! Mechanisms told apart from stiffness (issue 10.2): the factorisation of a network tangent
//! reports a singular pivot only for a real zero-energy mode, and names an unknown of the part
//! that moves freely; a crosslink pair 1.2e-6 L apart at l_b = 1e-2 (a scaled pivot ratio near
//! 1e-13, regular but stiff) factorises.

use mikado_core::MacroDof;
use mikado_network::{BoundaryModel, CrosslinkKind};
use mikado_rve::{MacroSet, NetworkProblem, Unknown};
use mikado_solve::{FaerLlt, LinearError, System, DEFAULT_PIVOT_TOL};
use mikado_testkit::*;

/// Factorises the tangent of `fils` (periodic RVE of the unpruned network, so that nothing is
/// removed; macro DOFs prescribed, one node pinned by the DOF map) at the unstrained state, with
/// the given pivot tolerance.
fn factorise_tol(fils: &[Fil], lb: f64, tol: f64) -> (NetworkProblem, Result<(), LinearError>) {
    use mikado_network::{FilamentSpec, MeshOptions, Network};
    let specs = fils
        .iter()
        .map(|f| FilamentSpec {
            x: f.start[0] + 0.5 * f.length * f.angle.cos(),
            y: f.start[1] + 0.5 * f.length * f.angle.sin(),
            theta: f.angle,
            length: f.length,
            points: None,
        })
        .collect();
    // A merge distance of 1e-9 L, far below the micro segments of the stiff case (the library
    // default, 1e-4 L, would merge it away).
    let loose = Network::from_filaments([2.0, 2.0], specs).unwrap();
    let net = loose
        .with_degeneracy(mikado_network::DegeneracyPolicy {
            coincidence_tolerance: 1e-9,
            ..loose.degeneracy
        })
        .unwrap();
    let mesh = net
        .mesh(&MeshOptions {
            model: BoundaryModel::Periodic,
            crosslinks: CrosslinkKind::Rigid,
            ..MeshOptions::default()
        })
        .unwrap();
    let p = NetworkProblem::new(&mesh, section(lb), MacroSet::ALL).unwrap();
    let mut sys = System::new(&p, Box::new(FaerLlt::new().with_pivot_tolerance(tol))).unwrap();
    let macros: Vec<usize> = [MacroDof::U1, MacroDof::U2, MacroDof::U12]
        .iter()
        .filter_map(|&q| p.macro_unknown(q))
        .collect();
    sys.set_prescribed(&macros).unwrap();
    sys.assemble(&p, &p.zero_state()).unwrap();
    let r = sys.factorise(0.0);
    (p, r)
}

/// [`factorise_tol`] with the default pivot tolerance.
fn factorise(fils: &[Fil], lb: f64) -> (NetworkProblem, Result<(), LinearError>) {
    factorise_tol(fils, lb, DEFAULT_PIVOT_TOL)
}

/// A random network at ρ̄ = 13 in the 2L × 2L box (load-bearing; its dangling ends are rigidly
/// attached and carry no mechanism).
fn network() -> Vec<Fil> {
    random_filaments(52, 1.0, [2.0, 2.0], 7)
}

/// Where segment `a` crosses segment `b` (parameters along each), ignoring periodic images.
fn crossing(a: &Fil, b: &Fil) -> Option<(f64, f64)> {
    let (da, db) = (
        [a.angle.cos() * a.length, a.angle.sin() * a.length],
        [b.angle.cos() * b.length, b.angle.sin() * b.length],
    );
    let cross = da[0] * db[1] - da[1] * db[0];
    if cross.abs() < 1e-9 {
        return None;
    }
    let q = [b.start[0] - a.start[0], b.start[1] - a.start[1]];
    let t = (q[0] * db[1] - q[1] * db[0]) / cross;
    let s = (q[0] * da[1] - q[1] * da[0]) / cross;
    ((0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&s)).then_some((t, s))
}

#[test]
fn a_floating_cluster_is_a_mechanism_named_by_its_unknown() {
    let mut fils = network();
    // A small rigid cluster crossing nothing else: it can translate and rotate freely (the DOF
    // map pins one node of the network, not of the cluster).
    let found = (0..400).find_map(|k| {
        let c = [
            0.05 + 0.0047 * k as f64 % 1.9,
            0.05 + 0.0031 * k as f64 % 1.9,
        ];
        // A closed triangle of three short filaments (side 0.02 L, each extended by 0.005 L
        // past its two crossings), so that each has a segment between two crosslinks.
        let cross: Vec<Fil> = (0..3)
            .map(|m| {
                let phi = std::f64::consts::FRAC_PI_2 + 2.0 * std::f64::consts::PI * m as f64 / 3.0;
                let v = [c[0] + 0.0115 * phi.cos(), c[1] + 0.0115 * phi.sin()];
                let angle = phi + 5.0 * std::f64::consts::PI / 6.0;
                Fil {
                    start: [v[0] - 0.005 * angle.cos(), v[1] - 0.005 * angle.sin()],
                    angle,
                    length: 0.03,
                }
            })
            .collect();
        // No filament or periodic image of one may touch the cross (with a margin).
        let free = fils.iter().all(|f| {
            (-1..=1).all(|i| {
                (-1..=1).all(|j| {
                    let image = Fil {
                        start: [f.start[0] + 2.0 * i as f64, f.start[1] + 2.0 * j as f64],
                        ..*f
                    };
                    let (ca, sa) = (image.angle.cos(), image.angle.sin());
                    // Distance from the cross's centre to the image segment.
                    let q = [c[0] - image.start[0], c[1] - image.start[1]];
                    let t = (q[0] * ca + q[1] * sa).clamp(0.0, image.length);
                    let d = (q[0] - t * ca).hypot(q[1] - t * sa);
                    d > 0.05
                })
            })
        });
        free.then_some((c, cross))
    });
    let (c, cross) = found.expect("a free spot for the cross");
    fils.extend(cross);
    let (p, r) = factorise(&fils, 1e-2);
    let equation = match r {
        Err(LinearError::Singular { equation })
        | Err(LinearError::NotPositiveDefinite { equation }) => equation,
        other => panic!("a floating cluster must not factorise: {other:?}"),
    };
    // The named unknown belongs to the cross.
    let x0 = p.zero_state();
    match p.dof_map().unknown(equation) {
        Some(Unknown::Node(n, _)) => {
            let y = p.node_position(&x0, n).unwrap();
            let d = (y[0] - c[0]).hypot(y[1] - c[1]);
            assert!(d < 0.03, "node {n} at {y:?} is not on the cluster at {c:?}");
        }
        Some(Unknown::Rotation(_)) => {}
        other => panic!("equation {equation} is {other:?}"),
    }
}

/// A network with an extra filament crossing filament 0 `sep` from one of its crossings.
fn with_micro_segment(sep: f64) -> Vec<Fil> {
    let mut fils = network();
    let a = fils[0];
    let t = (1..fils.len())
        .filter_map(|j| crossing(&a, &fils[j]).map(|(t, _)| t))
        .find(|t| (0.05..0.95).contains(t))
        .expect("filament 0 has an inner crossing");
    let t_new = t + sep / a.length;
    let p = [
        a.start[0] + t_new * a.length * a.angle.cos(),
        a.start[1] + t_new * a.length * a.angle.sin(),
    ];
    let angle = a.angle + 1.0;
    fils.push(Fil {
        start: [p[0] - 0.5 * angle.cos(), p[1] - 0.5 * angle.sin()],
        angle,
        length: 1.0,
    });
    fils
}

/// A segment of 1.2e-6 L or 3e-6 L at l_b = 1e-2 (transverse stiffness 12 EI/h³ ≈ 7e14 and
/// 4e13 EA/L, some 1e13 times its neighbours') factorises with the default tolerance; at 1.2e-6 L
/// the old 1e-12 called it singular. This is the edge of `f64`: on this network a segment of
/// 1.5e-6 L gives a negative pivot under either tolerance (round-off of a ratio near 1e-15), which
/// is why generated networks merge crossings closer than 1e-4 L and never mesh below l_b.
#[test]
fn a_crosslink_pair_a_micro_length_apart_is_stiff_not_singular() {
    let (_, r) = factorise(&network(), 1e-2);
    assert_eq!(r, Ok(()), "the network itself must factorise");
    for sep in [1.2e-6, 3e-6] {
        let fils = with_micro_segment(sep);
        let (_, r) = factorise(&fils, 1e-2);
        assert_eq!(
            r,
            Ok(()),
            "{sep}: a stiff but regular tangent must factorise"
        );
    }
    let (_, old) = factorise_tol(&with_micro_segment(1.2e-6), 1e-2, 1e-12);
    assert!(
        matches!(old, Err(LinearError::Singular { .. })),
        "the old tolerance called it singular: {old:?}"
    );
}
