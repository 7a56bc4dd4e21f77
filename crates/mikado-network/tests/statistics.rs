//! Statistics of generated networks against the exact expectations for uniformly random
//! straight filaments on the torus.
//!
//! * Mean crossings per filament: two straight filaments of length `L ≤ min(lx, ly)/2` placed
//!   uniformly on the torus cross with probability `2 L² / (π lx ly)` (Buffon; exact because the
//!   parallelogram of crossing centre offsets does not overlap its periodic images), so the mean
//!   of `2 · crosslinks / N` is `2 (N − 1) L² / (π lx ly)`. Tolerance: 3 standard errors of the
//!   mean over the seeds.
//! * Uniformity: centres by a χ² test on an 8 × 8 grid, angles and each centre coordinate by a
//!   Kolmogorov–Smirnov test, both at significance α = 0.001 (so a correct generator fails one
//!   of these tests with probability about 0.3 %; the seeds are fixed, so the outcome is
//!   reproducible).

use mikado_network::{FilamentCount, GeneratorOptions, Network};

fn net(rho: f64, seed: u64) -> Network {
    Network::generate(&GeneratorOptions {
        box_size: [4.0, 4.0],
        count: FilamentCount::Density(rho),
        seed,
        ..Default::default()
    })
    .expect("valid options")
}

/// Mean and standard error of `2 · crosslinks / N` over `seeds`, and the expectation.
fn crossings(rho: f64, seeds: std::ops::Range<u64>) -> (f64, f64, f64) {
    let mut xs = Vec::new();
    let mut expected = 0.0;
    for seed in seeds {
        let n = net(rho, seed);
        let s = n.stats();
        xs.push(s.crossings_per_filament);
        expected = s.expected_crossings_per_filament;
        let nn = s.filaments as f64;
        assert!((expected - 2.0 * (nn - 1.0) / (std::f64::consts::PI * 16.0)).abs() < 1e-12);
    }
    let m = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / m;
    let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (m - 1.0);
    (mean, (var / m).sqrt(), expected)
}

#[test]
fn crossings_per_filament_density_13() {
    let (mean, se, expected) = crossings(13.0, 0..20);
    assert!(se > 0.0);
    assert!(
        (mean - expected).abs() < 3.0 * se,
        "mean {mean} vs expected {expected}, se {se}"
    );
}

#[test]
fn crossings_per_filament_density_38() {
    let (mean, se, expected) = crossings(38.0, 100..120);
    assert!(
        (mean - expected).abs() < 3.0 * se,
        "mean {mean} vs expected {expected}, se {se}"
    );
}

/// `sqrt(n) · D` of the one-sample KS test against the uniform law on `[0, 1)`.
fn ks_statistic(mut u: Vec<f64>) -> f64 {
    u.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = u.len() as f64;
    let mut d: f64 = 0.0;
    for (i, &x) in u.iter().enumerate() {
        d = d.max((i as f64 + 1.0) / n - x).max(x - i as f64 / n);
    }
    d * n.sqrt()
}

/// Critical value of `sqrt(n) D` at α = 0.001 (asymptotic Kolmogorov distribution).
const KS_CRIT_0001: f64 = 1.949;

/// χ² critical value at α = 0.001 by the Wilson–Hilferty approximation (z = 3.0902).
fn chi2_crit_0001(dof: f64) -> f64 {
    let z = 3.0902;
    let a = 2.0 / (9.0 * dof);
    dof * (1.0 - a + z * a.sqrt()).powi(3)
}

#[test]
fn centres_and_angles_are_uniform() {
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    let mut ts = Vec::new();
    let bins = 8usize;
    let mut counts = vec![0usize; bins * bins];
    for seed in 0..20 {
        for f in &net(13.0, seed).filaments {
            let (x, y) = (f.center[0] / 4.0, f.center[1] / 4.0);
            assert!((0.0..1.0).contains(&x) && (0.0..1.0).contains(&y));
            assert!((0.0..std::f64::consts::PI).contains(&f.theta));
            xs.push(x);
            ys.push(y);
            ts.push(f.theta / std::f64::consts::PI);
            counts[(y * bins as f64) as usize * bins + (x * bins as f64) as usize] += 1;
        }
    }
    for (name, v) in [("x", xs.clone()), ("y", ys), ("theta", ts)] {
        let k = ks_statistic(v);
        assert!(k < KS_CRIT_0001, "KS {name}: sqrt(n) D = {k}");
    }
    let n = xs.len() as f64;
    let e = n / (bins * bins) as f64;
    let chi2: f64 = counts.iter().map(|&c| (c as f64 - e).powi(2) / e).sum();
    let crit = chi2_crit_0001((bins * bins - 1) as f64);
    assert!(chi2 < crit, "chi2 {chi2} >= {crit}");
}

#[test]
fn the_uniformity_tests_can_fail() {
    // A sanity check of the test statistics themselves: a clearly non-uniform sample is caught.
    let v: Vec<f64> = (0..4000).map(|i| (i as f64 / 4000.0).powi(2)).collect();
    assert!(ks_statistic(v) > KS_CRIT_0001);
    assert!((chi2_crit_0001(63.0) - 103.4).abs() < 0.5); // tabulated: 103.44
}

/// The same checks over 200 seeds at both densities (the fast tests use 20).
///
/// `cargo test --release -p mikado-network --test statistics -- --ignored many_seeds`
#[test]
#[ignore]
fn many_seeds() {
    for (rho, base) in [(13.0, 1000), (38.0, 2000)] {
        let (mean, se, expected) = crossings(rho, base..base + 200);
        assert!(
            (mean - expected).abs() < 3.0 * se,
            "rho {rho}: mean {mean} vs expected {expected}, se {se}"
        );
    }
}
