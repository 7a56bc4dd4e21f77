//! Linear moduli from the Hessian (`Simulation::moduli`) and the differential shear modulus of
//! the curve (`CurveRow::differential_modulus`), against the stepped curves they summarise, the
//! affine bound of `mikado-post`, and across the three axial strain measures.
//!
//! References:
//! * the moduli are derivatives of the stepped stresses at zero strain: each equals the
//!   central difference of a stepped stress between `∓1e-7` of one macro strain;
//! * the differential modulus is the derivative of τ̄ along the curve: the central difference of
//!   τ̄ between neighbouring steps approaches it as `ΔΓ²` (its error is `ΔΓ² τ̄'''/6`);
//! * the affine model (Voigt bound) of `mikado_post::affine`: with hinged crosslinks the affine
//!   field with straight segments costs no bending, so `G ≤ G_affine`, and the network
//!   approaches it as bending gets stiffer (large `l_b`) at high density.

mod common;

use mikado::{
    AxialStrain, BcSet, CrosslinkKind, CurveRow, MacroDof, Model, Network, NoObserver, Simulation,
    Stage,
};
use mikado_network::{FilamentCount, GeneratorOptions};

/// ρ̄ = `density` in a box of `box_size` (L = 1).
fn network(box_size: [f64; 2], density: f64, seed: u64) -> Network {
    Network::generate(&GeneratorOptions {
        box_size,
        count: FilamentCount::Density(density),
        seed,
        ..GeneratorOptions::default()
    })
    .unwrap()
}

fn rows(sim: &Simulation) -> Vec<CurveRow> {
    sim.results().rows().cloned().collect()
}

/// The slope of `f` against `e` between two rows.
fn slope(a: &CurveRow, b: &CurveRow, f: fn(&CurveRow) -> f64, e: fn(&CurveRow) -> f64) -> f64 {
    (f(b) - f(a)) / (e(b) - e(a))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// Every entry of the moduli is the slope of a stepped stress at `Γ, ε1, ε2 = ±1e-7` in a
/// rectangular box (so that `lx ≠ ly` tests the box-length factors of `C = D S D/A`), to 1e-6
/// relative. Why 1e-6: each stepped stress is resolved to 1e-7 of the largest reaction by
/// Newton's reaction test (and to 1e-15 EA absolutely, 2e-7 of these ~6e-9 EA forces), and the
/// central difference removes the curvature of the stress–strain curve to `O(δ²) ≈ 1e-14`.
/// Off-diagonal entries are compared against the diagonal they are coupled to (their own size
/// can be a few % of it).
#[test]
fn every_modulus_is_the_slope_of_a_stepped_stress_at_tiny_strain() {
    let d = 1e-7;
    let stages = [
        Stage::hold("e1-", 1).target(MacroDof::U1, -d),
        Stage::hold("e1+", 1).target(MacroDof::U1, d),
        Stage::hold("e1-0", 1).target(MacroDof::U1, 0.0),
        Stage::hold("e2-", 1).target(MacroDof::U2, -d),
        Stage::hold("e2+", 1).target(MacroDof::U2, d),
        Stage::hold("e2-0", 1).target(MacroDof::U2, 0.0),
        Stage::hold("g-", 1).target(MacroDof::U12, -d),
        Stage::hold("g+", 1).target(MacroDof::U12, d),
    ];
    let mut b = Simulation::builder(network([3.0, 2.2], 13.0, 2));
    for s in stages {
        b = b.stage(s);
    }
    let mut sim = b.build().unwrap();
    let m = sim.moduli().unwrap();
    assert_eq!(
        m.unknowns,
        sim.n_unknowns(),
        "the stages model U1, U2 and U12"
    );
    sim.run(&mut NoObserver).unwrap();
    let r = rows(&sim);
    let (s1, s2, tau) = (
        |x: &CurveRow| x.sigma1,
        |x: &CurveRow| x.sigma2,
        |x: &CurveRow| x.tau,
    );
    let (e1, e2, g) = (
        |x: &CurveRow| x.eps1,
        |x: &CurveRow| x.eps2,
        |x: &CurveRow| x.gamma,
    );
    let (c11, c22, c66) = (m.c11.unwrap(), m.c22.unwrap(), m.shear_modulus);
    let (c12, c16, c26) = (m.c12.unwrap(), m.c16.unwrap(), m.c26.unwrap());
    let tol = 1e-6;
    let check = |stepped: f64, modulus: f64, scale: f64, what: &str| {
        assert!(
            (stepped - modulus).abs() <= tol * scale,
            "{what}: stepped {stepped}, from the Hessian {modulus}"
        );
    };
    check(slope(&r[0], &r[1], s1, e1), c11, c11, "c11");
    check(slope(&r[0], &r[1], s2, e1), c12, c11, "c12 (σ2 under ε1)");
    check(slope(&r[0], &r[1], tau, e1), c16, c11, "c16 (τ under ε1)");
    check(slope(&r[3], &r[4], s2, e2), c22, c22, "c22");
    check(slope(&r[3], &r[4], s1, e2), c12, c22, "c12 (σ1 under ε2)");
    check(slope(&r[3], &r[4], tau, e2), c26, c22, "c26 (τ under ε2)");
    check(slope(&r[6], &r[7], tau, g), c66, c66, "shear modulus");
    check(slope(&r[6], &r[7], s1, g), c16, c66, "c16 (σ1 under Γ)");
    check(slope(&r[6], &r[7], s2, g), c26, c66, "c26 (σ2 under Γ)");
    let k = 0.25 * (c11 + c22 + 2.0 * c12);
    assert!(rel(m.bulk_modulus.unwrap(), k) < 1e-15);
    // The box is not square and the network not isotropic: the entries differ.
    assert!(rel(c11, c22) > 0.1 && c16.abs() > 1e-3 * c66);
}

/// The unit cell's shear modulus comes from the top plate's conjugate force; its other entries
/// are not defined. It equals the slope of the stepped curve (tolerance as above).
#[test]
fn unit_cell_shear_modulus_is_the_slope_of_its_curve() {
    let d = 1e-7;
    let mut sim = Simulation::builder(network([3.0, 2.2], 13.0, 2))
        .model(Model::UnitCell)
        .simple_shear(-d, 1)
        .simple_shear(d, 1)
        .build()
        .unwrap();
    let m = sim.moduli().unwrap();
    assert!(m.c11.is_none() && m.c22.is_none() && m.c12.is_none() && m.bulk_modulus.is_none());
    sim.run(&mut NoObserver).unwrap();
    let r = rows(&sim);
    let s = slope(&r[0], &r[1], |x| x.tau, |x| x.gamma);
    assert!(rel(m.shear_modulus, s) < 1e-6, "{} vs {s}", m.shear_modulus);
}

/// `--at-end`: the moduli of a strained state are the incremental ones; the shear modulus at a
/// fixed box equals the differential modulus of the last curve row (both are `dτ̄/dΓ` at that
/// state with the box held), to round-off of two factorisations (1e-9 relative).
#[test]
fn moduli_at_the_end_state_match_the_last_differential_modulus() {
    let mut sim = Simulation::builder(common::tiny(1))
        .simple_shear(0.05, 5)
        .build()
        .unwrap();
    let m0 = sim.moduli().unwrap();
    sim.run(&mut NoObserver).unwrap();
    let m = sim.moduli().unwrap();
    let k = sim
        .results()
        .last()
        .unwrap()
        .row
        .differential_modulus
        .unwrap();
    assert!(rel(m.shear_modulus, k) < 1e-9, "{} vs {k}", m.shear_modulus);
    assert!(
        rel(m.shear_modulus, m0.shear_modulus) > 1e-3,
        "the state matters"
    );
}

/// The central difference `(τ̄_{k+1} − τ̄_{k−1})/(Γ_{k+1} − Γ_{k−1})` has the error
/// `ΔΓ² τ̄'''/6 + O(ΔΓ⁴)` where τ̄ is smooth (plus the stresses' resolution 1e-7 |τ̄|/ΔΓ,
/// negligible here). Halving ΔΓ must divide the error by 4: over the interior steps of a curve
/// to Γ = 0.1 in 20 and 40 steps, the median of `error(ΔΓ)/error(ΔΓ/2)` is above 3 (not 4 exactly:
/// a buckling event between steps is a kink of τ̄(Γ), where the difference is only first order),
/// and away from such events the error is below 1 % of the modulus. Checked at a fixed box and
/// with the box free (where `K` includes the change of `lx`, `ly` with Γ).
#[test]
fn differential_modulus_is_the_limit_of_central_differences_of_the_curve() {
    for bc in [BcSet::Fixed, BcSet::Free] {
        let curve = |steps: usize| {
            let mut sim = Simulation::builder(network([3.0, 2.2], 13.0, 2))
                .stage(Stage::simple_shear(0.1, steps).bc(bc))
                .build()
                .unwrap();
            sim.run(&mut NoObserver).unwrap();
            // Index 0 is the reference state (its modulus is not used).
            let mut g = vec![0.0];
            let mut t = vec![0.0];
            let mut k = vec![f64::NAN];
            for r in sim.results().rows() {
                g.push(r.gamma);
                t.push(r.tau);
                k.push(r.differential_modulus.expect("U12 is prescribed"));
            }
            let ly = sim.results().last().unwrap().row.ly;
            (g, t, k, ly)
        };
        let (gc, tc, kc, _) = curve(20);
        let (gf, tf, kf, ly_end) = curve(40);
        let err = |g: &[f64], t: &[f64], k: &[f64], i: usize| {
            (k[i] - (t[i + 1] - t[i - 1]) / (g[i + 1] - g[i - 1])).abs() / k[i].abs()
        };
        let mut ratios = Vec::new();
        let mut small = 0;
        for i in 1..gc.len() - 1 {
            let (ec, ef) = (err(&gc, &tc, &kc, i), err(&gf, &tf, &kf, 2 * i));
            ratios.push(ec / ef);
            if ec < 1e-2 {
                small += 1;
            }
        }
        ratios.sort_by(f64::total_cmp);
        let median = ratios[ratios.len() / 2];
        assert!(
            median > 3.0,
            "{bc:?}: median error ratio {median}, {ratios:?}"
        );
        assert!(
            small * 4 >= 3 * ratios.len(),
            "{bc:?}: only {small} of {} points within 1 %",
            ratios.len()
        );
        if bc == BcSet::Free {
            // The free box moves, so the terms in dlx, dly of K matter.
            assert!((ly_end - 2.2).abs() > 1e-3 * 2.2, "ly = {ly_end}");
        }
    }
}

/// The chord, bowing and arc-length measures agree to first order in the strain (module docs of
/// `mikado_beam`): at the straight reference state their tangents are equal, so the linear
/// moduli are equal up to round-off — 1e-7 relative allows the last-bit differences of the
/// three kernels times the condition number of the tangent (≲ 1e8 at l_b = 1e-3; measured
/// 1.5e-9). At Γ = 0.3 with one element per segment, where segments bend, they give different
/// τ̄ (measured 0.3 % chord against bowing, 2.4 % arc length against bowing); a measure that
/// did not reach the kernel would give bit-identical curves.
#[test]
fn axial_strains_share_the_linear_modulus_and_differ_at_large_strain() {
    let mut results = Vec::new();
    for a in AxialStrain::ALL {
        let mut sim = Simulation::builder(common::tiny(1))
            .axial_strain(a)
            .max_element_fraction(None)
            .simple_shear(0.3, 15)
            .build()
            .unwrap();
        assert_eq!(sim.problem().axial_strain(), a);
        let g = sim.moduli().unwrap().shear_modulus;
        sim.run(&mut NoObserver).unwrap();
        let tau = sim.results().last().unwrap().row.tau;
        // The curve reports the stress of the measure the state was equilibrated with (it once
        // took the default measure's forces: τ̄ 0.0957 for bowing and 0.1225 for chord here,
        // against 0.0737 and 0.0739).
        let s = sim.problem().stress(sim.unknowns()).unwrap();
        let s = s
            .dimensionless(sim.filament_length(), sim.config().material.ea)
            .unwrap();
        assert_eq!(tau, s.tau, "{a:?}");
        results.push((a, g, tau));
    }
    for i in 0..3 {
        for j in i + 1..3 {
            let (a, ga, ta) = results[i];
            let (b, gb, tb) = results[j];
            assert!(rel(ga, gb) < 1e-7, "{a:?} {ga} vs {b:?} {gb}");
            assert!(rel(ta, tb) > 1e-3, "{a:?} {ta} vs {b:?} {tb}");
        }
    }
}

/// The affine limit. With hinged crosslinks the affine field with straight segments is
/// admissible and stores exactly the affine model's energy, so `G ≤ G_affine` (round-off
/// aside), and the network approaches it as bending stiffens at a high density (ρ̄ = 40):
/// measured `G/G_affine` = 0.77, 0.85, 0.91 for `l_b` = 0.01, 0.03, 0.1. Asserted: the bound,
/// the ratio growing with `l_b`, and above 0.9 at `l_b = 0.1`.
#[test]
fn dense_stiff_networks_approach_the_affine_modulus() {
    use mikado_post::affine::{affine_shear_modulus, Buckling};
    let mut last = 0.0;
    for lb in [0.01, 0.03, 0.1] {
        let sim = Simulation::builder(network([2.0, 2.0], 40.0, 1))
            .bending_length(lb)
            .crosslinks(CrosslinkKind::Hinged)
            .simple_shear(0.1, 1)
            .build()
            .unwrap();
        let g = sim.moduli().unwrap().shear_modulus;
        let chains = mikado::post::segment_chains(sim.mesh()).unwrap();
        let affine =
            affine_shear_modulus(sim.mesh(), &chains, sim.filament_length(), Buckling::Linear)
                .unwrap();
        let ratio = g / affine;
        assert!(
            ratio <= 1.0 + 1e-9,
            "l_b {lb}: G {g} above the affine bound {affine}"
        );
        assert!(ratio > last, "l_b {lb}: ratio {ratio} not above {last}");
        last = ratio;
    }
    assert!(last > 0.9, "G/G_affine = {last} at l_b = 0.1");
}

/// A hinged network just above its pruning threshold (ρ̄ = 7 in a 3 L box) is floppy in every
/// macroscopic direction: its condensed stiffness is round-off (2e-13 of the unrelaxed one), so
/// all three directions are zero modes and every modulus is exactly 0 — a typed answer, not
/// round-off. At ρ̄ = 9 the same network type is rigid.
#[test]
fn a_floppy_network_has_zero_moduli_and_counts_its_zero_modes() {
    let moduli = |density: f64| {
        Simulation::builder(network([3.0, 3.0], density, 1))
            .crosslinks(CrosslinkKind::Hinged)
            .simple_shear(0.1, 1)
            .build()
            .unwrap()
            .moduli()
            .unwrap()
    };
    let m = moduli(7.0);
    assert_eq!(m.zero_modes, 3, "{m:?}");
    assert_eq!(m.shear_modulus, 0.0);
    for v in [m.c11, m.c22, m.c12, m.c16, m.c26, m.bulk_modulus] {
        assert_eq!(v, Some(0.0));
    }
    let m = moduli(9.0);
    assert_eq!(m.zero_modes, 0, "{m:?}");
    assert!(m.shear_modulus > 1e-5, "{m:?}");
}

/// `SimulationBuilder::moduli` (what `mikado moduli` runs without `--at-end`) gives the moduli
/// of `Simulation::moduli` at the reference state bit for bit, for the RVE and the unit cell,
/// and for an RVE with a penalty liquid (which neither includes); bad options are the
/// `BuildError` that `build` gives.
#[test]
fn the_builder_gives_the_reference_moduli_without_a_stepper() {
    let builder = |model: Model| {
        Simulation::builder(network([3.0, 3.0], 13.0, 3))
            .model(model)
            .bending_length(1e-2)
            .stage(Stage::simple_shear(0.1, 2))
    };
    for model in [Model::Rve, Model::UnitCell] {
        let direct = builder(model).moduli().unwrap();
        let sim = builder(model).build().unwrap();
        assert_eq!(direct, sim.moduli().unwrap(), "{model:?}");
    }
    let liquid = || {
        builder(Model::Rve).liquid(mikado::Liquid::Penalty {
            bulk_modulus: 1.0,
            diameter: 0.0,
        })
    };
    let with_liquid = liquid().build().unwrap().moduli().unwrap();
    assert_eq!(liquid().moduli().unwrap(), with_liquid);
    assert_eq!(with_liquid, builder(Model::Rve).moduli().unwrap());
    assert!(matches!(
        builder(Model::Rve).bending_length(-1.0).moduli(),
        Err(mikado::ModuliSetupError::Build(_))
    ));
    assert!(builder(Model::Rve).bending_length(-1.0).build().is_err());
}
