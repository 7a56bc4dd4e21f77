//! A converged state is a promise (issue 10.1): its stresses are right to 1e-6 relative at any
//! load level. Checked at Γ = 1e-7 and 1e-6, where the response is linear (τ ratios of exactly
//! 0.1 to O(Γ) = 1e-6), on a stiff network (a crosslink pair a few 1e-6 L apart at l_b = 1e-2)
//! and on generated networks; by the invariance of the linear shear modulus under a 90° turn of
//! the network in its square box (C_1212 → C_1212); and against the bare tangent predictor,
//! which earlier convergence tests accepted with zero iterations.

use mikado_network::{BoundaryModel, CrosslinkKind, FilamentSpec, MeshOptions, Network};
use mikado_rve::{BcSet, Loading, NetworkProblem};
use mikado_solve::NewtonSettings;
use mikado_testkit::*;

/// τ after one step to `gamma` (fixed box RVE), with the given Newton settings.
fn tau(mesh: &mikado_network::Mesh, lb: f64, gamma: f64, settings: NewtonSettings) -> f64 {
    let loading = Loading::simple_shear(mesh.box_size, gamma, 1, BcSet::Fixed).unwrap();
    let p = NetworkProblem::new(mesh, section(lb), loading.macro_set()).unwrap();
    let x = solve_with(&p, &loading, settings).pop().unwrap();
    p.stress(&x).unwrap().tau
}

fn mesh_of(net: &Network) -> mikado_network::Mesh {
    net.mesh(&MeshOptions {
        model: BoundaryModel::Periodic,
        crosslinks: CrosslinkKind::Rigid,
        ..MeshOptions::default()
    })
    .unwrap()
}

/// The two Newtons a converged state must not depend on: the library's default, and the one
/// the facade runs (local relaxation of the segments and of 16 crosslink patches).
fn newtons() -> [NewtonSettings; 2] {
    [
        NewtonSettings::default(),
        NewtonSettings {
            relaxation: true,
            ..NewtonSettings::default()
        },
    ]
}

/// The linear-response check: τ(1e-6)/τ(1e-7) = 10 to 1e-4 (the nonlinearity is O(Γ) ≈ 1e-6;
/// the rest is the solver's error at both loads, which the reaction test bounds by 1e-7), with
/// and without the local relaxation.
fn assert_linear(mesh: &mikado_network::Mesh, lb: f64) {
    for settings in newtons() {
        let t7 = tau(mesh, lb, 1e-7, settings.clone());
        let t6 = tau(mesh, lb, 1e-6, settings.clone());
        assert!(t7 > 0.0, "τ(1e-7) = {t7}");
        let ratio = t7 / t6;
        let relaxed = settings.relaxation;
        assert!(
            (ratio - 0.1).abs() < 1e-5,
            "τ(1e-7)/τ(1e-6) = {ratio} (relaxation {relaxed})"
        );
    }
}

#[test]
fn small_strain_response_is_linear_on_a_generated_network() {
    let net = generated_network(13.0, 3.0, 5, BoundaryModel::Periodic);
    assert_linear(&mesh_of(&net), 1e-3);
}

#[test]
fn small_strain_response_is_linear_on_a_dense_network() {
    let net = generated_network(38.0, 2.0, 1, BoundaryModel::Periodic);
    assert_linear(&mesh_of(&net), 1e-3);
}

#[test]
fn small_strain_response_is_linear_with_a_micro_segment_at_large_bending_length() {
    // A generated network plus a filament crossing one of its filaments 3e-6 L from an existing
    // crossing (merge distance 1e-6 L, so it stays a 3e-6 L segment), at l_b = 1e-2.
    let base = generated_network(13.0, 3.0, 2, BoundaryModel::Periodic);
    let mut list = base.filament_list();
    let a = list.filaments[0].clone();
    let (ca, sa) = (a.theta.cos(), a.theta.sin());
    // Find a crossing of filament 0 with another filament (no images needed: pick an inner one).
    let t = list.filaments[1..]
        .iter()
        .filter_map(|b| {
            let (cb, sb) = (b.theta.cos(), b.theta.sin());
            let cross = ca * sb - sa * cb;
            if cross.abs() < 1e-6 {
                return None;
            }
            let q = [b.x - a.x, b.y - a.y];
            let t = (q[0] * sb - q[1] * cb) / cross;
            let s = (q[0] * sa - q[1] * ca) / cross;
            (t.abs() < 0.4 * a.length && s.abs() < 0.5 * b.length).then_some(t)
        })
        .next()
        .expect("filament 0 crosses another");
    let t_new = t + 3e-6;
    let p = [a.x + t_new * ca, a.y + t_new * sa];
    list.filaments.push(FilamentSpec {
        x: p[0],
        y: p[1],
        theta: a.theta + 1.0,
        length: 1.0,
        points: None,
    });
    let loose = Network::from_filament_list(&list).unwrap();
    let mut net = loose
        .with_degeneracy(mikado_network::DegeneracyPolicy {
            coincidence_tolerance: 1e-6,
            ..loose.degeneracy
        })
        .unwrap();
    net.prune(BoundaryModel::Periodic).unwrap();
    let mesh = mesh_of(&net);
    let shortest = shortest_element(&mesh);
    assert!(
        shortest < 1e-5,
        "the micro segment is meshed: shortest {shortest}"
    );
    assert_linear(&mesh, 1e-2);
}

#[test]
fn linear_modulus_is_invariant_under_a_quarter_turn() {
    let b = 3.0;
    let net = generated_network(13.0, b, 5, BoundaryModel::Periodic);
    let mut list = Network::generate(&mikado_network::GeneratorOptions::new(
        [b, b],
        mikado_network::FilamentCount::Density(13.0),
        5,
    ))
    .unwrap()
    .filament_list();
    // (x, y, θ) → (b − y, x, θ + π/2): the same network turned about the box centre.
    for f in &mut list.filaments {
        let (x, y) = (f.x, f.y);
        f.x = (b - y).rem_euclid(b);
        f.y = x;
        f.theta += std::f64::consts::FRAC_PI_2;
    }
    let mut turned = Network::from_filament_list(&list).unwrap();
    turned.prune(BoundaryModel::Periodic).unwrap();
    let g = 1e-7;
    for settings in newtons() {
        let m0 = tau(&mesh_of(&net), 1e-3, g, settings.clone()) / g;
        let m1 = tau(&mesh_of(&turned), 1e-3, g, settings.clone()) / g;
        assert!(
            ((m1 - m0) / m0).abs() < 1e-5,
            "G = {m0} and turned {m1}: rel. {} (relaxation {})",
            (m1 - m0) / m0,
            settings.relaxation
        );
    }
}

/// The acceptance rule of the earlier solver: an absolute residual of 1e-8 EA and a small
/// increment, no reaction test (emulated with the reaction test switched off).
fn old_rule() -> NewtonSettings {
    NewtonSettings {
        residual_tol: 1.0,
        absolute_tol: 1e-8,
        reaction_tol: 1e30,
        roundoff_factor: 1000.0,
        ..NewtonSettings::default()
    }
}

/// A case where the old rule accepted a wrong state: at Γ = 1e-5 on the ρ̄ = 13 network it
/// accepts the tangent predictor (one unrefined solve of a tangent whose eigenvalues span many
/// decades), with τ off by 7.6e-4 relative (7.6e-6 at Γ = 1e-7; 3e-4 on a ρ̄ = 38 network), while
/// the default criterion iterates to within its 1e-7 of a solve with a 1e-10 reaction tolerance.
#[test]
fn the_old_rule_accepted_a_wrong_state_the_new_one_iterates() {
    let mesh = mesh_of(&generated_network(13.0, 3.0, 5, BoundaryModel::Periodic));
    let tight = NewtonSettings {
        reaction_tol: 1e-10,
        ..NewtonSettings::default()
    };
    let g = 1e-5;
    let reference = tau(&mesh, 1e-3, g, tight);
    let old = tau(&mesh, 1e-3, g, old_rule());
    let new = tau(&mesh, 1e-3, g, NewtonSettings::default());
    assert!(
        ((old - reference) / reference).abs() > 1e-4,
        "the old rule's answer {old} vs {reference}"
    );
    assert!(
        ((new - reference) / reference).abs() < 1e-7,
        "the default criterion's answer {new} vs {reference}"
    );
}
