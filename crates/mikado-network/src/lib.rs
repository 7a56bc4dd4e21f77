//! Periodic Mikado networks: generation, crosslinking, pruning, meshing and JSON I/O
//! (thesis §3.1).
//!
//! A *Mikado network* is `N` filaments of length `L` dropped with uniformly random centres and
//! orientations into a periodic box `lx × ly`; every crossing of two filaments, also through the
//! periodic images, is a crosslink. The density is `ρ̄ = N L² / (lx ly)` (the thesis's line
//! density `ρ = N L / (lx ly)` of eq. 3.1 made dimensionless with `L`), and the expected number of
//! crossings per filament is `2 (N − 1) L² / (π lx ly)`.
//!
//! The pipeline:
//! 1. [`Network::generate`] (random, from [`GeneratorOptions`] with an explicit seed and the
//!    portable `ChaCha8Rng`) or [`Network::from_filaments`] / [`NetworkBuilder`] /
//!    [`FilamentList`] (filaments given by a host code or another program);
//! 2. the crossing search ([`crossing`]): a uniform cell grid, O(N ρ̄), exact f64 segment
//!    intersection, a documented [`DegeneracyPolicy`];
//! 3. topology: [`Segment`]s between consecutive crosslinks, dangling ends;
//! 4. [`Network::prune`]: dangling ends, parts hanging on a single node, clusters that cannot
//!    carry load ([`topology`] documents the rules), with a [`PruningReport`] per step;
//! 5. [`Network::mesh`] into the [`Mesh`] consumed by `mikado-rve`: a node at every crosslink,
//!    node positions wrapped into the box, each element with its filament, segment, reference
//!    length and angle and the integer image shift of its end node (see [`mesh`]). The thesis's
//!    "10 equal elements per filament" (§3.2) corresponds to
//!    `MeshOptions { max_element_length: Some(L / 10), .. }` (see [`MeshOptions`]).
//!
//! # Threads
//! Parts of the pipeline run on rayon's threads (the global pool, or the pool the caller runs
//! in): the crossing search, split into strips of cell rows; the per-filament sorts of the
//! coincidence policy and of the crosslinks along each filament; the checks of
//! [`Network::check`] (only their verdict: after a failure the serial loop looks for it, so the
//! error reported is the first one). Every such part splits its work into pieces fixed by the
//! input alone (never by the number of threads), each computed exactly as the serial loop
//! computes it, and merges them in the serial order, so a network, its pruning and its mesh are
//! the same bit for bit whatever the number of threads (one included).
//!
//! Units: lengths in the unit of the input (the generator's default `L = 1`); angles in
//! radians, counter-clockwise from e1. Coordinates of a [`Filament`] are unwrapped (continuous
//! across the periodic edges); crosslink and mesh-node positions are wrapped into
//! `[0, lx) × [0, ly)`.
//!
//! ```
//! use mikado_network::{GeneratorOptions, FilamentCount, MeshOptions, Network, BoundaryModel};
//! let mut net = Network::generate(&GeneratorOptions {
//!     box_size: [3.0, 3.0],
//!     count: FilamentCount::Density(13.0),
//!     seed: 7,
//!     ..Default::default()
//! })?;
//! net.prune(BoundaryModel::Periodic)?;
//! let mesh = net.mesh(&MeshOptions::default())?;
//! for e in &mesh.elements {
//!     let d = mesh.reference_chord(e).expect("an element of this mesh");
//!     assert!((d[0].hypot(d[1]) - e.length).abs() < 1e-12);
//! }
//! # Ok::<(), mikado_network::NetworkError>(())
//! ```
#![warn(missing_docs)]

pub mod crossing;
mod error;
mod filament;
mod graph;
pub mod mesh;
mod meshing;
mod options;
mod par;
mod stats;
pub mod topology;

pub use error::NetworkError;
pub use filament::{Filament, FilamentList, FilamentSpec};
pub use mesh::{
    affine_chord_rotation, affine_displacement, BoundaryModel, CrosslinkKind, Mesh, MeshElement,
    MeshNode, NodeKind,
};
pub use options::{
    CoincidencePolicy, DegeneracyPolicy, FilamentCount, GeneratorOptions, MeshOptions,
    ParallelPolicy, DEFAULT_MERGE_DISTANCE, MAX_EXPECTED_CROSSINGS, MAX_FILAMENTS,
    MAX_LONG_FILAMENT_WRAPS,
};
pub use stats::{NetworkStats, Spanning};
pub use topology::{Endpoint, Piece, PruneStep, PruneStepReport, Pruning, PruningReport, Segment};

use filament::wrap2;
use mikado_core::{CrosslinkId, FilamentId, SegmentId};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

/// One filament passing through a crosslink.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CrosslinkMember {
    /// The filament.
    pub filament: FilamentId,
    /// Arc length of the crosslink along it, in `[0, L]`.
    pub arc: f64,
}

/// A crosslink: a point shared by two (rarely, after merging, more) filaments.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Crosslink {
    /// Position, wrapped into the box `[0, lx) × [0, ly)`.
    pub position: [f64; 2],
    /// The filaments through it, sorted by id, each once.
    pub members: Vec<CrosslinkMember>,
}

/// A generated or imported network: filaments, crosslinks, segments, and (after
/// [`Network::prune`]) the pruning record.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Network {
    /// Box `[lx, ly]`.
    pub box_size: [f64; 2],
    /// The filaments, indexed by [`FilamentId`].
    pub filaments: Vec<Filament>,
    /// The crosslinks, indexed by [`CrosslinkId`].
    pub crosslinks: Vec<Crosslink>,
    /// Segments between consecutive crosslinks, indexed by [`mikado_core::SegmentId`], ordered
    /// by filament then arc length.
    pub segments: Vec<Segment>,
    /// The degeneracy policy the crosslinks were built with.
    pub degeneracy: DegeneracyPolicy,
    /// The generator options, for a generated network.
    #[serde(default)]
    pub generator: Option<GeneratorOptions>,
    /// The pruning record, once pruned.
    #[serde(default)]
    pub pruning: Option<Pruning>,
    /// Whether the same filament may appear more than once (the opt-in of
    /// [`NetworkBuilder::allow_duplicate_filaments`], kept so that [`Network::check`], and with
    /// it [`Network::from_json`], `prune` and `mesh`, accept such a network; false by default,
    /// also in JSON written without it).
    #[serde(default)]
    pub allow_duplicate_filaments: bool,
}

/// A whole network with (optionally) its mesh, as written by `mikado generate --out`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct NetworkDocument {
    /// The network.
    pub network: Network,
    /// A mesh of it.
    #[serde(default)]
    pub mesh: Option<Mesh>,
}

impl NetworkDocument {
    /// The document as compact JSON (round-trip exact).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a network document always serialises")
    }

    /// Parses a document written by [`NetworkDocument::to_json`] (or `mikado generate --out`)
    /// and checks the network as [`Network::from_json`] does.
    pub fn from_json(text: &str) -> Result<NetworkDocument, NetworkError> {
        let doc: NetworkDocument = serde_json::from_str(text).map_err(|e| NetworkError::Json {
            message: e.to_string(),
        })?;
        doc.network.check()?;
        Ok(doc)
    }
}

/// Draws one standard normal variate (Box–Muller; portable: only `ln`, `sqrt`, `cos`).
fn normal(rng: &mut ChaCha8Rng) -> f64 {
    let u1: f64 = 1.0 - rng.random::<f64>(); // (0, 1]
    let u2: f64 = rng.random::<f64>();
    (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
}

impl Network {
    /// Generates a random network (thesis §3.1).
    ///
    /// Random draws, in this order, from `ChaCha8Rng::seed_from_u64(seed)`: per filament the
    /// centre x, centre y (uniform in the box), the angle (uniform in `[0, π)`), then, for
    /// undulated filaments, `chain_pieces − 1` normal angle increments (two uniforms each).
    pub fn generate(opts: &GeneratorOptions) -> Result<Network, NetworkError> {
        let n = opts.validate()?;
        let [lx, ly] = opts.box_size;
        let l = opts.length;
        let mut rng = ChaCha8Rng::seed_from_u64(opts.seed);
        let undulated = opts.is_undulated();
        let mut filaments = Vec::with_capacity(n);
        let mut angles = Vec::new();
        for _ in 0..n {
            let x: f64 = rng.random::<f64>() * lx;
            let y: f64 = rng.random::<f64>() * ly;
            let theta: f64 = rng.random::<f64>() * std::f64::consts::PI;
            let c = wrap2([x, y], opts.box_size);
            if undulated {
                let lp = opts.persistence_length.expect("undulated");
                let m = opts.chain_pieces;
                let sigma = (l / m as f64 / lp).sqrt();
                angles.clear();
                let mut a = 0.0;
                angles.push(a);
                for _ in 1..m {
                    a += sigma * normal(&mut rng);
                    angles.push(a);
                }
                filaments.push(Filament::chain(c, theta, l, &angles));
            } else {
                filaments.push(Filament::straight(c, theta, l));
            }
        }
        let mut net = Self::assemble(opts.box_size, filaments, opts.degeneracy, false)?;
        net.generator = Some(opts.clone());
        Ok(net)
    }

    /// A network from filaments given in code (the same path as a [`FilamentList`] import),
    /// with the default degeneracy policy and `L ≤ min(lx, ly)/2` enforced.
    pub fn from_filaments(
        box_size: [f64; 2],
        filaments: Vec<FilamentSpec>,
    ) -> Result<Network, NetworkError> {
        NetworkBuilder::new(box_size).filaments(filaments).build()
    }

    /// A network from a plain [`FilamentList`].
    pub fn from_filament_list(list: &FilamentList) -> Result<Network, NetworkError> {
        Self::from_filaments(list.box_size, list.filaments.clone())
    }

    /// The plain filament list of this network.
    pub fn filament_list(&self) -> FilamentList {
        FilamentList {
            box_size: self.box_size,
            filaments: self
                .filaments
                .iter()
                .map(FilamentSpec::from_filament)
                .collect(),
        }
    }

    fn assemble(
        box_size: [f64; 2],
        filaments: Vec<Filament>,
        degeneracy: DegeneracyPolicy,
        allow_duplicate_filaments: bool,
    ) -> Result<Network, NetworkError> {
        let raw = crossing::find_crossings(box_size, &filaments, &degeneracy)?;
        let crosslinks = crossing::crosslinks_from_crossings(&raw, &filaments, &degeneracy);
        let segments = topology::segments(box_size, &filaments, &crosslinks);
        Ok(Network {
            box_size,
            filaments,
            crosslinks,
            segments,
            degeneracy,
            generator: None,
            pruning: None,
            allow_duplicate_filaments,
        })
    }

    /// The same filaments with their crosslinks built again under `degeneracy`, e.g. a larger
    /// merge distance ([`DegeneracyPolicy::coincidence_tolerance`]) for a loaded network.
    ///
    /// The generator record is kept (with its policy replaced); the pruning record is dropped,
    /// since the segments change. Fails only on an invalid policy or, with
    /// [`ParallelPolicy::Error`], on overlapping parallel pieces.
    pub fn with_degeneracy(&self, degeneracy: DegeneracyPolicy) -> Result<Network, NetworkError> {
        degeneracy.validate()?;
        let mut net = Self::assemble(
            self.box_size,
            self.filaments.clone(),
            degeneracy,
            self.allow_duplicate_filaments,
        )?;
        net.generator = self
            .generator
            .clone()
            .map(|g| GeneratorOptions { degeneracy, ..g });
        Ok(net)
    }

    /// The crosslinks on filament `f`, as `(arc, crosslink)` sorted by arc length.
    ///
    /// Errors: the network fails [`Network::check`] (its fields are public), or `f` is not one
    /// of its filaments ([`NetworkError::Inconsistent`]).
    pub fn crosslinks_on(&self, f: FilamentId) -> Result<Vec<(f64, CrosslinkId)>, NetworkError> {
        self.check()?;
        if f.index() >= self.filaments.len() {
            return Err(NetworkError::Inconsistent {
                what: format!(
                    "{f} is not a filament of this network ({} filaments)",
                    self.filaments.len()
                ),
            });
        }
        Ok(topology::stations(&self.crosslinks, self.filaments.len())
            .on(f.index())
            .iter()
            .map(|&(arc, c, _)| (arc, CrosslinkId(c)))
            .collect())
    }

    /// Prunes the network for `model` and returns the report of this pass.
    ///
    /// Pruning again for the same model continues from the kept part (and, because pruning is
    /// idempotent, removes nothing more); pruning for another model starts afresh from the whole
    /// network. The removed pieces stay in [`Pruning::pieces`] with the step that removed them.
    ///
    /// Errors: the network fails [`Network::check`] (its fields are public, so a caller may have
    /// edited it into an inconsistent state); it is left unchanged then.
    pub fn prune(&mut self, model: BoundaryModel) -> Result<&PruningReport, NetworkError> {
        self.check()?;
        let mut record = match self.pruning.take() {
            Some(p) if p.model == model => p,
            _ => Pruning::new(self, model),
        };
        record.run(self);
        let record = self.pruning.insert(record);
        Ok(record.reports.last().expect("run() pushes a report"))
    }

    /// Meshes the network into beam elements (see [`MeshOptions`] for element sizes).
    ///
    /// If the network was pruned, only the kept pieces are meshed and `opts.model` must equal the
    /// pruning model; otherwise every piece, dangling ends included, is meshed.
    pub fn mesh(&self, opts: &MeshOptions) -> Result<Mesh, NetworkError> {
        self.check()?;
        meshing::mesh(self, opts, &[])
    }

    /// As [`mesh`](Self::mesh), with a finer mesh on chosen segments: each listed segment's
    /// elements are no longer than its length (network length units; the smaller of it and
    /// `opts.max_element_length` when both are given), still subject to the floor
    /// `opts.min_element_length`. Segments that are not in the network (or were pruned) are
    /// ignored. Errors: a length that is not finite and > 0
    /// ([`NetworkError::InvalidValue`]); otherwise those of [`mesh`](Self::mesh).
    ///
    /// This is how a model refines only what needs it, for example the segments that buckle
    /// (the segment ids are those of the elements of an earlier mesh of the same network,
    /// [`MeshElement::segment`]).
    pub fn mesh_refined(
        &self,
        opts: &MeshOptions,
        refined: &std::collections::BTreeMap<SegmentId, f64>,
    ) -> Result<Mesh, NetworkError> {
        self.check()?;
        for &h in refined.values() {
            error::positive("refined segment max_element_length", h)?;
        }
        let list: Vec<(SegmentId, f64)> = refined.iter().map(|(&k, &v)| (k, v)).collect();
        meshing::mesh(self, opts, &list)
    }

    /// Statistics of the network (see [`NetworkStats`]).
    pub fn stats(&self) -> NetworkStats {
        stats::stats(self)
    }

    /// The whole network as compact JSON (round-trip exact).
    pub fn to_json(&self) -> String {
        serde_json::to_string(self).expect("a network always serialises")
    }

    /// A network from JSON written by [`Network::to_json`]; checks it as [`Network::check`]
    /// does (box, filaments, duplicates, crosslink references).
    pub fn from_json(text: &str) -> Result<Network, NetworkError> {
        let net: Network = serde_json::from_str(text).map_err(|e| NetworkError::Json {
            message: e.to_string(),
        })?;
        net.check()?;
        Ok(net)
    }

    /// Checks the invariants an imported network must satisfy: a positive finite box, a valid
    /// policy, filaments with a positive finite length, finite points and increasing arcs, no
    /// filament twice ([`NetworkError::DuplicateFilament`]) unless
    /// [`allow_duplicate_filaments`](Network::allow_duplicate_filaments) is set, and crosslink,
    /// segment and pruning references in range.
    pub fn check(&self) -> Result<(), NetworkError> {
        error::positive("box_size[0]", self.box_size[0])?;
        error::positive("box_size[1]", self.box_size[1])?;
        self.degeneracy.validate()?;
        let nf = self.filaments.len();
        // The limit of `check_length` for long filaments (the loosest one it enforces here).
        let long_limit = MAX_LONG_FILAMENT_WRAPS * self.box_size[0].min(self.box_size[1]);
        // The lengths alone (8 bytes a filament, not 80), read at random by the crosslinks below.
        let lengths: Vec<f64> = self.filaments.iter().map(|f| f.length).collect();
        // Fast path: the checks below, without building their field names, on rayon's threads;
        // only if one fails, the serial loop finds the first failure and reports it.
        let fine = |f: &Filament| {
            f.length.is_finite()
                && f.length > 0.0
                && f.length <= long_limit
                && f.points.len() >= 2
                && f.arcs.len() == f.points.len()
                && f.points
                    .iter()
                    .all(|p| p[0].is_finite() && p[1].is_finite())
                && f.arcs.windows(2).all(|w| w[1] > w[0])
        };
        let all_fine = par::all(nf, |i| fine(&self.filaments[i]));
        for (i, f) in self.filaments.iter().enumerate() {
            if all_fine || fine(f) {
                continue;
            }
            error::positive(format!("filaments[{i}].length"), f.length)?;
            options::check_length(
                &format!("filaments[{i}].length"),
                f.length,
                self.box_size,
                true,
            )?;
            if f.points.len() < 2 || f.arcs.len() != f.points.len() {
                return Err(NetworkError::Inconsistent {
                    what: format!("filaments[{i}] needs >= 2 points and one arc per point"),
                });
            }
            for (k, p) in f.points.iter().enumerate() {
                error::finite(format!("filaments[{i}].points[{k}][0]"), p[0])?;
                error::finite(format!("filaments[{i}].points[{k}][1]"), p[1])?;
            }
            if f.arcs.windows(2).any(|w| w[1].is_nan() || w[1] <= w[0]) {
                return Err(NetworkError::Inconsistent {
                    what: format!("filaments[{i}].arcs must increase strictly"),
                });
            }
        }
        if !self.allow_duplicate_filaments {
            check_duplicates(&self.filaments)?;
        }
        let [lx, ly] = self.box_size;
        let crosslink_fine = |c: &Crosslink| {
            let [x, y] = c.position;
            c.members.len() >= 2
                && x.is_finite()
                && x >= 0.0
                && x < lx
                && y.is_finite()
                && y >= 0.0
                && y < ly
                && c.members.iter().all(|m| {
                    m.filament.index() < nf && m.arc >= 0.0 && m.arc <= lengths[m.filament.index()]
                })
        };
        let crosslinks_fine = par::all(self.crosslinks.len(), |i| {
            crosslink_fine(&self.crosslinks[i])
        });
        // Only if one fails, the serial loop finds the first failure and reports it.
        let to_report: &[Crosslink] = if crosslinks_fine {
            &[]
        } else {
            &self.crosslinks
        };
        for (i, c) in to_report.iter().enumerate() {
            if c.members.len() < 2 {
                return Err(NetworkError::Inconsistent {
                    what: format!("crosslinks[{i}] joins fewer than two filaments"),
                });
            }
            for k in 0..2 {
                let p = c.position[k];
                if !(p.is_finite() && p >= 0.0 && p < self.box_size[k]) {
                    return Err(NetworkError::value(
                        format!("crosslinks[{i}].position[{k}]"),
                        p,
                        "inside the box, in [0, box_size)",
                    ));
                }
            }
            for m in &c.members {
                if m.filament.index() >= nf {
                    return Err(NetworkError::Inconsistent {
                        what: format!("crosslinks[{i}] refers to missing {}", m.filament),
                    });
                }
                let len = lengths[m.filament.index()];
                if !(m.arc >= 0.0 && m.arc <= len) {
                    return Err(NetworkError::value(
                        format!("crosslinks[{i}] arc on {}", m.filament),
                        m.arc,
                        "in [0, filament length]",
                    ));
                }
            }
        }
        let nc = self.crosslinks.len();
        for (i, s) in self.segments.iter().enumerate() {
            if s.filament.index() >= nf || s.crosslinks.iter().any(|c| c.index() >= nc) {
                return Err(NetworkError::Inconsistent {
                    what: format!("segments[{i}] refers to a missing filament or crosslink"),
                });
            }
        }
        if let Some(p) = &self.pruning {
            for (i, piece) in p.pieces.iter().enumerate() {
                let bad_end = piece
                    .ends
                    .iter()
                    .any(|e| matches!(e, Endpoint::Crosslink(c) if c.index() >= nc));
                if piece.filament.index() >= nf || bad_end {
                    return Err(NetworkError::Inconsistent {
                        what: format!("pruning.pieces[{i}] refers to a missing item"),
                    });
                }
            }
        }
        Ok(())
    }
}

/// Builds a network from filaments given in code.
///
/// ```
/// use mikado_network::{FilamentSpec, NetworkBuilder};
/// let net = NetworkBuilder::new([2.0, 2.0])
///     .filament(FilamentSpec::new(1.0, 1.0, 0.0, 1.0))
///     .filament(FilamentSpec::new(1.0, 1.0, 1.5, 1.0))
///     .build()?;
/// assert_eq!(net.crosslinks.len(), 1);
/// # Ok::<(), mikado_network::NetworkError>(())
/// ```
#[derive(Clone, Debug)]
pub struct NetworkBuilder {
    box_size: [f64; 2],
    filaments: Vec<FilamentSpec>,
    degeneracy: DegeneracyPolicy,
    allow_long_filaments: bool,
    allow_duplicates: bool,
}

impl NetworkBuilder {
    /// An empty builder for a box `[lx, ly]`.
    pub fn new(box_size: [f64; 2]) -> Self {
        NetworkBuilder {
            box_size,
            filaments: Vec::new(),
            degeneracy: DegeneracyPolicy::default(),
            allow_long_filaments: false,
            allow_duplicates: false,
        }
    }

    /// Adds one filament.
    pub fn filament(mut self, f: FilamentSpec) -> Self {
        self.filaments.push(f);
        self
    }

    /// Adds filaments.
    pub fn filaments(mut self, fs: impl IntoIterator<Item = FilamentSpec>) -> Self {
        self.filaments.extend(fs);
        self
    }

    /// Sets the degeneracy policy.
    pub fn degeneracy(mut self, p: DegeneracyPolicy) -> Self {
        self.degeneracy = p;
        self
    }

    /// Accepts filaments longer than `min(lx, ly)/2`, up to
    /// [`MAX_LONG_FILAMENT_WRAPS`] times `min(lx, ly)`.
    pub fn allow_long_filaments(mut self, allow: bool) -> Self {
        self.allow_long_filaments = allow;
        self
    }

    /// Accepts filaments that appear more than once (default: a
    /// [`NetworkError::DuplicateFilament`] naming both indices). Each copy is a filament of its
    /// own: crosslinked to every filament it crosses, it adds its stiffness again.
    pub fn allow_duplicate_filaments(mut self, allow: bool) -> Self {
        self.allow_duplicates = allow;
        self
    }

    /// Validates everything and builds the network (crosslinks, segments).
    ///
    /// Errors: a box or policy out of range, a filament spec out of range (non-finite
    /// position or angle, a length that is not finite and > 0, a polyline that does not match
    /// its length), a filament longer than `min(lx, ly)/2` without
    /// [`allow_long_filaments`](Self::allow_long_filaments), a filament given twice without
    /// [`allow_duplicate_filaments`](Self::allow_duplicate_filaments).
    pub fn build(self) -> Result<Network, NetworkError> {
        error::positive("box[0]", self.box_size[0])?;
        error::positive("box[1]", self.box_size[1])?;
        self.degeneracy.validate()?;
        if self.filaments.len() > MAX_FILAMENTS {
            return Err(NetworkError::InvalidCount {
                field: "filaments".into(),
                value: self.filaments.len() as u64,
                allowed: "at most 20000000 filaments",
            });
        }
        let mut fs = Vec::with_capacity(self.filaments.len());
        for (i, spec) in self.filaments.iter().enumerate() {
            let f = spec.build(i, self.box_size)?;
            options::check_length(
                &format!("filaments[{i}].length"),
                f.length,
                self.box_size,
                self.allow_long_filaments,
            )?;
            fs.push(f);
        }
        if !self.allow_duplicates {
            check_duplicates(&fs)?;
        }
        Network::assemble(self.box_size, fs, self.degeneracy, self.allow_duplicates)
    }
}

/// The first pair of filaments that are the same (length and points bit for bit, in either
/// direction), as [`NetworkError::DuplicateFilament`]: the earliest filament `second` that
/// repeats an earlier one, and the first index `first` of what it repeats.
///
/// Sorts 64-bit hashes of the keys instead of a hash map of the keys themselves (which cost two
/// vectors per filament); equal hashes are compared key by key.
fn check_duplicates(filaments: &[Filament]) -> Result<(), NetworkError> {
    // The key: the length and the points in their lexicographically smaller direction.
    let bits = |p: &[f64; 2]| [p[0].to_bits(), p[1].to_bits()];
    let forward = |f: &Filament| {
        let n = f.points.len();
        (0..n)
            .map(|k| bits(&f.points[k]).cmp(&bits(&f.points[n - 1 - k])))
            .find(|o| o.is_ne())
            .is_none_or(|o| o.is_lt())
    };
    let key = |f: &Filament| -> (u64, Vec<[u64; 2]>) {
        let mut pts: Vec<[u64; 2]> = f.points.iter().map(bits).collect();
        if !forward(f) {
            pts.reverse();
        }
        (f.length.to_bits(), pts)
    };
    let mut hashes: Vec<(u64, usize)> = filaments
        .iter()
        .enumerate()
        .map(|(i, f)| {
            // FNV-1a over the key's words.
            let mut h = 0xcbf2_9ce4_8422_2325u64;
            let mut eat = |w: u64| {
                h ^= w;
                h = h.wrapping_mul(0x0100_0000_01b3);
                h ^= h >> 29;
            };
            eat(f.length.to_bits());
            let n = f.points.len();
            let fw = forward(f);
            for k in 0..n {
                let p = bits(&f.points[if fw { k } else { n - 1 - k }]);
                eat(p[0]);
                eat(p[1]);
            }
            (h, i)
        })
        .collect();
    hashes.sort_unstable();
    let mut best: Option<(usize, usize)> = None;
    for run in hashes.chunk_by(|a, b| a.0 == b.0).filter(|r| r.len() > 1) {
        // Within a run, by index: the first later filament equal to an earlier one.
        let keys: Vec<_> = run.iter().map(|&(_, i)| key(&filaments[i])).collect();
        'later: for j in 1..run.len() {
            for i in 0..j {
                if keys[i] == keys[j] {
                    let pair = (run[i].1, run[j].1);
                    if best.is_none_or(|b| pair.1 < b.1) {
                        best = Some(pair);
                    }
                    break 'later;
                }
            }
        }
    }
    match best {
        Some((first, second)) => Err(NetworkError::DuplicateFilament { first, second }),
        None => Ok(()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The hash-map version that `check_duplicates` replaced, as the reference.
    fn reference(filaments: &[Filament]) -> Option<(usize, usize)> {
        let mut seen: std::collections::HashMap<(u64, Vec<[u64; 2]>), usize> =
            std::collections::HashMap::new();
        for (i, f) in filaments.iter().enumerate() {
            let bits = |p: &[f64; 2]| [p[0].to_bits(), p[1].to_bits()];
            let forward: Vec<[u64; 2]> = f.points.iter().map(bits).collect();
            let backward: Vec<[u64; 2]> = f.points.iter().rev().map(bits).collect();
            let key = (f.length.to_bits(), forward.min(backward));
            if let Some(&first) = seen.get(&key) {
                return Some((first, i));
            }
            seen.insert(key, i);
        }
        None
    }

    /// Random lists with repeats (also reversed, also of chains, also with a different length
    /// only) give the pair the reference gives.
    #[test]
    fn duplicates_as_the_reference() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for trial in 0..300 {
            let n = rng.random_range(1..40);
            let mut fs: Vec<Filament> = (0..n)
                .map(|_| {
                    let c = [rng.random::<f64>(), rng.random::<f64>()];
                    if rng.random::<bool>() {
                        Filament::straight(c, rng.random::<f64>() * 3.0, 1.0)
                    } else {
                        Filament::chain(c, 0.3, 1.0, &[0.0, rng.random::<f64>(), 0.2])
                    }
                })
                .collect();
            for _ in 0..rng.random_range(0..4) {
                let (a, b) = (rng.random_range(0..n), rng.random_range(0..n));
                let mut copy = fs[a].clone();
                match rng.random_range(0..3) {
                    0 => copy.points.reverse(),
                    1 => copy.length = 2.0,
                    _ => {}
                }
                fs[b] = copy;
            }
            let got = match check_duplicates(&fs) {
                Ok(()) => None,
                Err(NetworkError::DuplicateFilament { first, second }) => Some((first, second)),
                Err(e) => panic!("unexpected {e}"),
            };
            assert_eq!(got, reference(&fs), "trial {trial}");
        }
    }
}
