//! The fast generation pipeline (issue 11 item 6) must produce exactly the networks of the
//! algorithm it replaced: same filaments, raw crossings, crosslinks, segments, pruning record
//! and mesh, bit for bit and in the same order.
//!
//! Each case below generates, crosslinks, prunes and meshes one network and hashes everything
//! (FNV-1a 64 over the compact JSON of the network, pruning record included, and of the mesh,
//! plus the bits of every raw crossing from [`crossing::find_crossings`]). The expected hashes
//! were printed by this very test run against main at commit 8474e0b, before the pipeline was
//! rewritten; JSON floats are shortest round-trip representations, so two hashes agree only if
//! every f64 agrees bit for bit. To print the hashes of the current code (after a deliberate,
//! documented change of the networks only): `MIKADO_PRINT_HASHES=1 cargo test -p
//! mikado-network --test bit_identical -- --nocapture`.

use mikado_network::{
    crossing, BoundaryModel, CoincidencePolicy, CrosslinkKind, DegeneracyPolicy, FilamentCount,
    GeneratorOptions, MeshOptions, Network, ParallelPolicy, PruneStep,
};

struct Fnv(u64);
impl Fnv {
    fn new() -> Self {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 ^= u64::from(x);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn u64(&mut self, x: u64) {
        self.bytes(&x.to_le_bytes());
    }
}

struct Case {
    name: &'static str,
    gen: GeneratorOptions,
    model: BoundaryModel,
    /// Prune before meshing.
    prune: bool,
    mesh: MeshOptions,
}

fn straight(side: [f64; 2], count: FilamentCount, seed: u64) -> GeneratorOptions {
    GeneratorOptions {
        box_size: side,
        count,
        seed,
        ..Default::default()
    }
}

fn cases() -> Vec<Case> {
    let side = (10_000.0f64 / 38.0).sqrt();
    let periodic = MeshOptions::default();
    let unit = MeshOptions {
        model: BoundaryModel::UnitCell,
        ..Default::default()
    };
    vec![
        Case {
            name: "rho38 N1e4 seed1 periodic",
            gen: straight([side, side], FilamentCount::Number(10_000), 1),
            model: BoundaryModel::Periodic,
            prune: true,
            mesh: periodic,
        },
        Case {
            name: "rho13 5x4 seed2 periodic, L/10 hinged",
            gen: straight([5.0, 4.0], FilamentCount::Density(13.0), 2),
            model: BoundaryModel::Periodic,
            prune: true,
            mesh: MeshOptions {
                max_element_length: Some(0.1),
                crosslinks: CrosslinkKind::Hinged,
                ..Default::default()
            },
        },
        Case {
            name: "rho13 6x6 seed3 unit cell",
            gen: straight([6.0, 6.0], FilamentCount::Density(13.0), 3),
            model: BoundaryModel::UnitCell,
            prune: true,
            mesh: MeshOptions {
                max_element_length: Some(0.1),
                min_element_length: Some(0.02),
                ..unit
            },
        },
        Case {
            // Near the rigidity threshold: pruning removes hanging blocks and whole clusters.
            name: "rho6 8x8 seed4 periodic, sparse",
            gen: straight([8.0, 8.0], FilamentCount::Density(6.0), 4),
            model: BoundaryModel::Periodic,
            prune: true,
            mesh: periodic,
        },
        Case {
            name: "rho6 8x8 seed5 unit cell, sparse",
            gen: straight([8.0, 8.0], FilamentCount::Density(6.0), 5),
            model: BoundaryModel::UnitCell,
            prune: true,
            mesh: unit,
        },
        Case {
            name: "undulated lp=1 rho13 5x5 seed6 periodic",
            gen: GeneratorOptions {
                persistence_length: Some(1.0),
                chain_pieces: 10,
                ..straight([5.0, 5.0], FilamentCount::Density(13.0), 6)
            },
            model: BoundaryModel::Periodic,
            prune: true,
            mesh: MeshOptions {
                elements_per_segment: 3,
                ..Default::default()
            },
        },
        Case {
            name: "undulated lp=0.2 rho20 4x4 seed7 unit cell",
            gen: GeneratorOptions {
                persistence_length: Some(0.2),
                chain_pieces: 7,
                ..straight([4.0, 4.0], FilamentCount::Density(20.0), 7)
            },
            model: BoundaryModel::UnitCell,
            prune: true,
            mesh: MeshOptions {
                crosslinks: CrosslinkKind::Hinged,
                ..unit
            },
        },
        Case {
            name: "reject policy, coarse tolerance, rho38 4x4 seed8, unpruned",
            gen: GeneratorOptions {
                degeneracy: DegeneracyPolicy {
                    coincidence_tolerance: 2e-2,
                    coincident: CoincidencePolicy::Reject,
                    ..Default::default()
                },
                ..straight([4.0, 4.0], FilamentCount::Density(38.0), 8)
            },
            model: BoundaryModel::Periodic,
            prune: false,
            mesh: MeshOptions {
                max_element_length: Some(0.05),
                ..Default::default()
            },
        },
        Case {
            name: "merge policy, coarse tolerance, rho38 4x4 seed9 periodic",
            gen: GeneratorOptions {
                degeneracy: DegeneracyPolicy {
                    coincidence_tolerance: 2e-2,
                    parallel_tolerance: 1e-3,
                    parallel: ParallelPolicy::Ignore,
                    ..Default::default()
                },
                ..straight([4.0, 4.0], FilamentCount::Density(38.0), 9)
            },
            model: BoundaryModel::Periodic,
            prune: true,
            mesh: periodic,
        },
        Case {
            name: "long filaments L=1 in 1.5x1.2, seed10, unit cell unpruned",
            gen: GeneratorOptions {
                allow_long_filaments: true,
                ..straight([1.5, 1.2], FilamentCount::Number(40), 10)
            },
            model: BoundaryModel::UnitCell,
            prune: false,
            mesh: unit,
        },
        Case {
            name: "long filaments L=1 in 1.3x1.1, seed11 periodic",
            gen: GeneratorOptions {
                allow_long_filaments: true,
                ..straight([1.3, 1.1], FilamentCount::Number(30), 11)
            },
            model: BoundaryModel::Periodic,
            prune: true,
            mesh: periodic,
        },
    ]
}

/// What a case exercises, so that the test can check that the cases cover every path.
#[derive(Default, Debug)]
struct Coverage {
    hanging: usize,
    clusters: usize,
    merged: usize,
    rejected: usize,
}

fn hash(case: &Case, cov: &mut Coverage) -> u64 {
    let mut net = Network::generate(&case.gen).expect("valid options");
    let mut h = Fnv::new();
    let raw = crossing::find_crossings(net.box_size, &net.filaments, &net.degeneracy)
        .expect("no parallel error");
    for x in &raw {
        h.u64(u64::from(x.filaments[0].0));
        h.u64(u64::from(x.filaments[1].0));
        for v in x.arcs.iter().chain(&x.position) {
            h.u64(v.to_bits());
        }
    }
    cov.merged += net
        .crosslinks
        .iter()
        .filter(|c| c.members.len() > 2)
        .count();
    if case.gen.degeneracy.coincident == CoincidencePolicy::Reject {
        cov.rejected += raw.len() - net.crosslinks.len();
    }
    if case.prune {
        let r = net.prune(case.model).expect("checked network");
        for s in &r.steps {
            match s.step {
                PruneStep::Hanging => cov.hanging += s.pieces,
                PruneStep::Clusters => cov.clusters += s.pieces,
                PruneStep::DanglingEnds => {}
            }
        }
        // Pruning again is idempotent and appends a report: part of the record too.
        net.prune(case.model).expect("checked network");
    }
    h.bytes(net.to_json().as_bytes());
    let mesh = net.mesh(&case.mesh).expect("meshable");
    h.bytes(serde_json::to_string(&mesh).expect("json").as_bytes());
    h.0
}

/// Hashes of main's algorithm (commit 8474e0b), in the order of [`cases`].
const EXPECTED: [u64; 11] = [
    0x04d1b06b400d9f1e, // rho38 N1e4 seed1 periodic
    0xcb85aa3fd70f6e69, // rho13 5x4 seed2 periodic, L/10 hinged
    0xa1244768fa82447a, // rho13 6x6 seed3 unit cell
    0x66cf44c7b23f8d6f, // rho6 8x8 seed4 periodic, sparse
    0x99cbc75b35644ed5, // rho6 8x8 seed5 unit cell, sparse
    0x527528409a95c054, // undulated lp=1 rho13 5x5 seed6 periodic
    0xb3b6aec31423bf3c, // undulated lp=0.2 rho20 4x4 seed7 unit cell
    0x77239e9d9e5525b4, // reject policy, coarse tolerance, rho38 4x4 seed8, unpruned
    0x0dd98e2b7b1c298d, // merge policy, coarse tolerance, rho38 4x4 seed9 periodic
    0xffdb73cf042ff31e, // long filaments L=1 in 1.5x1.2, seed10, unit cell unpruned
    0xf310e06539e40677, // long filaments L=1 in 1.3x1.1, seed11 periodic
];

#[test]
fn same_networks_as_the_reference_algorithm() {
    let cases = cases();
    assert_eq!(cases.len(), EXPECTED.len());
    let mut cov = Coverage::default();
    let got: Vec<u64> = cases.iter().map(|c| hash(c, &mut cov)).collect();
    // The cases reach every branch of the pipeline that could change the result.
    assert!(
        cov.hanging > 0 && cov.clusters > 0 && cov.merged > 0 && cov.rejected > 0,
        "{cov:?}"
    );
    if std::env::var_os("MIKADO_PRINT_HASHES").is_some() {
        for (c, h) in cases.iter().zip(&got) {
            println!("    0x{h:016x}, // {}", c.name);
        }
    }
    for ((c, &g), &e) in cases.iter().zip(&got).zip(&EXPECTED) {
        assert_eq!(g, e, "{}: hash 0x{g:016x}, expected 0x{e:016x}", c.name);
    }
}

/// The network of the phases example (10⁵ filaments at ρ̄ = 38, seed 1, periodic, default mesh)
/// and a second seed with a subdivided hinged mesh: the size where cache-friendly rewrites of
/// the pipeline matter, hashed as in [`same_networks_as_the_reference_algorithm`]. The expected
/// hashes were printed by this test run against main at commit 3fb7f09, before the generation
/// speed-up of issue 11 item 6 (second round).
///
/// `cargo test --release -p mikado-network --test bit_identical -- --ignored`
#[test]
#[ignore = "slow in debug builds: run with --release -- --ignored"]
fn same_large_networks_as_before() {
    let side = (100_000.0f64 / 38.0).sqrt();
    let cases = [
        Case {
            name: "rho38 N1e5 seed1 periodic",
            gen: straight([side, side], FilamentCount::Number(100_000), 1),
            model: BoundaryModel::Periodic,
            prune: true,
            mesh: MeshOptions::default(),
        },
        Case {
            name: "rho38 N1e5 seed2 unit cell, L/10 hinged",
            gen: straight([side, side], FilamentCount::Number(100_000), 2),
            model: BoundaryModel::UnitCell,
            prune: true,
            mesh: MeshOptions {
                model: BoundaryModel::UnitCell,
                max_element_length: Some(0.1),
                crosslinks: CrosslinkKind::Hinged,
                ..Default::default()
            },
        },
    ];
    const EXPECTED_LARGE: [u64; 2] = [
        0xc713ba145629ee2b, // rho38 N1e5 seed1 periodic
        0xec24a692da0898bc, // rho38 N1e5 seed2 unit cell, L/10 hinged
    ];
    let mut cov = Coverage::default();
    let got: Vec<u64> = cases.iter().map(|c| hash(c, &mut cov)).collect();
    if std::env::var_os("MIKADO_PRINT_HASHES").is_some() {
        for (c, h) in cases.iter().zip(&got) {
            println!("    0x{h:016x}, // {}", c.name);
        }
    }
    for ((c, &g), &e) in cases.iter().zip(&got).zip(&EXPECTED_LARGE) {
        assert_eq!(g, e, "{}: hash 0x{g:016x}, expected 0x{e:016x}", c.name);
    }
    // Dense networks: hanging blocks and merged crossings, but no unloaded clusters.
    assert!(cov.hanging > 0 && cov.merged > 0, "{cov:?}");
}
