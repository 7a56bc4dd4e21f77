//! Release-only validation: the unit cell and the RVE at U1 = U2 = 0 give the same shear stress
//! within error bars (thesis §4.2, Fig. 4.2).
//!
//! Run with
//! `cargo test --release -p mikado-rve --test ensemble -- --ignored --nocapture unit_cell_vs_rve_ensemble`
use mikado_network::{BoundaryModel, CrosslinkKind};
use mikado_rve::{BcSet, Loading, NetworkProblem};
use mikado_solve::{FaerLdlt, Newton, NewtonSettings, NoObserver, Stepper, System};
use mikado_testkit::*;

/// Shear curve τ̄(Γ) at Γ = 0.1, 0.3, 0.5 and the mean Newton iterations per step.
fn curve(model: BoundaryModel, density: f64, seed: u64) -> Result<([f64; 3], f64, f64), String> {
    let mesh = generated(density, 4.0, seed, model, CrosslinkKind::Rigid, 2);
    let loading = Loading::simple_shear(mesh.box_size, 0.5, 50, BcSet::Fixed).unwrap();
    let p = NetworkProblem::new(&mesh, section(1e-3), loading.macro_set()).unwrap();
    let lmin = mesh
        .elements
        .iter()
        .map(|e| e.length)
        .fold(1.0f64, f64::min);
    println!(
        "{model:?} seed {seed}: {} unknowns, {} elements, shortest element {lmin:.2e}",
        p.dof_map().n_unknowns(),
        mesh.elements.len()
    );
    let t0 = std::time::Instant::now();
    let system = System::new(&p, Box::new(FaerLdlt::new())).unwrap();
    let newton = Newton::new(NewtonSettings {
        // Round-off floor: ~1e-16·|u|·EA/l_min, with l_min down to ~1e-8 L in generated
        // networks (near-coincident crossings).
        residual_tol: 1e-7,
        max_iterations: 100,
        // Soft (bending) modes make the Newton increment large where the residual is already
        // small; the residual is the criterion that matters for the stresses.
        increment_tol: 1e-3,
        ..NewtonSettings::default()
    });
    let x0 = p.zero_state();
    let (path, sched) = loading.load_path(0, p.dof_map(), [0.0; 3]).unwrap();
    let mut st =
        Stepper::new(system, Box::new(newton), x0, "shear", Box::new(path), sched).unwrap();
    let mut out = [0.0; 3];
    let mut iters = 0;
    let mut steps = 0;
    while !st.is_finished() {
        let r = st.step(&p, &mut NoObserver);
        if let Some(f) = r.failure() {
            return Err(format!("{model:?} seed {seed}: {f}"));
        }
        iters += r.iterations;
        steps += 1;
        let x = st.state();
        let g = p.strains(x).unwrap().gamma;
        for (k, target) in [0.1, 0.3, 0.5].iter().enumerate() {
            if (g - target).abs() < 1e-9 {
                out[k] = p.stress_bar(x).unwrap().tau;
            }
        }
    }
    Ok((out, t0.elapsed().as_secs_f64(), iters as f64 / steps as f64))
}

/// ρ̄ = 13, box 4L × 4L, l_b/L = 1e-3, seeds 1–6: the mean τ̄ of the two models differ by less
/// than three standard errors of the difference (the thesis: "the difference is only marginally
/// small ... large error bars"). A seed whose curve the solver cannot finish (in either model)
/// is reported and left out of both ensembles; at least 4 seeds must remain. Measured at
/// commit time: seeds 3 (RVE, Γ = 0.34) and 5 (both, Γ = 0.01; an element of 3e-6 L) hit the
/// Newton iteration limit with the residual already below tolerance but increments > 1e-3 L
/// (soft bending modes); means τ̄(0.1, 0.3, 0.5) = unit cell 1.95e-3, 5.31e-2, 0.182 vs RVE
/// 1.08e-3, 4.27e-2, 0.159 (4 seeds, s.e. of the difference 6.7e-4, 1.3e-2, 3.5e-2).
#[test]
#[ignore]
fn unit_cell_vs_rve_ensemble() {
    let seeds = 1..=6u64;
    let mut uc = Vec::new();
    let mut rve = Vec::new();
    for s in seeds {
        let (ra, rb) = (
            curve(BoundaryModel::UnitCell, 13.0, s),
            curve(BoundaryModel::Periodic, 13.0, s),
        );
        let ((a, ta, ia), (b, tb, ib)) = match (ra, rb) {
            (Ok(a), Ok(b)) => (a, b),
            (a, b) => {
                println!("seed {s} left out: {:?} {:?}", a.err(), b.err());
                continue;
            }
        };
        println!(
            "seed {s}: unit cell τ̄ = {a:.4?} ({ta:.2} s, {ia:.2} it/step); RVE τ̄ = {b:.4?} \
             ({tb:.2} s, {ib:.2} it/step)"
        );
        uc.push(a);
        rve.push(b);
    }
    assert!(uc.len() >= 4, "only {} seeds finished", uc.len());
    let n = uc.len() as f64;
    for k in 0..3 {
        let mean = |v: &[[f64; 3]]| v.iter().map(|r| r[k]).sum::<f64>() / n;
        let var =
            |v: &[[f64; 3]], m: f64| v.iter().map(|r| (r[k] - m).powi(2)).sum::<f64>() / (n - 1.0);
        let (mu, mr) = (mean(&uc), mean(&rve));
        let se = ((var(&uc, mu) + var(&rve, mr)) / n).sqrt();
        println!(
            "Γ = {}: unit cell {mu:.4e}, RVE {mr:.4e}, s.e. of difference {se:.2e}",
            [0.1, 0.3, 0.5][k]
        );
        assert!(mu > 0.0 && mr > 0.0);
        assert!(
            (mu - mr).abs() < 3.0 * se,
            "Γ index {k}: {mu} vs {mr} (s.e. {se})"
        );
    }
}
