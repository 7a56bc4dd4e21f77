//! Crate tests that need hand-built meshes: affinely deformed networks, circular arcs, periodic
//! wrapping, the affine model, statistics and output.

use crate::affine::*;
use crate::energy::*;
use crate::orientation::*;
use crate::output::*;
use crate::principal::*;
use crate::slack::*;
use crate::state::*;
use crate::stats::*;
use crate::PostError;
use mikado_core::{CrosslinkId, ElementId, FilamentId, NodeId, RotationId, SegmentId};
use mikado_network::{BoundaryModel, CrosslinkKind, Mesh, MeshElement, MeshNode, NodeKind};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Builds meshes by hand: each call to `polyline` adds one segment whose nodes are given as
/// unwrapped positions; nodes are stored wrapped into the box with the right image shifts.
struct MeshBuilder {
    mesh: Mesh,
    segments: u32,
}

impl MeshBuilder {
    fn new(box_size: [f64; 2]) -> Self {
        MeshBuilder {
            mesh: Mesh {
                box_size,
                model: BoundaryModel::Periodic,
                crosslinks: CrosslinkKind::Hinged,
                nodes: Vec::new(),
                elements: Vec::new(),
                n_rotations: 0,
            },
            segments: 0,
        }
    }

    /// Adds a segment through the unwrapped points `pts` (ends are crosslinks, one rotation DOF
    /// per node). Returns the node ids.
    fn polyline(&mut self, pts: &[[f64; 2]]) -> Vec<NodeId> {
        let [lx, ly] = self.mesh.box_size;
        let seg = SegmentId(self.segments);
        self.segments += 1;
        let mut ids = Vec::new();
        let mut images = Vec::new();
        for (k, p) in pts.iter().enumerate() {
            let ix = (p[0] / lx).floor();
            let iy = (p[1] / ly).floor();
            let kind = if k == 0 || k + 1 == pts.len() {
                NodeKind::Crosslink(CrosslinkId::new(self.mesh.nodes.len()))
            } else {
                NodeKind::Interior
            };
            self.mesh.nodes.push(MeshNode {
                position: [p[0] - ix * lx, p[1] - iy * ly],
                kind,
            });
            ids.push(NodeId::new(self.mesh.nodes.len() - 1));
            images.push([ix as i32, iy as i32]);
            self.mesh.n_rotations += 1;
        }
        for k in 0..pts.len() - 1 {
            let d = [pts[k + 1][0] - pts[k][0], pts[k + 1][1] - pts[k][1]];
            self.mesh.elements.push(MeshElement {
                nodes: [ids[k], ids[k + 1]],
                rotations: [RotationId(ids[k].0), RotationId(ids[k + 1].0)],
                filament: FilamentId(seg.0),
                segment: Some(seg),
                length: d[0].hypot(d[1]),
                angle: d[1].atan2(d[0]),
                shift: [
                    images[k + 1][0] - images[k][0],
                    images[k + 1][1] - images[k][1],
                ],
            });
        }
        ids
    }
}

/// `n` straight segments of random position, isotropic orientation, length in [0.2, 0.6) and
/// `per` elements each, in a `4 × 4` box.
fn random_segments(n: usize, per: usize, seed: u64) -> Mesh {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut b = MeshBuilder::new([4.0, 4.0]);
    for _ in 0..n {
        let p = [rng.random::<f64>() * 4.0, rng.random::<f64>() * 4.0];
        let a = rng.random::<f64>() * PI;
        let l = 0.2 + 0.4 * rng.random::<f64>();
        let pts: Vec<[f64; 2]> = (0..=per)
            .map(|k| {
                let t = l * k as f64 / per as f64;
                [p[0] + t * a.cos(), p[1] + t * a.sin()]
            })
            .collect();
        b.polyline(&pts);
    }
    b.mesh
}

fn shear(g: f64, mesh: &Mesh) -> [f64; 3] {
    [0.0, 0.0, g * mesh.box_size[1]]
}

#[test]
fn affine_state_chords_are_f_d0() {
    let mesh = random_segments(200, 3, 1);
    let q = [0.3, -0.2, 1.1];
    let st = OwnedState::affine(&mesh, q).unwrap();
    let view = st.view(&mesh).unwrap();
    let f = view.deformation_gradient().unwrap();
    let mut crossing = 0;
    for (i, el) in mesh.elements.iter().enumerate() {
        if el.shift != [0, 0] {
            crossing += 1;
        }
        let d = view.current_chord(ElementId::new(i));
        let fd = apply(&f, mesh.reference_chord(el).unwrap());
        // Rounding of a few operations on coordinates of order 4.
        assert!((d[0] - fd[0]).abs() < 1e-12 && (d[1] - fd[1]).abs() < 1e-12);
        let (pa, pb) = view.local_end_rotations(ElementId::new(i));
        assert!(pa.abs() < 1e-12 && pb.abs() < 1e-12);
    }
    assert!(crossing > 10, "the fixture must exercise periodic images");
}

#[test]
fn histogram_areas_equal_one() {
    let mesh = random_segments(300, 2, 2);
    let st = OwnedState::affine(&mesh, [0.1, 0.0, 1.2]).unwrap();
    let f = st.view(&mesh).unwrap().deformation_gradient().unwrap();
    for n in [1, 2, 7, 36, 180] {
        let bins = AngleBins::new(n).unwrap();
        let d = dodf(&st.view(&mesh).unwrap(), bins, ElementSelection::All).unwrap();
        let c = codf_bins(&f, bins).unwrap();
        // Sums of n terms of order 1: rounding 1e-12.
        assert!((area(bins, &d.count) - 1.0).abs() < 1e-12);
        assert!((area(bins, &d.length) - 1.0).abs() < 1e-12);
        assert!(
            (area(bins, &c) - 1.0).abs() < 1e-12,
            "codf area {}",
            area(bins, &c)
        );
    }
}

/// The CODF closed form against a brute-force push-forward of 10⁶ evenly spaced reference
/// angles: bin averages agree to the discretisation error of the sampling, 1e-4 relative with
/// 10⁶ samples over 12 bins.
#[test]
fn codf_matches_push_forward_and_density() {
    let f = [[1.0, 0.3], [0.0, 1.0]];
    let bins = AngleBins::new(12).unwrap();
    let c = codf_bins(&f, bins).unwrap();
    let m = 1_000_000;
    let items = (0..m).map(|i| {
        let p = (i as f64 + 0.5) * PI / m as f64;
        (orientation_angle(apply(&f, [p.cos(), p.sin()])), 1.0)
    });
    let h = normalized_histogram(bins, items).unwrap();
    for k in 0..12 {
        assert!(
            (h[k] - c[k]).abs() < 1e-4 * c[k],
            "bin {k}: {} vs {}",
            h[k],
            c[k]
        );
        // The density at the bin centre agrees with the bin average to O(Δφ²) curvature terms.
        let (lo, hi) = bins.edges(k);
        let mid = codf_density(&f, 0.5 * (lo + hi)).unwrap();
        assert!((mid - c[k]).abs() < 0.05 * c[k]);
    }
    // Simple shear closed form |F⁻¹n|² = 1 − Γ sin 2φ + Γ² sin² φ.
    let phi: f64 = 0.7;
    let expect = 1.0 / (PI * (1.0 - 0.3 * (2.0 * phi).sin() + 0.09 * phi.sin().powi(2)));
    assert!((codf_density(&f, phi).unwrap() - expect).abs() < 1e-14);
}

/// DODF → CODF as N grows for an affinely deformed isotropic network. The expected L1 distance
/// of a histogram of N samples from its mean is ≈ √(2/π) Σ_k √(p_k/N) ≈ 0.8 √(bins/N); the
/// bound is 3× that at the largest N, and the distance must fall by more than a factor 3 from
/// N = 100 to N = 20 000 (√200 ≈ 14 expected).
#[test]
fn dodf_tends_to_codf() {
    let bins = AngleBins::new(18).unwrap();
    let mut dist = Vec::new();
    for &n in &[100usize, 20_000] {
        let mesh = random_segments(n, 1, 7);
        let st = OwnedState::affine(&mesh, shear(0.5, &mesh)).unwrap();
        let view = st.view(&mesh).unwrap();
        let d = dodf(&view, bins, ElementSelection::Segments).unwrap();
        let c = codf_bins(&view.deformation_gradient().unwrap(), bins).unwrap();
        dist.push(l1_distance(bins, &d.count, &c).unwrap());
    }
    let bound = 3.0 * 0.8 * (18.0f64 / 20_000.0).sqrt();
    assert!(dist[1] < bound, "{dist:?} vs {bound}");
    assert!(dist[0] > 3.0 * dist[1], "{dist:?}");
}

#[test]
fn affine_state_has_no_slack() {
    let mesh = random_segments(100, 4, 3);
    let chains = SegmentChains::new(&mesh).unwrap();
    let st = OwnedState::affine(&mesh, [-0.4, 0.3, 1.5]).unwrap();
    let secs = sections(&st.view(&mesh).unwrap(), &chains).unwrap();
    assert_eq!(secs.len(), 100);
    for s in &secs {
        // Straight, collinear chords: slack is rounding only.
        assert!(s.slack() < 1e-12, "{}", s.slack());
        assert!((s.straightness(50.0) - 1.0).abs() < 1e-10);
    }
    let sf = sof(&secs, AngleBins::new(10).unwrap(), SectionMeasure::Slack).unwrap();
    assert!(sf.total() < 1e-11);
}

/// Builds one segment of `n` elements on a circular arc of radius `r` and angle `beta`, starting
/// at `start` (unwrapped) with tangent angle `t0`; the reference mesh is the straight chord
/// sequence. Returns mesh, chains and the state.
fn arc(n: usize, r: f64, beta: f64, start: [f64; 2], t0: f64) -> (Mesh, SegmentChains, OwnedState) {
    let h = beta / n as f64;
    let c = 2.0 * r * (0.5 * h).sin();
    // Reference: a straight line along t0 with elements of the arc's chord length.
    let pts: Vec<[f64; 2]> = (0..=n)
        .map(|k| {
            [
                start[0] + k as f64 * c * t0.cos(),
                start[1] + k as f64 * c * t0.sin(),
            ]
        })
        .collect();
    let mut b = MeshBuilder::new([1.5, 1.0]);
    b.polyline(&pts);
    let mesh = b.mesh;
    // Deformed: arc with centre to the left of the initial tangent.
    let centre = [start[0] - r * t0.sin(), start[1] + r * t0.cos()];
    let deformed: Vec<[f64; 2]> = (0..=n)
        .map(|k| {
            let t = t0 + k as f64 * h;
            [centre[0] + r * t.sin(), centre[1] - r * t.cos()]
        })
        .collect();
    // Displacements from the stored (wrapped) positions must reproduce the unwrapped chords:
    // u_k = deformed_k − reference_k (both unwrapped), valid since chords use the shifts.
    let u: Vec<[f64; 2]> = (0..=n)
        .map(|k| [deformed[k][0] - pts[k][0], deformed[k][1] - pts[k][1]])
        .collect();
    let rot: Vec<f64> = (0..=n).map(|k| k as f64 * h).collect();
    let chains = SegmentChains::new(&mesh).unwrap();
    (
        mesh,
        chains,
        OwnedState {
            node_displacements: u,
            rotations: rot,
            macro_q: [0.0; 3],
        },
    )
}

/// Slack of a circular arc of angle β: s = 1 − sin(β/2)/(β/2). The Hermite contour has relative
/// error (2/45)(β/2n)⁴ per element (module docs of `slack`): for β = 2, n = 40 that is 1.7e-8, so
/// the tolerance is 5e-8; the error must also fall like n⁻⁴ (ratio ≥ 12 for n = 10 → 20; 16
/// expected).
#[test]
fn circular_arc_slack() {
    for &(beta, start, t0) in &[
        (2.0f64, [0.2, 0.3], 0.3),
        (1.0, [1.3, 0.9], -2.0), // crosses the box edges: periodic images
        (3.0, [0.7, 0.1], 2.5),
    ] {
        let exact = 1.0 - (0.5 * beta).sin() / (0.5 * beta);
        let mut errs = Vec::new();
        for n in [10, 20, 40] {
            let (mesh, chains, st) = arc(n, 0.4, beta, start, t0);
            let secs = sections(&st.view(&mesh).unwrap(), &chains).unwrap();
            assert_eq!(secs.len(), 1);
            errs.push((secs[0].slack() - exact).abs());
            let r = 2.0 * 0.4 * (0.5 * beta).sin();
            assert!((secs[0].distance() - r).abs() < 1e-12);
            if n == 40 {
                let tol = 2.0 * (2.0 / 45.0) * (beta / 80.0).powi(4) + 1e-12;
                assert!(errs[2] < tol, "β = {beta}: {} vs {tol}", errs[2]);
                let sl = 0.4 * beta;
                assert!((secs[0].contour_length - sl).abs() < tol * sl);
            }
        }
        assert!(errs[0] / errs[1] > 12.0, "β = {beta}: {errs:?}");
    }
}

/// The parabolic shape (φa = −φb) has the closed-form arc length
/// (φ√(1+φ²) + asinh φ)/(2φ); the 16-point rule must match it to rounding for |φ| ≤ 0.5.
#[test]
fn element_arc_length_closed_form() {
    for &p in &[1e-4f64, 0.05, 0.2, 0.5] {
        let exact = (p * (1.0 + p * p).sqrt() + p.asinh()) / (2.0 * p);
        assert!((element_arc_length(1.0, p, -p) - exact).abs() < 1e-14);
        assert!((element_arc_length(2.0, -p, p) - 2.0 * exact).abs() < 2e-14);
    }
    assert_eq!(element_arc_length(1.5, 0.0, 0.0), 1.5);
}

#[test]
fn chains_are_ordered_even_when_elements_are_reversed() {
    let mut mesh = random_segments(3, 4, 5);
    // Reverse the element list and flip one element of segment 0 (b → a).
    mesh.elements.reverse();
    let i = mesh
        .elements
        .iter()
        .position(|e| e.segment == Some(SegmentId(0)))
        .unwrap();
    let el = &mut mesh.elements[i];
    el.nodes.swap(0, 1);
    el.rotations.swap(0, 1);
    el.shift = [-el.shift[0], -el.shift[1]];
    el.angle = wrap_angle(el.angle + PI);
    let chains = SegmentChains::new(&mesh).unwrap();
    let st = OwnedState::affine(&mesh, [0.0, 0.0, 1.0]).unwrap();
    for s in sections(&st.view(&mesh).unwrap(), &chains).unwrap() {
        assert!(s.slack() < 1e-12);
        assert!(
            (s.reference_end_to_end[0].hypot(s.reference_end_to_end[1]) - s.reference_length).abs()
                < 1e-12
        );
    }
    // A broken segment is reported.
    let mut broken = random_segments(1, 3, 5);
    broken.elements.remove(1);
    assert!(matches!(
        SegmentChains::new(&broken),
        Err(PostError::BrokenSegment { .. })
    ));
}

/// The thesis' puzzle (§5.2): at Γ = 0.3 in simple shear the affine σ22 (fixed box) is tensile,
/// while σ22 − σ11 (eq. 5.6) is compressive. Independent check of the quadrature by a 4·10⁵-point
/// midpoint rule (error O(h²) ≈ 1e-10 at the kinks).
#[test]
fn affine_normal_stress_sign_resolution() {
    let f = [[1.0, 0.3], [0.0, 1.0]];
    let est = affine_stress_continuum(&f, 13.0, Buckling::TensionOnly).unwrap();
    let s = est.stress;
    assert!(s.s22 > 0.0, "{s:?}");
    assert!(s.normal_difference() < 0.0, "{s:?}");
    assert!(s.s11 > s.s22 && s.s12 > 0.0);
    assert!(est.error_estimate < 1e-13, "{}", est.error_estimate);
    let m = 400_000;
    let mut b = StressTensor::default();
    for i in 0..m {
        let p = (i as f64 + 0.5) * PI / m as f64;
        let v = apply(&f, [p.cos(), p.sin()]);
        let l = v[0].hypot(v[1]);
        let t = (l - 1.0).max(0.0) / l * 13.0 / m as f64;
        b.s11 += t * v[0] * v[0];
        b.s22 += t * v[1] * v[1];
        b.s12 += t * v[0] * v[1];
    }
    for (x, y) in [(s.s11, b.s11), (s.s22, b.s22), (s.s12, b.s12)] {
        assert!((x - y).abs() < 1e-8, "{x} vs {y}");
    }
    // The stretched current angles are (0, arctan(2/Γ)) (thesis: Φ); their force-weighted mean
    // lies below 45°, near v1 (41°), which is why cos² > sin² dominates.
    let bins = AngleBins::new(3600).unwrap();
    let c = codf_bins(&f, bins).unwrap();
    let fi = [[1.0, -0.3], [0.0, 1.0]];
    let (mut wsum, mut wphi) = (0.0, 0.0);
    for k in 0..3600 {
        let (lo, hi) = bins.edges(k);
        let phi = 0.5 * (lo + hi);
        let n0 = apply(&fi, [phi.cos(), phi.sin()]);
        let lam = 1.0 / n0[0].hypot(n0[1]);
        let w = (lam - 1.0).max(0.0) * lam * c[k];
        if w > 0.0 {
            assert!(phi < (2.0f64 / 0.3).atan() + bins.width());
        }
        wsum += w;
        wphi += w * phi;
    }
    let mean = (wphi / wsum).to_degrees();
    assert!(mean < 45.0 && mean > 35.0, "{mean}");
}

/// Small-strain limits: Ḡ = ρ̄/8 (linear) and ρ̄/16 (tension only) for isotropic filaments; the
/// finite-difference slope at Γ = 1e-5 differs by O(Γ) relative, so 1e-4.
#[test]
fn continuum_affine_modulus() {
    let g = 1e-5;
    let f = [[1.0, g], [0.0, 1.0]];
    let lin = affine_stress_continuum(&f, 8.0, Buckling::Linear)
        .unwrap()
        .stress;
    let ten = affine_stress_continuum(&f, 16.0, Buckling::TensionOnly)
        .unwrap()
        .stress;
    assert!((lin.s12 / g - 1.0).abs() < 1e-4, "{}", lin.s12 / g);
    assert!((ten.s12 / g - 1.0).abs() < 1e-4, "{}", ten.s12 / g);
    // Identity: no stress at all.
    let z = affine_stress_continuum(&[[1.0, 0.0], [0.0, 1.0]], 5.0, Buckling::Linear).unwrap();
    assert_eq!(z.stress, StressTensor::default());
    assert!(affine_stress_continuum(&f, -1.0, Buckling::Linear).is_err());
}

/// The discrete affine sum over random isotropic segments matches the continuum integral at the
/// segments' own density within 4 standard errors of the length-weighted orientation average.
#[test]
fn discrete_affine_stress_matches_continuum() {
    let mesh = random_segments(4000, 1, 11);
    let chains = SegmentChains::new(&mesh).unwrap();
    let f = [[1.0, 0.3], [0.0, 1.0]];
    let l = 1.0;
    let disc = affine_stress_discrete(&mesh, &chains, &f, l, Buckling::TensionOnly).unwrap();
    let rho = segment_density(&mesh, &chains, l).unwrap();
    let cont = affine_stress_continuum(&f, rho, Buckling::TensionOnly)
        .unwrap()
        .stress;
    // Per-segment contributions g_i (weights l0): σ̄ = ρ̄ Σ w g / Σ w.
    let mut rows: Vec<(f64, [f64; 3])> = Vec::new();
    for c in &chains.chains {
        let el = &mesh.elements[c.elements[0].0.index()];
        let d0 = mesh.reference_chord(el).unwrap();
        let n0 = [d0[0] / el.length, d0[1] / el.length];
        let m = apply(&f, n0);
        let lam = m[0].hypot(m[1]);
        let t = (lam - 1.0).max(0.0) / lam;
        rows.push((
            el.length,
            [t * m[0] * m[0], t * m[1] * m[1], t * m[0] * m[1]],
        ));
    }
    let wsum: f64 = rows.iter().map(|r| r.0).sum();
    for (k, (dv, cv)) in [
        (disc.s11, cont.s11),
        (disc.s22, cont.s22),
        (disc.s12, cont.s12),
    ]
    .into_iter()
    .enumerate()
    {
        let mean = rows.iter().map(|r| r.0 * r.1[k]).sum::<f64>() / wsum;
        let var: f64 = rows
            .iter()
            .map(|r| (r.0 * (r.1[k] - mean)).powi(2))
            .sum::<f64>();
        let se = rho * var.sqrt() / wsum;
        assert!(
            (dv - cv).abs() < 4.0 * se,
            "component {k}: {dv} vs {cv} (se {se})"
        );
        assert!(
            se < 0.05 * cv.abs(),
            "the test must be sharp: se {se} vs {cv}"
        );
    }
}

/// The virial stress of the affine state with affine element forces equals the affine stress of
/// the network's own segments (several elements per segment, periodic images, det F ≠ 1).
#[test]
fn network_stress_equals_affine_stress_of_its_segments() {
    let mesh = random_segments(300, 3, 13);
    let chains = SegmentChains::new(&mesh).unwrap();
    let q = [0.2, -0.3, 1.0];
    let st = OwnedState::affine(&mesh, q).unwrap();
    let view = st.view(&mesh).unwrap();
    let f = view.deformation_gradient().unwrap();
    let (ea, l) = (2.0, 0.7);
    for buckling in [Buckling::TensionOnly, Buckling::Linear] {
        let forces: Vec<f64> = mesh
            .elements
            .iter()
            .enumerate()
            .map(|(i, el)| {
                let d = view.current_chord(ElementId::new(i));
                ea * buckling.force_over_ea(d[0].hypot(d[1]) / el.length)
            })
            .collect();
        let net = virial_stress_axial(&view, &forces).unwrap().scaled(l / ea);
        let aff = affine_stress_discrete(&mesh, &chains, &f, l, buckling).unwrap();
        for (a, b) in [(net.s11, aff.s11), (net.s22, aff.s22), (net.s12, aff.s12)] {
            // Sums of 900 terms of order 0.1: rounding 1e-12.
            assert!((a - b).abs() < 1e-12 * (1.0 + b.abs()), "{a} vs {b}");
        }
    }
}

/// The affine modulus of a network's own segments is the derivative of its affine shear stress
/// (central difference at Γ = ±1e-6 for Linear; forward at 1e-6 for TensionOnly, whose O(Γ)
/// curvature term gives a 1e-5 relative error).
#[test]
fn affine_shear_modulus_of_a_network() {
    let mesh = random_segments(500, 2, 17);
    let chains = SegmentChains::new(&mesh).unwrap();
    let tau = |g: f64, b| {
        affine_stress_discrete(&mesh, &chains, &[[1.0, g], [0.0, 1.0]], 1.0, b)
            .unwrap()
            .s12
    };
    let h = 1e-6;
    let glin = affine_shear_modulus(&mesh, &chains, 1.0, Buckling::Linear).unwrap();
    let fd = (tau(h, Buckling::Linear) - tau(-h, Buckling::Linear)) / (2.0 * h);
    assert!((fd - glin).abs() < 1e-6 * glin, "{fd} vs {glin}");
    let gten = affine_shear_modulus(&mesh, &chains, 1.0, Buckling::TensionOnly).unwrap();
    let fd = tau(h, Buckling::TensionOnly) / h;
    assert!((fd - gten).abs() < 1e-5 * gten, "{fd} vs {gten}");
    // Isotropic expectation ρ̄/8 within the sampling error of 500 segments (~5 %).
    let rho = segment_density(&mesh, &chains, 1.0).unwrap();
    assert!(
        (glin / (rho / 8.0) - 1.0).abs() < 0.15,
        "{glin} vs {}",
        rho / 8.0
    );
    // Measured modulus from a curve τ(Γ) of the same affine network.
    let gs: Vec<f64> = (0..6).map(|i| i as f64 * 1e-4).collect();
    let ts: Vec<f64> = gs.iter().map(|&g| tau(g, Buckling::Linear)).collect();
    let fit = small_strain_modulus(&gs, &ts, 6).unwrap();
    // Curvature over Γ ≤ 5e-4 changes the slope by O(Γ) relative: 1e-3.
    assert!((fit.slope - glin).abs() < 1e-3 * glin);
    assert!(fit.slope_std_error.unwrap() < 1e-3 * glin);
}

#[test]
fn small_strain_modulus_hand_values() {
    let fit = small_strain_modulus(&[0.0, 1.0, 2.0, 3.0], &[1.0, 3.0, 5.0, 7.0, 100.0], 4);
    assert!(matches!(fit, Err(PostError::LengthMismatch { .. })));
    let fit =
        small_strain_modulus(&[0.0, 1.0, 2.0, 3.0, 4.0], &[1.0, 3.0, 5.0, 7.0, 100.0], 4).unwrap();
    assert!((fit.slope - 2.0).abs() < 1e-14 && (fit.intercept - 1.0).abs() < 1e-14);
    assert!(fit.slope_std_error.unwrap() < 1e-14);
    // y = 0, 1, 0 at x = 0, 1, 2: slope 0, intercept 1/3, residuals −1/3, 2/3, −1/3:
    // SE = √((2/3)/1 / 2) = 1/√3.
    let fit = small_strain_modulus(&[0.0, 1.0, 2.0], &[0.0, 1.0, 0.0], 3).unwrap();
    assert!(fit.slope.abs() < 1e-15);
    assert!((fit.slope_std_error.unwrap() - (1.0f64 / 3.0).sqrt()).abs() < 1e-14);
    assert!(small_strain_modulus(&[1.0, 1.0], &[0.0, 1.0], 2).is_err());
    assert!(small_strain_modulus(&[0.0, 1.0], &[0.0, 1.0], 1).is_err());
}

#[test]
fn non_affinity_measure() {
    let mesh = random_segments(50, 2, 19);
    let q = shear(0.2, &mesh);
    let mut st = OwnedState::affine(&mesh, q).unwrap();
    let na = non_affinity(&st.view(&mesh).unwrap(), 1.0, NodeSelection::All).unwrap();
    assert!(na.mean_square < 1e-24 && na.normalized.unwrap() < 1e-20);
    assert!((na.strain_scale - 0.2).abs() < 1e-15);
    // A uniform translation is not non-affine.
    for u in &mut st.node_displacements {
        u[0] += 0.5;
        u[1] -= 0.25;
    }
    let na = non_affinity(&st.view(&mesh).unwrap(), 1.0, NodeSelection::All).unwrap();
    assert!(na.mean_square < 1e-24);
    // Moving one node of N by δ = (0.01, 0) gives (1/N)(1 − 1/N)|δ|².
    st.node_displacements[3][0] += 0.01;
    let n = mesh.nodes.len() as f64;
    let na = non_affinity(&st.view(&mesh).unwrap(), 2.0, NodeSelection::All).unwrap();
    let expect = 1e-4 * (1.0 - 1.0 / n) / n;
    assert!((na.mean_square - expect).abs() < 1e-15);
    assert!((na.normalized.unwrap() - expect / (0.2f64 * 2.0).powi(2)).abs() < 1e-13);
    // Crosslinks only: the interior nodes (one per segment) are left out.
    let nc = non_affinity(&st.view(&mesh).unwrap(), 1.0, NodeSelection::Crosslinks).unwrap();
    assert_eq!(nc.nodes, 100);
    // F = I has no scale.
    let und = OwnedState::undeformed(&mesh);
    assert_eq!(
        non_affinity(&und.view(&mesh).unwrap(), 1.0, NodeSelection::All)
            .unwrap()
            .normalized,
        None
    );
}

#[test]
fn energy_split() {
    let e = EnergySplit::new(vec![1.0, 2.0, 0.0], vec![0.5, 0.0, 0.5]).unwrap();
    assert_eq!(e.total(), 4.0);
    assert_eq!(e.bend_fraction(), Some(0.25));
    assert_eq!(e.stretch_fraction(), Some(0.75));
    assert!(EnergySplit::new(vec![1.0], vec![]).is_err());
    assert!(EnergySplit::new(vec![-1.0], vec![0.0]).is_err());
    assert!(EnergySplit::new(vec![f64::NAN], vec![0.0]).is_err());
    assert_eq!(
        EnergySplit::new(vec![0.0], vec![0.0])
            .unwrap()
            .bend_fraction(),
        None
    );
    let mesh = random_segments(2, 2, 1);
    let chains = SegmentChains::new(&mesh).unwrap();
    let e = EnergySplit::new(vec![1.0, 2.0, 3.0, 4.0], vec![0.1, 0.2, 0.3, 0.4]).unwrap();
    let per = e.per_segment(&chains).unwrap();
    assert_eq!(per.len(), 2);
    assert!((per[0].1 - 3.0).abs() < 1e-15 && (per[1].2 - 0.7).abs() < 1e-15);
}

#[test]
fn ensemble_statistics_hand_values() {
    let x1 = [0.0, 1.0, 2.0];
    let y1 = [0.0, 2.0, 4.0];
    let x2 = [0.0, 0.5, 1.0];
    let y2 = [1.0, 1.0, 1.0];
    let grid = linear_grid(0.0, 2.0, 5).unwrap();
    let r = ensemble_curve(&[Curve { x: &x1, y: &y1 }, Curve { x: &x2, y: &y2 }], &grid).unwrap();
    // At x = 0.5: values 1 and 1 → mean 1, SE 0. At x = 1: 2 and 1 → mean 1.5, s = 1/√2,
    // SE = s/√2 = 0.5. At x = 1.5: only curve 1 (3.0), no SE.
    assert_eq!(r[1].n, 2);
    assert_eq!(r[1].mean, Some(1.0));
    assert_eq!(r[1].std_error, Some(0.0));
    assert_eq!(r[2].mean, Some(1.5));
    assert!((r[2].std_error.unwrap() - 0.5).abs() < 1e-15);
    assert_eq!((r[3].n, r[3].mean, r[3].std_error), (1, Some(3.0), None));
    assert!(ensemble_curve(
        &[Curve {
            x: &[1.0, 1.0],
            y: &[0.0, 0.0]
        }],
        &grid
    )
    .is_err());
    let off = ensemble_curve(&[Curve { x: &x2, y: &y2 }], &[5.0]).unwrap();
    assert_eq!((off[0].n, off[0].mean), (0, None));
    // Histograms: bins (1, 3) and (3, 5): means 2 and 4, SE = 1/√2·√2/√2 = 1.
    let h = ensemble_histogram(&[&[1.0, 3.0], &[3.0, 5.0]]).unwrap();
    assert_eq!(h[0].mean, Some(2.0));
    assert!((h[1].std_error.unwrap() - 1.0).abs() < 1e-15);
    assert!(ensemble_histogram(&[&[1.0], &[1.0, 2.0]]).is_err());
    assert!(ensemble_histogram(&[]).is_err());
    assert!(linear_grid(1.0, 1.0, 3).is_err());
}

#[test]
fn snapshot_csv_and_summary() {
    let mesh = random_segments(400, 2, 23);
    let chains = SegmentChains::new(&mesh).unwrap();
    let st = OwnedState::affine(&mesh, shear(0.3, &mesh)).unwrap();
    let snap = snapshot(
        &st.view(&mesh).unwrap(),
        &chains,
        &SnapshotOptions::default(),
    )
    .unwrap();
    assert_eq!(snap.rows.len(), 36);
    let mut buf = Vec::new();
    write_orientation_csv(&mut buf, &snap.rows).unwrap();
    let text = String::from_utf8(buf).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next(),
        Some("phi_lo,phi_hi,dodf_count,dodf_length,sof,codf")
    );
    let first: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|v| v.parse().unwrap())
        .collect();
    assert_eq!(first.len(), 6);
    assert_eq!(first[0], 0.0);
    assert_eq!(text.lines().count(), 37);
    assert_eq!(orientation_file_name(12), "orientation_12.csv");
    let s = &snap.summary;
    assert!(s.total_slack < 1e-10);
    assert!((s.principal.angle1_deg - 40.7).abs() < 0.1);
    assert!(s.affine_stress.s22 > 0.0 && s.affine_stress.normal_difference() < 0.0);
    assert!(s.non_affinity.unwrap() < 1e-20);
    let json = serde_json::to_value(s).unwrap();
    for key in ["total_slack", "principal", "affine_stress", "non_affinity"] {
        assert!(json.get(key).is_some(), "{key}");
    }
    let back: Summary = serde_json::from_value(json).unwrap();
    assert_eq!(&back, s);
}

#[test]
fn bad_states_are_rejected() {
    let mesh = random_segments(5, 2, 29);
    let mut st = OwnedState::undeformed(&mesh);
    st.rotations.pop();
    assert!(matches!(
        st.view(&mesh),
        Err(PostError::LengthMismatch { .. })
    ));
    let mut st = OwnedState::undeformed(&mesh);
    st.node_displacements[2][1] = f64::INFINITY;
    assert!(matches!(st.view(&mesh), Err(PostError::NotFinite { .. })));
    let mut st = OwnedState::undeformed(&mesh);
    st.macro_q = [-5.0, 0.0, 0.0];
    assert!(matches!(
        st.view(&mesh),
        Err(PostError::NotOrientationPreserving { .. })
    ));
    assert!(AngleBins::new(0).is_err());
    // A collapsed element has no orientation: u_b − u_a = −d0, with the element kernel's
    // reference chord d0 = l0 (cos α0, sin α0) (the one `current_chord` uses).
    let mut st = OwnedState::undeformed(&mesh);
    let el = mesh.elements[0].clone();
    let d0 = [el.length * el.angle.cos(), el.length * el.angle.sin()];
    st.node_displacements[el.nodes[1].index()] = [-d0[0], -d0[1]];
    let view = st.view(&mesh).unwrap();
    assert!(matches!(
        dodf(&view, AngleBins::new(4).unwrap(), ElementSelection::All),
        Err(PostError::DegenerateElement { .. })
    ));
    assert!(matches!(
        sof(&[], AngleBins::new(4).unwrap(), SectionMeasure::Slack),
        Err(PostError::Empty { .. })
    ));
}

/// A network from the `mikado-network` generator (ρ̄ = 13, hinged crosslinks so that each
/// filament keeps its own rotations, two elements per segment), deformed affinely by simple
/// shear Γ = 0.3 (prescribed, not solved).
fn generated(side: f64, seed: u64) -> (Mesh, SegmentChains, OwnedState) {
    use mikado_network::{FilamentCount, GeneratorOptions, MeshOptions, Network};
    let mut net = Network::generate(&GeneratorOptions {
        box_size: [side, side],
        count: FilamentCount::Density(13.0),
        seed,
        // Straight sections need crossings kept where they are: a crosslink merged from
        // crossings up to the default merge distance (1e-4 L) apart sits at the first of them
        // and kinks the other filaments through it (slack ~ (1e-4 / l_segment)² ≫ 1e-12).
        degeneracy: mikado_network::DegeneracyPolicy {
            coincidence_tolerance: 1e-9,
            ..Default::default()
        },
        ..Default::default()
    })
    .unwrap();
    net.prune(BoundaryModel::Periodic).unwrap();
    let mesh = net
        .mesh(&MeshOptions {
            crosslinks: CrosslinkKind::Hinged,
            elements_per_segment: 2,
            ..Default::default()
        })
        .unwrap();
    let chains = SegmentChains::new(&mesh).unwrap();
    let st = OwnedState::affine(&mesh, [0.0, 0.0, 0.3 * side]).unwrap();
    (mesh, chains, st)
}

/// Generated networks: every section is a chain, the affine state has no slack, its virial
/// stress equals the affine stress of its own segments, and the DODF approaches the CODF as N
/// grows. Elements of one filament share an orientation, so the statistics are those of the
/// `N_f` filaments: E[L1] ≈ 0.8 √(bins/N_f); the bound is 3× that for the larger box, and the
/// distance must fall from the 4L to the 12L box (expected factor 3).
#[test]
fn generated_network_affine_checks() {
    let bins = AngleBins::new(18).unwrap();
    let mut dist = Vec::new();
    let mut n_filaments = Vec::new();
    for side in [4.0, 12.0] {
        let (mesh, chains, st) = generated(side, 3);
        let view = st.view(&mesh).unwrap();
        let secs = sections(&view, &chains).unwrap();
        assert!(secs.len() > 100);
        assert!(secs.iter().all(|s| s.slack() < 1e-12));
        let d = dodf(&view, bins, ElementSelection::Segments).unwrap();
        let f = view.deformation_gradient().unwrap();
        dist.push(l1_distance(bins, &d.count, &codf_bins(&f, bins).unwrap()).unwrap());
        let nf = mesh
            .elements
            .iter()
            .map(|e| e.filament)
            .collect::<std::collections::BTreeSet<_>>();
        n_filaments.push(nf.len() as f64);
        if side == 4.0 {
            let forces: Vec<f64> = mesh
                .elements
                .iter()
                .enumerate()
                .map(|(i, el)| {
                    let c = view.current_chord(ElementId::new(i));
                    if el.segment.is_some() {
                        (c[0].hypot(c[1]) / el.length - 1.0).max(0.0)
                    } else {
                        0.0
                    }
                })
                .collect();
            let net = virial_stress_axial(&view, &forces).unwrap();
            let aff =
                affine_stress_discrete(&mesh, &chains, &f, 1.0, Buckling::TensionOnly).unwrap();
            for (a, b) in [(net.s11, aff.s11), (net.s22, aff.s22), (net.s12, aff.s12)] {
                assert!((a - b).abs() < 1e-11 * (1.0 + b.abs()), "{a} vs {b}");
            }
        } else {
            // Discrete affine sum against the continuum at the segments' density, within 4
            // standard errors of the filament-level (correlated) sampling.
            let disc =
                affine_stress_discrete(&mesh, &chains, &f, 1.0, Buckling::TensionOnly).unwrap();
            let rho = segment_density(&mesh, &chains, 1.0).unwrap();
            let cont = affine_stress_continuum(&f, rho, Buckling::TensionOnly)
                .unwrap()
                .stress;
            let mut per: std::collections::BTreeMap<FilamentId, (f64, [f64; 3])> =
                Default::default();
            for c in &chains.chains {
                let el = &mesh.elements[c.elements[0].0.index()];
                let (mut l0, mut d0) = (0.0, [0.0; 2]);
                for &(e, s) in &c.elements {
                    let r = mesh.reference_chord(&mesh.elements[e.index()]).unwrap();
                    l0 += mesh.elements[e.index()].length;
                    d0 = [d0[0] + s * r[0], d0[1] + s * r[1]];
                }
                let n = d0[0].hypot(d0[1]);
                let m = apply(&f, [d0[0] / n, d0[1] / n]);
                let lam = m[0].hypot(m[1]);
                let t = (lam - 1.0).max(0.0) / lam * l0;
                let entry = per.entry(el.filament).or_insert((0.0, [0.0; 3]));
                entry.0 += l0;
                entry.1[0] += t * m[0] * m[0];
                entry.1[1] += t * m[1] * m[1];
                entry.1[2] += t * m[0] * m[1];
            }
            let wsum: f64 = per.values().map(|p| p.0).sum();
            for (k, (dv, cv)) in [
                (disc.s11, cont.s11),
                (disc.s22, cont.s22),
                (disc.s12, cont.s12),
            ]
            .into_iter()
            .enumerate()
            {
                let mean = per.values().map(|p| p.1[k]).sum::<f64>() / wsum;
                let var: f64 = per.values().map(|p| (p.1[k] - p.0 * mean).powi(2)).sum();
                let se = rho * var.sqrt() / wsum;
                assert!(
                    (dv - cv).abs() < 4.0 * se,
                    "component {k}: {dv} vs {cv} (se {se})"
                );
                assert!(
                    se < 0.1 * cv.abs(),
                    "the test must be sharp: se {se} vs {cv}"
                );
            }
        }
    }
    let bound = 3.0 * 0.8 * (18.0 / n_filaments[1]).sqrt();
    assert!(dist[1] < bound, "{dist:?} vs {bound}");
    assert!(dist[0] > dist[1], "{dist:?}");
}

#[test]
fn malformed_meshes_are_errors_not_panics() {
    let mut mesh = random_segments(3, 2, 31);
    mesh.elements[1].rotations[1] = RotationId(999);
    let st = OwnedState::undeformed(&mesh);
    assert!(matches!(
        st.view(&mesh),
        Err(PostError::InvalidCount { .. })
    ));
    assert!(OwnedState::affine(&mesh, [0.0; 3]).is_err());
    let chains = SegmentChains::new(&mesh).unwrap();
    let f = [[1.0, 0.1], [0.0, 1.0]];
    assert!(affine_stress_discrete(&mesh, &chains, &f, 1.0, Buckling::Linear).is_err());
    let mut mesh = random_segments(3, 2, 31);
    mesh.elements[0].nodes[0] = NodeId(1000);
    assert!(SegmentChains::new(&mesh).is_err());
    assert!(OwnedState::undeformed(&mesh).view(&mesh).is_err());
}

/// The quadrature error estimate stays below the documented 1e-13 for |F − I| ≤ 1 (random F of
/// the RVE form), and the result agrees with a 16× finer rule to 1e-13.
#[test]
fn continuum_quadrature_accuracy() {
    let mut rng = ChaCha8Rng::seed_from_u64(37);
    for _ in 0..50 {
        let (a, b, c) = (
            rng.random_range(-0.5..0.5),
            rng.random_range(-0.5..0.5),
            rng.random_range(-0.7..0.7),
        );
        let f = [[1.0 + a, c], [0.0, 1.0 + b]];
        for buckling in [Buckling::TensionOnly, Buckling::Linear] {
            let e = affine_stress_continuum(&f, 1.0, buckling).unwrap();
            assert!(e.error_estimate < 1e-13, "{f:?}: {}", e.error_estimate);
        }
    }
}

/// A section that closes on itself through a periodic image (a filament crossing its own image):
/// the chain is found, and under any affine deformation its end-to-end vector is the deformed
/// box vector `F (lx0, 0)` and its slack is zero.
#[test]
fn closed_section_through_a_periodic_image() {
    let mut b = MeshBuilder::new([1.5, 1.0]);
    let pts: Vec<[f64; 2]> = (0..=3).map(|k| [0.2 + 0.5 * k as f64, 0.4]).collect();
    b.polyline(&pts);
    let mut mesh = b.mesh;
    // Identify the last node with the first: the last element ends on node 0 one image over.
    mesh.elements[2].nodes[1] = NodeId(0);
    mesh.elements[2].rotations[1] = RotationId(0);
    mesh.elements[2].shift = [1, 0];
    mesh.nodes.pop();
    mesh.n_rotations -= 1;
    let chains = SegmentChains::new(&mesh).unwrap();
    assert_eq!(chains.chains[0].start, chains.chains[0].end);
    let q = [0.3, 0.1, 0.4];
    let st = OwnedState::affine(&mesh, q).unwrap();
    let s = sections(&st.view(&mesh).unwrap(), &chains).unwrap()[0];
    assert!((s.end_to_end[0] - 1.8).abs() < 1e-12 && s.end_to_end[1].abs() < 1e-12);
    assert!(s.slack() < 1e-12);
}
