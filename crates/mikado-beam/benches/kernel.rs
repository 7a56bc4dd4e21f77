//! Cost of one element evaluation (ns per call): the full kernel (energy, force, tangent), the
//! energy and force of gradient passes, the energy-only path used by line searches, and the thesis's rotated linear stiffness; the full
//! kernel and the energy also with the bowing-term measure (the default is the arc length).
//!
//! `cargo bench -p mikado-beam --bench kernel`
// `criterion_group!` generates an undocumented `pub fn benches`.
#![allow(missing_docs)]

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use mikado_beam::{
    corotational, corotational_with, energy, energy_with, force_with, linear_rotated, AxialStrain,
    BeamGeometry, Vector6,
};
use mikado_core::Section;

fn kernel(c: &mut Criterion) {
    let g = BeamGeometry::new(0.1, 0.7).unwrap();
    let s = Section::new(1.0, 1e-6).unwrap();
    // A large-rotation state: chord turned by 1 rad, slightly stretched and bent.
    let u = Vector6::new(0.01, -0.02, 1.1, -0.05, 0.04, 0.9);
    c.bench_function("corotational (energy, force, tangent)", |b| {
        b.iter(|| corotational(black_box(&g), black_box(&s), black_box(&u)))
    });
    c.bench_function("energy and force (gradient passes)", |b| {
        b.iter(|| {
            force_with(
                black_box(&g),
                black_box(&s),
                black_box(&u),
                AxialStrain::ArcLength,
            )
        })
    });
    c.bench_function("energy only", |b| {
        b.iter(|| energy(black_box(&g), black_box(&s), black_box(&u)))
    });
    let bow = AxialStrain::ChordWithBowing;
    c.bench_function("corotational, bowing measure", |b| {
        b.iter(|| corotational_with(black_box(&g), black_box(&s), black_box(&u), bow))
    });
    c.bench_function("energy only, bowing measure", |b| {
        b.iter(|| energy_with(black_box(&g), black_box(&s), black_box(&u), bow))
    });
    c.bench_function("linear_rotated (thesis stiffness)", |b| {
        b.iter(|| linear_rotated(black_box(&g), black_box(&s), black_box(&u)))
    });
}

criterion_group!(benches, kernel);
criterion_main!(benches);
