//! The snapshots of `mikado::post` on a tiny sheared network: the state handed to `mikado-post`
//! reproduces the problem's own chords, the histograms have unit area, the principal
//! directions are those of the macro DOFs, the slack is non-negative and zero at Γ = 0, the
//! step choice of `outputs.snapshot_strains`, and the files `orientation_<step>.csv/.json`.

use mikado::post::{
    pick_snapshots, snapshot, summary_file_name, write_snapshots, OrientationRow, SnapshotError,
    SnapshotReport, Snapshotter, ORIENTATION_COLUMNS,
};
use mikado::{Model, NoObserver, Scene, SceneError, Simulation, StateError};
use mikado_core::ElementId;
mod common;

use common::tiny;
use mikado_post::principal::principal_of_macro;

/// Simple shear of the tiny RVE to Γ = 0.3 in 3 steps, run to the end.
fn sheared() -> Simulation {
    let mut sim = Simulation::builder(tiny(3))
        .bending_length(1e-2)
        .simple_shear(0.3, 3)
        .build()
        .unwrap();
    sim.run(&mut NoObserver).unwrap();
    assert_eq!(sim.results().steps.len(), 3);
    sim
}

fn area(rows: &[OrientationRow], f: impl Fn(&OrientationRow) -> f64) -> f64 {
    rows.iter().map(|r| f(r) * (r.phi_hi - r.phi_lo)).sum()
}

/// Every element chord `mikado-post` computes from the state equals the problem's own chord:
/// node displacements, rotations and macro DOFs (with the image shifts) are wired right.
fn assert_chords_match(sim: &Simulation, x: &[f64]) {
    let state = sim.deformed_state_at(x).unwrap();
    let view = state.view(sim.mesh()).unwrap();
    for e in 0..sim.mesh().elements.len() {
        let e = ElementId::new(e);
        let a = view.current_chord(e);
        let b = sim.problem().element_chord(x, e).unwrap();
        // Both are d0 + u_b − u_a + shift terms of O(1) numbers: round-off only.
        assert!(
            (a[0] - b[0]).abs() < 1e-12 && (a[1] - b[1]).abs() < 1e-12,
            "element {e:?}: post {a:?}, problem {b:?}"
        );
    }
}

#[test]
fn the_deformed_state_reproduces_the_problems_chords() {
    let sim = sheared();
    let now = sim.deformed_state();
    assert_eq!(now, sim.deformed_state_at(sim.unknowns()).unwrap());
    assert_eq!(now.macro_q, sim.macro_dofs());
    assert_eq!(now.node_displacements.len(), sim.mesh().nodes.len());
    assert_eq!(now.rotations.len(), sim.mesh().n_rotations);
    for rec in &sim.results().steps {
        assert_chords_match(&sim, &rec.state.x);
    }
    assert_chords_match(&sim, &sim.problem().zero_state());
}

#[test]
fn unit_cell_macro_dofs_are_the_plate_displacement() {
    let mut sim = Simulation::builder(tiny(3))
        .model(Model::UnitCell)
        .bending_length(1e-2)
        .simple_shear(0.1, 2)
        .build()
        .unwrap();
    sim.run(&mut NoObserver).unwrap();
    let st = sim.deformed_state();
    let ly0 = sim.mesh().box_size[1];
    // U1 = U2 = 0, U12 = Γ ly0 (the schedule's Γ, round-off only).
    assert_eq!(st.macro_q[0], 0.0);
    assert_eq!(st.macro_q[1], 0.0);
    assert!(
        (st.macro_q[2] - 0.1 * ly0).abs() < 1e-12,
        "{:?}",
        st.macro_q
    );
    assert_chords_match(&sim, sim.unknowns());
    // The plates cut the sections that cross the top/bottom boundary into two pieces with
    // one SegmentId: each piece is its own chain, so there are more chains than ids.
    let shooter = Snapshotter::new(&sim, 18).unwrap();
    let mut ids: Vec<_> = sim
        .mesh()
        .elements
        .iter()
        .filter_map(|e| e.segment)
        .collect();
    ids.sort();
    ids.dedup();
    assert!(shooter.chains().chains.len() > ids.len());
    let snap = shooter.snapshot(&sim, sim.unknowns()).unwrap();
    assert_eq!(snap.summary.sections, shooter.chains().chains.len());
    assert!(snap.summary.slack_sum >= 0.0);
    let p = principal_of_macro(sim.mesh().box_size, [0.0, 0.0, 0.1 * ly0]).unwrap();
    assert!((snap.summary.principal.angle1_deg - p.angle1_deg).abs() < 1e-9);
}

#[test]
fn histograms_have_unit_area_and_slack_is_non_negative() {
    let sim = sheared();
    let shooter = Snapshotter::new(&sim, 18).unwrap();
    let mut states: Vec<Vec<f64>> = vec![sim.problem().zero_state()];
    states.extend(sim.results().steps.iter().map(|r| r.state.x.clone()));
    for (k, x) in states.iter().enumerate() {
        let snap = shooter.snapshot(&sim, x).unwrap();
        assert_eq!(snap.rows.len(), 18);
        assert_eq!(snap.summary.bins, 18);
        // Sums of 18 non-negative terms normalised to 1: round-off only.
        for (name, a) in [
            ("dodf_count", area(&snap.rows, |r| r.dodf_count)),
            ("dodf_length", area(&snap.rows, |r| r.dodf_length)),
            ("codf", area(&snap.rows, |r| r.codf)),
        ] {
            assert!((a - 1.0).abs() < 1e-12, "state {k}: area of {name} = {a}");
        }
        // Slack: contour length ≥ sum of chords ≥ end-to-end distance.
        assert!(snap.rows.iter().all(|r| r.sof >= 0.0), "state {k}");
        assert!(snap.summary.total_slack >= 0.0 && snap.summary.slack_sum >= 0.0);
        assert!(snap.summary.sections > 0);
        if k == 0 {
            // Γ = 0, the generated network is straight: slack is round-off, the SOF area
            // equals S̄, and the CODF of F = I is the isotropic 1/π.
            assert!(snap.summary.slack_sum < 1e-12, "{}", snap.summary.slack_sum);
            assert!(snap
                .rows
                .iter()
                .all(|r| (r.codf - 1.0 / std::f64::consts::PI).abs() < 1e-12));
            assert_eq!(snap.summary.non_affinity, None);
        } else {
            // Sheared, rigid crosslinks, l_b = 0.01 L: the sections bend.
            assert!(snap.summary.slack_sum > 0.0, "state {k}");
        }
        let s_bar = area(&snap.rows, |r| r.sof);
        assert!((s_bar - snap.summary.total_slack).abs() < 1e-12 * (1.0 + s_bar));
    }
}

#[test]
fn principal_directions_are_those_of_the_macro_dofs() {
    let sim = sheared();
    let snap = snapshot(&sim, sim.unknowns(), 18).unwrap();
    let p = principal_of_macro(sim.mesh().box_size, sim.macro_dofs()).unwrap();
    assert_eq!(snap.summary.principal, p);
    assert_eq!(snap.summary.macro_q, sim.macro_dofs());
    // And they are the thesis's values at Γ = 0.3 (eq. 6.14, given to 3 digits).
    let v1 = snap.summary.principal.v1;
    assert!(
        (v1[0] - 0.758).abs() < 5e-4 && (v1[1] - 0.653).abs() < 5e-4,
        "{v1:?}"
    );
}

#[test]
fn snapshot_strains_pick_the_nearest_converged_step() {
    let sim = sheared(); // Γ = 0.1, 0.2, 0.3 at steps 1, 2, 3
    let (picks, skipped) = pick_snapshots(sim.results(), &[0.0, 0.3, 0.14, 0.29, 0.9, -1.0]);
    let got: Vec<(usize, Option<usize>, Vec<f64>)> = picks
        .iter()
        .map(|p| (p.step, p.record, p.requested_gamma.clone()))
        .collect();
    assert_eq!(
        got,
        vec![
            (0, None, vec![0.0]),
            (1, Some(0), vec![0.14]),
            (3, Some(2), vec![0.3, 0.29]),
        ]
    );
    assert_eq!(picks[0].stage, "reference");
    assert_eq!(picks[2].stage, "shear");
    // Farther than half a step increment (0.05) from every state: not reached.
    assert_eq!(skipped, vec![0.9, -1.0]);
}

#[test]
fn gamma_zero_after_a_prestrain_is_the_end_of_the_prestrain() {
    let mut sim = Simulation::builder(tiny(3))
        .bending_length(1e-2)
        .stage(mikado::Stage::uniaxial(mikado::Axis::E1, 0.01, 2).named("prestrain"))
        .simple_shear(0.1, 1)
        .build()
        .unwrap();
    sim.run(&mut NoObserver).unwrap();
    let (picks, _) = pick_snapshots(sim.results(), &[0.0]);
    assert_eq!(picks.len(), 1);
    assert_eq!((picks[0].step, picks[0].record), (2, Some(1)));
}

#[test]
fn files_are_written_with_the_exact_header_and_read_back() {
    let sim = sheared();
    let dir = std::env::temp_dir().join(format!("mikado-post-test-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let w = write_snapshots(&sim, &[0.0, 0.3, 0.9], 12, &dir).unwrap();
    assert_eq!(w.skipped, vec![0.9]);
    assert_eq!(w.files.len(), 4);
    for step in [0, 3] {
        let csv = std::fs::read_to_string(dir.join(format!("orientation_{step}.csv"))).unwrap();
        let mut lines = csv.lines();
        assert_eq!(
            lines.next(),
            Some("phi_lo,phi_hi,dodf_count,dodf_length,sof,codf")
        );
        assert_eq!(
            ORIENTATION_COLUMNS,
            "phi_lo,phi_hi,dodf_count,dodf_length,sof,codf"
        );
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), 12);
        assert!(rows.iter().all(|r| r.len() == 6));
        assert_eq!(rows[0][0], 0.0);
        assert!((rows[11][1] - std::f64::consts::PI).abs() < 1e-15);
        let json = std::fs::read_to_string(dir.join(summary_file_name(step))).unwrap();
        let report: SnapshotReport = serde_json::from_str(&json).unwrap();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        for key in [
            "total_slack",
            "principal",
            "affine_stress",
            "non_affinity",
            "requested_gamma",
        ] {
            assert!(v.get(key).is_some(), "{key} missing in {json}");
        }
        assert_eq!(report.step, step);
        assert_eq!(&report, w.reports.iter().find(|r| r.step == step).unwrap());
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn after_a_failed_step_the_converged_snapshots_are_written() {
    let mut sim = Simulation::builder(tiny(3))
        .bending_length(1e-2)
        .simple_shear(0.3, 3)
        .build()
        .unwrap();
    sim.step().unwrap().unwrap();
    // One Newton iteration, no step cutting, a tolerance below round-off: step 2 fails.
    sim.set_solver_options(mikado::SolverOptions {
        max_iterations: 1,
        max_step_cuts: 0,
        tolerance: 1e-15,
        ..mikado::SolverOptions::default()
    })
    .unwrap();
    assert!(sim.run(&mut NoObserver).is_err());
    let dir = std::env::temp_dir().join(format!("mikado-post-fail-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let w = write_snapshots(&sim, &[0.0, 0.1, 0.3], 18, &dir).unwrap();
    let steps: Vec<usize> = w.reports.iter().map(|r| r.step).collect();
    assert_eq!(steps, vec![0, 1]);
    // Γ = 0.3 was not reached: not replaced by step 1.
    assert_eq!(w.skipped, vec![0.3]);
    assert!(dir.join("orientation_1.csv").is_file());
    assert!(!dir.join("orientation_3.csv").exists());
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_input_is_a_typed_error() {
    let sim = sheared();
    assert!(matches!(
        Snapshotter::new(&sim, 0),
        Err(SnapshotError::Post(_))
    ));
    assert!(matches!(
        snapshot(&sim, &[0.0; 3], 18),
        Err(SnapshotError::State(StateError::Length { got: 3, .. }))
    ));
    let mut x = sim.unknowns().to_vec();
    x[0] = f64::NAN;
    assert!(matches!(
        sim.deformed_state_at(&x),
        Err(StateError::NonFinite { index: 0, .. })
    ));
}

#[test]
fn scene_orientation_bins_default_and_range() {
    let base = "[network]\ndensity = 13.0\n[[stages]]\nsteps = 2\ngamma = 0.1\n";
    let s = Scene::from_toml_str(base, "test").unwrap();
    assert_eq!(s.outputs.orientation_bins, 18);
    let s =
        Scene::from_toml_str(&format!("{base}[outputs]\norientation_bins = 36\n"), "test").unwrap();
    assert_eq!(s.outputs.orientation_bins, 36);
    assert_eq!(
        Scene::from_toml_str(&s.to_toml().unwrap(), "test").unwrap(),
        s
    );
    let bad =
        Scene::from_toml_str(&format!("{base}[outputs]\norientation_bins = 0\n"), "test").unwrap();
    match bad.config() {
        Err(SceneError::OutOfRange { key, .. }) => assert_eq!(key, "outputs.orientation_bins"),
        other => panic!("{other:?}"),
    }
}
