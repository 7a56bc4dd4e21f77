//! Linear moduli from the Hessian (`mikado_rve::linear_moduli`) against the closed form of a
//! periodic rectangular frame lattice: straight filaments along e1 (spacing `ay`) and e2
//! (spacing `ax`) crosslinked at every crossing.
//!
//! Closed form, per cell `ax × ay` with one beam of length `ax` along e1 and one of length `ay`
//! along e2 (section `EA`, `EI`). By translational symmetry every node displaces affinely and
//! rotates by the same `θ`.
//! * Uniaxial `ε1` (U2, U12 held): the e1 filaments stretch by `ε1`, nothing else deforms, so
//!   `σ1 = EA ε1/ay`: `c11 = EA/ay`; likewise `c22 = EA/ax`; `c12 = c16 = c26 = 0`.
//! * Simple shear `Γ`: the e2 beams' chords rotate by `−Γ`, the e1 beams' not at all. A cubic
//!   beam with equal end rotations `φ` from its chord stores `6 EI φ²/l`, so
//!   `E = 6EI (θ + Γ)²/ay + 6EI θ²/ax`, least at `θ = −Γ ax/(ax + ay)`, where
//!   `E = 6 EI Γ²/(ax + ay)`; with `E = ½ G Γ² ax ay`, **`G = 12 EI/(ax ay (ax + ay))`**
//!   (`6 EI/a³` for a square lattice): shear is carried by bending alone.
//! * Hinged crosslinks (each filament keeps its own rotation): every beam can take `φ = 0`, so
//!   `G = 0` while `c11`, `c22` stay: one macroscopic zero mode, reported as such.
//!
//! The cubic element is exact for a beam loaded at its ends only, so the discrete moduli equal
//! the closed form up to round-off: the tolerance 1e-9 relative allows the conditioning of the
//! factorised tangent (stiffness ratio `(a/l_b)² ≈ 1e3` here) times a few ε.

use mikado_core::{CrosslinkId, FilamentId, NodeId, RotationId, Section, SegmentId};
use mikado_network::{BoundaryModel, CrosslinkKind, Mesh, MeshElement, MeshNode, NodeKind};
use mikado_rve::{linear_moduli, MacroSet, ModuliError, NetworkProblem};
use mikado_solve::FaerLlt;

/// The periodic `nx × ny` lattice with spacings `ax` (between e2 filaments) and `ay` (between
/// e1 filaments), `per` elements per segment.
fn lattice(nx: usize, ny: usize, ax: f64, ay: f64, kind: CrosslinkKind, per: usize) -> Mesh {
    let mut nodes = Vec::new();
    let cross = |i: usize, j: usize| i + nx * j;
    for j in 0..ny {
        for i in 0..nx {
            nodes.push(MeshNode {
                position: [(i as f64 + 0.5) * ax, (j as f64 + 0.5) * ay],
                kind: NodeKind::Crosslink(CrosslinkId::new(cross(i, j))),
            });
        }
    }
    let n_cross = nodes.len();
    // Rotations: rigid, one per crosslink; hinged, one per filament at each crosslink.
    let rot = |c: usize, vertical: bool| match kind {
        CrosslinkKind::Rigid => c,
        CrosslinkKind::Hinged => 2 * c + usize::from(vertical),
    };
    let mut n_rot = match kind {
        CrosslinkKind::Rigid => n_cross,
        CrosslinkKind::Hinged => 2 * n_cross,
    };
    let mut elements = Vec::new();
    let mut segment = 0;
    let mut chain = |from: usize, to: usize, shift: [i32; 2], vertical: bool, fil: usize| {
        let (l, angle) = if vertical {
            (ay, std::f64::consts::FRAC_PI_2)
        } else {
            (ax, 0.0)
        };
        let h = l / per as f64;
        let start = nodes[from].position;
        let mut prev = (from, rot(from, vertical));
        for k in 1..=per {
            let (node, r, s) = if k == per {
                (to, rot(to, vertical), shift)
            } else {
                let p = if vertical {
                    [start[0], start[1] + k as f64 * h]
                } else {
                    [start[0] + k as f64 * h, start[1]]
                };
                nodes.push(MeshNode {
                    position: p,
                    kind: NodeKind::Interior,
                });
                n_rot += 1;
                (nodes.len() - 1, n_rot - 1, [0, 0])
            };
            elements.push(MeshElement {
                nodes: [NodeId::new(prev.0), NodeId::new(node)],
                rotations: [RotationId::new(prev.1), RotationId::new(r)],
                filament: FilamentId::new(fil),
                segment: Some(SegmentId::new(segment)),
                length: h,
                angle,
                shift: s,
            });
            prev = (node, r);
        }
        segment += 1;
    };
    for j in 0..ny {
        for i in 0..nx {
            let c = cross(i, j);
            let right = cross((i + 1) % nx, j);
            let up = cross(i, (j + 1) % ny);
            chain(c, right, [i32::from(i + 1 == nx), 0], false, j);
            chain(c, up, [0, i32::from(j + 1 == ny)], true, ny + i);
        }
    }
    Mesh {
        box_size: [nx as f64 * ax, ny as f64 * ay],
        model: BoundaryModel::Periodic,
        crosslinks: kind,
        nodes,
        elements,
        n_rotations: n_rot,
    }
}

fn close(got: f64, want: f64, scale: f64) -> bool {
    (got - want).abs() <= 1e-9 * scale
}

#[test]
fn rectangular_frame_lattice_has_its_closed_form_moduli() {
    let (ax, ay) = (0.3, 0.2);
    let (ea, lb) = (2.0, 0.01);
    let ei = ea * lb * lb;
    let section = Section::new(ea, ei).unwrap();
    let g = 12.0 * ei / (ax * ay * (ax + ay));
    for per in [1, 3] {
        let mesh = lattice(3, 4, ax, ay, CrosslinkKind::Rigid, per);
        let p = NetworkProblem::new(&mesh, section, MacroSet::ALL).unwrap();
        let m = linear_moduli(&p, &p.zero_state(), Box::new(FaerLlt::new())).unwrap();
        let c11 = ea / ay;
        let c22 = ea / ax;
        assert!(
            close(m.shear_modulus, g, g),
            "{per}: G {} vs {g}",
            m.shear_modulus
        );
        assert!(close(m.c11.unwrap(), c11, c11), "{m:?}");
        assert!(close(m.c22.unwrap(), c22, c22), "{m:?}");
        for v in [m.c12, m.c16, m.c26] {
            assert!(close(v.unwrap(), 0.0, c22), "{m:?}");
        }
        let k = 0.25 * (c11 + c22);
        assert!(close(m.bulk_modulus.unwrap(), k, k));
        assert_eq!(m.unknowns, p.dof_map().n_unknowns());
        assert_eq!(m.zero_modes, 0);
        // Dimensionless: units of EA/L.
        let d = m.dimensionless(0.5, ea).unwrap();
        assert!(close(d.c11.unwrap(), c11 * 0.5 / ea, c11));
    }
}

#[test]
fn hinged_lattice_has_zero_shear_modulus_and_its_stretching_moduli() {
    let (ax, ay) = (0.25, 0.25);
    let section = Section::new(1.0, 1e-4).unwrap();
    let mesh = lattice(4, 4, ax, ay, CrosslinkKind::Hinged, 1);
    let p = NetworkProblem::new(&mesh, section, MacroSet::ALL).unwrap();
    let m = linear_moduli(&p, &p.zero_state(), Box::new(FaerLlt::new())).unwrap();
    let c11 = 1.0 / ay;
    assert!(close(m.c11.unwrap(), c11, c11), "{m:?}");
    // Shear is the one macroscopic zero mode: it is removed, leaving the round-off of
    // rebuilding the other two from their eigenvectors (1e-16 of c11; the rigid lattice has
    // 6 EI/a³ = 0.0384), and the stretching moduli are kept.
    assert_eq!(m.zero_modes, 1, "{m:?}");
    assert!(m.shear_modulus.abs() <= 1e-15 * c11, "{m:?}");
    assert!(close(m.c22.unwrap(), c11, c11), "{m:?}");
    assert!(m.c16.unwrap().abs() < 1e-9 * c11 && m.c26.unwrap().abs() < 1e-9 * c11);
}

#[test]
fn the_moduli_name_what_they_need() {
    let section = Section::new(1.0, 1e-4).unwrap();
    let mesh = lattice(2, 2, 0.5, 0.5, CrosslinkKind::Rigid, 1);
    let no_shear = MacroSet {
        u1: true,
        u2: true,
        u12: false,
    };
    let p = NetworkProblem::new(&mesh, section, no_shear).unwrap();
    assert_eq!(
        linear_moduli(&p, &p.zero_state(), Box::new(FaerLlt::new())),
        Err(ModuliError::NoShearDof)
    );
    // Only U12: the stretching entries are not defined.
    let p = NetworkProblem::new(&mesh, section, MacroSet::SHEAR).unwrap();
    let m = linear_moduli(&p, &p.zero_state(), Box::new(FaerLlt::new())).unwrap();
    assert!(m.c11.is_none() && m.c12.is_none() && m.bulk_modulus.is_none());
    assert!(m.shear_modulus > 0.0);
    // A state of the wrong length is an error, not a panic.
    assert!(matches!(
        linear_moduli(&p, &[0.0; 3], Box::new(FaerLlt::new())),
        Err(ModuliError::State(_))
    ));
}

/// A filament tied to the lattice at one crosslink only is pruned in a generated network; built
/// by hand it is a hinge around that crosslink (hinged crosslinks): a zero-energy mode among the
/// free unknowns, reported with the unknown instead of a number.
#[test]
fn a_floppy_part_is_a_typed_error() {
    let section = Section::new(1.0, 1e-4).unwrap();
    let mut mesh = lattice(2, 2, 0.5, 0.5, CrosslinkKind::Hinged, 1);
    // A free-spinning stub: a new node joined to crosslink 0 by one element with its own
    // rotation at the crosslink (hinged) and at its free end.
    let p0 = mesh.nodes[0].position;
    mesh.nodes.push(MeshNode {
        position: [p0[0] + 0.1, p0[1] + 0.1],
        kind: NodeKind::Interior,
    });
    let r = mesh.n_rotations;
    mesh.n_rotations += 2;
    mesh.elements.push(MeshElement {
        nodes: [NodeId::new(0), NodeId::new(mesh.nodes.len() - 1)],
        rotations: [RotationId::new(r), RotationId::new(r + 1)],
        filament: FilamentId::new(99),
        segment: None,
        length: 0.1 * std::f64::consts::SQRT_2,
        angle: std::f64::consts::FRAC_PI_4,
        shift: [0, 0],
    });
    let p = NetworkProblem::new(&mesh, section, MacroSet::ALL).unwrap();
    match linear_moduli(&p, &p.zero_state(), Box::new(FaerLlt::new())) {
        Err(e @ ModuliError::Mechanism { .. }) => {
            assert!(e.to_string().contains("zero-energy mode"), "{e}")
        }
        other => panic!("expected a mechanism, got {other:?}"),
    }
}
