//! TOML scene files: everything a simulation needs, in one file, with every key validated.
//!
//! A scene has top-level keys `model` and `crosslinks` and the sections `[network]`,
//! `[material]`, `[mesh]`, `[[stages]]`, `[liquid]`, `[solver]` and `[outputs]`. Unknown keys are
//! errors naming the key (`#[serde(deny_unknown_fields)]` everywhere); out-of-range values are
//! [`SceneError::OutOfRange`] naming the key (`network.density`, `stages[1].steps`, …).
//! Omitted keys take the defaults written below; [`Scene::to_toml`] writes the resolved scene with
//! every default filled in, and reads back to the same scene.
//!
//! ```toml
//! model = "rve"              # "rve" (thesis ch. 4) or "unit-cell" (ch. 3); default "rve"
//! crosslinks = "rigid"       # "rigid" or "hinged"; default "rigid"
//!
//! [network]                  # exactly one of: density (generated), file, filaments
//! density = 13.0             # ρ̄ = N L²/(lx ly) > 0
//! box = [4.0, 4.0]           # [lx, ly] in units of L; default [4, 4]
//! seed = 1                   # default 1
//! length = 1.0               # filament length L; default 1
//! # merge_distance = 1e-4    # crossings closer than this (units of L) merge, for every source;
//! #                          # default 1e-4 (a `file` keeps its crosslinks unless it is given)
//! # file = "network.json"       a network saved by `mikado generate --out` (path relative to the scene)
//! # filaments = "fil.json"      {"box":[lx,ly],"filaments":[{"x","y","theta","length"}]}
//!
//! [material]                 # either bending_length or ei; ea defaults to 1
//! bending_length = 1e-3      # l_b = √(EI/EA), units of L; default 1e-3
//! # ea = 1.0
//! # ei = 1e-6
//!
//! [mesh]
//! elements_per_segment = 1   # ≥ 1; default 1
//! max_element_length = 0.0275 # > 0, units of L; default 0.0275 (graded 0.5: within 1 % of
//!                            # converged at l_b = 1e-3; 0.1 = the thesis's 10 elements per
//!                            # filament, 6–13 % off; 100 = one element per segment: see
//!                            # `MeshOptions`)
//! min_element_bending_lengths = 1.0  # ≥ 0; default 1: no element shorter than l_b is made by
//!                            # subdivision (segments under 2 l_b stay one element); 0: no floor
//! axial_strain = "arc-length" # "chord" | "bowing" | "arc-length"; default "arc-length"
//! grading = 0.5              # in [0, 1); default 0.5; 0: equal elements; a > 0 makes a
//!                            # segment's elements next to its crosslinks about 1 − a times the
//!                            # equal length (see `MeshOptions::grading`)
//!
//! [[stages]]                 # one or more, run in order
//! name = "shear"             # default "stage<i>"
//! steps = 50                 # ≥ 1
//! gamma = 0.5                # target Γ = U12/ly at the stage end (a stage with ly free ends
//!                            # when Γ reaches it, see `Stage::target`); omitted: U12 held
//! # eps1 = 0.1               # target ln(lx/lx0); omitted: U1 held (unless free)
//! # eps2 = -0.1              # target ln(ly/ly0); omitted: U2 held (unless free)
//! bc = "fixed"               # "fixed" | "free" | "free-x" | "free-y" (thesis §4.3); default "fixed"
//! # free_shear = false       # U12 force-free (F12 = 0); default false
//!
//! [liquid]
//! kind = "none"              # "none" | "penalty" | "incompressible"; default "none"
//! # bulk_modulus = 2.15e9    # penalty only, units of EA/L, > 0; default 2.15e9 (thesis code)
//! # diameter = 7e-4          # penalty/incompressible, units of L, ≥ 0; default 7e-4
//!
//! [solver]
//! kind = "newton"            # "newton" | "incremental" | "fire" | "fire-newton"; default "newton"
//! tolerance = 1e-6           # residual relative to the load (Newton), in (0, 1); default 1e-6
//! max_iterations = 200       # ≥ 1; default 200
//! max_step_cuts = 6          # ≥ 0; default 6
//! max_continuations = 10     # 0..=1000; default 10: a solve still minimising at its limit goes on
//! predictor = "tangent"      # "tangent" | "hermite" | "secant" | "auto" | "none"; default "tangent"
//! predictor_guard = true     # default true: a tangent prediction above the plain one's energy is
//!                            # halved, then shifted, then dropped (`SolverOptions::predictor_guard`)
//! # linear_solver = "llt"    # "llt" | "ldlt"; default: ldlt for incremental, llt otherwise
//! globalisation = "LineSearch" # Newton's: "LineSearch" | "TrustRegion"; default "LineSearch"
//! parallel_assembly = false  # element blocks on the rayon pool, bit-identical; default false
//! retraction = false         # Newton applies the rotations of a step as rotations; default false
//! backtrack_floor = 0.4      # smallest reduction of one line-search backtrack, in (0, 0.5]; default 0.4
//! relaxation = true          # Newton relaxes the nodes inside segments by local solves; default true
//! patches = 16               # with relaxation: crosslink patches relaxed too, 0..=10000 (0: off); default 16
//! relaxation_threshold = 1e-5 # with relaxation: smallest own-step move (of the element, or rad) worth a local solve, >= 0; default 1e-5
//! relax_before_corrections = true # with relaxation: trial points relaxed before the chord corrections too; default true
//! shift_reach = 10.0         # Newton's first retry of an indefinite tangent goes this much further below the tracked shift, >= 1; default 10
//!
//! [outputs]
//! directory = "out"          # relative to the working directory; default "out" (`mikado run --out` overrides it)
//! snapshot_strains = []      # Γ values of the snapshots orientation_<step>.csv/.json (nearest converged step)
//! orientation_bins = 18      # orientation bins over [0, π) of the snapshots, 1..=100000; default 18
//! # vtk = "unwrap"           # VTK snapshot_<step>.vtp at the snapshot strains and the end: "unwrap" | "cut"; default none
//! ```

use crate::options::{
    CrosslinkKind, Liquid, Material, MeshOptions, Model, SolverKind, SolverOptions,
};
use crate::stage::{BcSet, MacroSpec, Stage};
use crate::Config;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The thesis code's bulk modulus, the default of the penalty liquid (units of EA/L): the
/// liquid crate's [`THESIS_BULK_MODULUS`](mikado_liquid::THESIS_BULK_MODULUS).
pub const DEFAULT_BULK_MODULUS: f64 = mikado_liquid::THESIS_BULK_MODULUS;
/// Default filament diameter `D` in units of `L` (actin, 7 nm, with `L` = 10 µm), the liquid
/// crate's.
pub use mikado_liquid::DEFAULT_DIAMETER;

/// The bending lengths `l_b/L` inside which [`Scene::warnings`] is silent. Below 1e-5 lie no
/// biopolymer networks (actin's `l_b ≈ 1 nm` with filaments of 1–100 µm gives 1e-3 to 1e-5) and
/// the stiffness ratio `EA L²/EI > 1e10` strains the solve; above 2.5e-2 a solid rod
/// (`l_b = D/4`) would be thicker than `L/10`, beyond the slender Euler–Bernoulli beams of the
/// model (thesis §3.1).
pub const BENDING_LENGTH_RANGE: [f64; 2] = [1e-5, 2.5e-2];
/// The filament diameters `D/L` of a liquid inside which [`Scene::warnings`] is silent (0, no
/// excluded area, is silent too): actin's 7 nm over filaments of 1–100 µm is 7e-3 to 7e-5;
/// above 5e-2 the filaments are no longer slender. Separately, the area fraction
/// `f = ρ̄ D/L` (eq. 5.3) above 0.5 is warned of.
pub const DIAMETER_RANGE: [f64; 2] = [1e-5, 5e-2];
/// The bulk moduli `K` of the penalty liquid (units of `EA/L`) inside which [`Scene::warnings`]
/// is silent: below 1e2 the liquid is not much stiffer than the network's own affine moduli
/// (ρ̄/8 EA/L ≈ 1.6 at ρ̄ = 13, about 10 at ρ̄ = 80), so it no longer conserves the volume to a
/// percent; above 1e12 the penalty outweighs the filaments' bending stiffness in the tangent by
/// more than a 1e-6 residual in f64 can resolve.
pub const BULK_MODULUS_RANGE: [f64; 2] = [1e2, 1e12];

/// An error in a scene file or in overrides of it.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SceneError {
    /// The file could not be read.
    #[error("cannot read scene {path}: {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The TOML is malformed, a key is unknown, or a value has the wrong type. The message names
    /// the key (`unknown field `foo``) and its line.
    #[error("scene {origin}: {message}")]
    Parse {
        /// The file (or `<string>`).
        origin: String,
        /// The TOML parser's message.
        message: String,
    },
    /// A value is out of its allowed range.
    #[error("scene key `{key}` = {value} is out of range: allowed {allowed}")]
    OutOfRange {
        /// The key, e.g. `network.density` or `stages[0].steps`.
        key: String,
        /// The value given.
        value: String,
        /// The allowed range.
        allowed: &'static str,
    },
    /// Two keys that exclude each other were both given, or a key needs another one.
    #[error("scene keys conflict: {message}")]
    Conflict {
        /// What conflicts with what.
        message: String,
    },
    /// The network could not be generated or loaded.
    #[error("network ({origin}): {message}")]
    Network {
        /// The file, or `generated`.
        origin: String,
        /// What went wrong.
        message: String,
    },
    /// The resolved scene could not be written as TOML.
    #[error("cannot write the scene as TOML: {0}")]
    Serialize(String),
}

fn out_of_range(key: impl Into<String>, value: impl Shown, allowed: &'static str) -> SceneError {
    SceneError::OutOfRange {
        key: key.into(),
        value: value.shown(),
        allowed,
    }
}

/// A value as an out-of-range message shows it: a float in its shortest round-trip form
/// (`1e300`, not the 301 digits of its `Display`), anything else as displayed.
trait Shown {
    fn shown(&self) -> String;
}

impl Shown for f64 {
    fn shown(&self) -> String {
        format!("{self:?}")
    }
}

impl Shown for &f64 {
    fn shown(&self) -> String {
        format!("{self:?}")
    }
}

macro_rules! shown_as_displayed {
    ($($t:ty),*) => {$(
        impl Shown for $t {
            fn shown(&self) -> String {
                self.to_string()
            }
        }
    )*};
}
shown_as_displayed!(usize, u64, u32, i64, String, &str);

fn conflict(message: impl Into<String>) -> SceneError {
    SceneError::Conflict {
        message: message.into(),
    }
}

/// `[network]`: where the network comes from.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct NetworkSection {
    /// Density ρ̄ of a generated network (> 0).
    pub density: Option<f64>,
    /// Box `[lx, ly]` of a generated network, units of L (each > 0). Default `[4, 4]`. Exactly
    /// two numbers: `[4.0, 4.0, 4.0]` is an error, not cut to two.
    #[serde(rename = "box", deserialize_with = "box_of_two")]
    pub box_size: Option<[f64; 2]>,
    /// Seed of a generated network. Default 1.
    pub seed: Option<u64>,
    /// Filament length of a generated network (> 0). Default 1.
    pub length: Option<f64>,
    /// Merge distance (units of L, in (0, 0.01]): crossings closer than this along a filament
    /// (or to its end) become one crosslink when the crosslinks are built. It applies to every
    /// source: a generated network (L = `length`), a filament list (L = the mean filament length)
    /// and a network file (L = its generator's length, else the mean filament length). Default
    /// [`DEFAULT_MERGE_DISTANCE`] = 1e-4, the network library's default (which says why), for a
    /// generated network and a filament list; a network file keeps the crosslinks it stores unless
    /// this key is given, and then has them built again from its filaments.
    pub merge_distance: Option<f64>,
    /// A network JSON file (as saved by `mikado generate --out` or `mikado run`).
    pub file: Option<PathBuf>,
    /// A filament-list JSON file.
    pub filaments: Option<PathBuf>,
}

/// Reads `network.box` as exactly two numbers (serde's `[f64; 2]` would silently drop a third).
fn box_of_two<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<[f64; 2]>, D::Error> {
    let v = Vec::<f64>::deserialize(d)?;
    match v.as_slice() {
        [lx, ly] => Ok(Some([*lx, *ly])),
        _ => Err(serde::de::Error::custom(format!(
            "network.box = {v:?} has {} value(s): allowed [lx, ly], two numbers, each finite and \
             > 0 (units of L)",
            v.len()
        ))),
    }
}

/// Where a scene's network comes from, after validation.
#[derive(Clone, Debug, PartialEq)]
pub enum NetworkSource {
    /// Generated (thesis §3.1).
    Generate {
        /// ρ̄ (> 0).
        density: f64,
        /// `[lx, ly]`.
        box_size: [f64; 2],
        /// Seed.
        seed: u64,
        /// Filament length L.
        length: f64,
        /// Crossings closer than this (absolute length) are merged.
        merge_distance: f64,
    },
    /// A network JSON file.
    File {
        /// The file.
        path: PathBuf,
        /// Merge distance in units of L (see [`NetworkSection::merge_distance`]): `Some` builds
        /// the crosslinks again from the file's filaments; `None` keeps the stored ones.
        merge_distance: Option<f64>,
    },
    /// A filament-list JSON file.
    Filaments {
        /// The file.
        path: PathBuf,
        /// Merge distance in units of the list's mean filament length.
        merge_distance: f64,
    },
}

/// Default seed of a generated network.
pub const DEFAULT_SEED: u64 = 1;

/// Largest seed of a generated network a scene accepts, `i64::MAX`: a scene is written back as
/// TOML (`scene.toml` of a run), whose integers are signed 64-bit, so a larger seed could be run
/// but not written, and the run not resumed.
pub const MAX_SEED: u64 = i64::MAX as u64;

/// Default merge distance, units of L (see [`NetworkSection::merge_distance`]): the network
/// library's one default, [`mikado_network::DEFAULT_MERGE_DISTANCE`].
pub use mikado_network::DEFAULT_MERGE_DISTANCE;

impl NetworkSection {
    /// Validates the section and says where the network comes from. Relative paths are taken
    /// relative to `base` (the scene file's directory).
    pub fn source(&self, base: &Path) -> Result<NetworkSource, SceneError> {
        let generated = self.density.is_some()
            || self.box_size.is_some()
            || self.seed.is_some()
            || self.length.is_some();
        let n = usize::from(generated)
            + usize::from(self.file.is_some())
            + usize::from(self.filaments.is_some());
        if n > 1 {
            return Err(conflict(
                "network: give exactly one of `density` (with `box`, `seed`, `length`), `file`, `filaments`",
            ));
        }
        let merge = self.merge_distance.unwrap_or(DEFAULT_MERGE_DISTANCE);
        if !(merge.is_finite() && merge > 0.0 && merge <= 0.01) {
            return Err(out_of_range(
                "network.merge_distance",
                merge,
                "finite, > 0 and <= 0.01 (units of L)",
            ));
        }
        if let Some(f) = &self.file {
            return Ok(NetworkSource::File {
                path: base.join(f),
                merge_distance: self.merge_distance,
            });
        }
        if let Some(f) = &self.filaments {
            return Ok(NetworkSource::Filaments {
                path: base.join(f),
                merge_distance: merge,
            });
        }
        let density = self.density.ok_or_else(|| {
            conflict("network: `density` is required for a generated network (or give `file` or `filaments`)")
        })?;
        if !(density.is_finite() && density > 0.0) {
            return Err(out_of_range("network.density", density, "finite and > 0"));
        }
        let box_size = self.box_size.unwrap_or([4.0, 4.0]);
        for (i, v) in box_size.iter().enumerate() {
            if !(v.is_finite() && *v > 0.0) {
                return Err(out_of_range(
                    format!("network.box[{i}]"),
                    v,
                    "finite and > 0",
                ));
            }
        }
        let length = self.length.unwrap_or(1.0);
        if !(length.is_finite() && length > 0.0) {
            return Err(out_of_range("network.length", length, "finite and > 0"));
        }
        // The generator's count, N = round(ρ̄ lx ly / L²): at least one filament.
        let count = (density * box_size[0] * box_size[1] / (length * length)).round();
        if count < 1.0 {
            return Err(out_of_range(
                "network.density",
                format!(
                    "{density:?} (N = round(density lx ly / L^2) = 0 filaments in the {} x {} \
                     box)",
                    box_size[0], box_size[1]
                ),
                "large enough for N >= 1: density >= 0.5 L^2/(lx ly)",
            ));
        }
        let seed = self.seed.unwrap_or(DEFAULT_SEED);
        if seed > MAX_SEED {
            return Err(out_of_range(
                "network.seed",
                seed,
                "an integer in 0..=9223372036854775807 (a TOML integer)",
            ));
        }
        Ok(NetworkSource::Generate {
            density,
            box_size,
            seed,
            length,
            merge_distance: merge * length,
        })
    }
}

/// `[material]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MaterialSection {
    /// Bending length `l_b = √(EI/EA)` (units of L, > 0). Default 1e-3 unless `ei` is given.
    pub bending_length: Option<f64>,
    /// Stretching stiffness EA (> 0). Default 1.
    pub ea: Option<f64>,
    /// Bending stiffness EI (> 0). Excludes `bending_length`.
    pub ei: Option<f64>,
}

impl MaterialSection {
    /// The validated material.
    pub fn material(&self) -> Result<Material, SceneError> {
        let ea = self.ea.unwrap_or(1.0);
        if !(ea.is_finite() && ea > 0.0) {
            return Err(out_of_range("material.ea", ea, "finite and > 0"));
        }
        match (self.bending_length, self.ei) {
            (Some(_), Some(_)) => Err(conflict(
                "material: give either `bending_length` or `ei`, not both",
            )),
            (_, Some(ei)) => {
                if !(ei.is_finite() && ei > 0.0) {
                    return Err(out_of_range("material.ei", ei, "finite and > 0"));
                }
                Ok(Material { ea, ei })
            }
            (lb, None) => {
                let lb = lb.unwrap_or(1e-3);
                if !(lb.is_finite() && lb > 0.0) {
                    return Err(out_of_range(
                        "material.bending_length",
                        lb,
                        "finite and > 0",
                    ));
                }
                Ok(Material::from_bending_length(ea, lb))
            }
        }
    }
}

/// `[mesh]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MeshSection {
    /// Minimum elements per segment (≥ 1). Default 1.
    #[serde(default = "one")]
    pub elements_per_segment: usize,
    /// Maximum element length (> 0, units of L). Default 0.0275
    /// ([`DEFAULT_MAX_ELEMENT_FRACTION`](crate::DEFAULT_MAX_ELEMENT_FRACTION); 0.1 is the thesis's
    /// 10 elements per filament); a value at least the segment length (e.g. 100) gives one element
    /// per segment.
    #[serde(default = "default_max_element_length")]
    pub max_element_length: f64,
    /// Shortest element that subdivision may create, in bending lengths `l_b` (finite, ≥ 0; 0:
    /// no floor). Default 1: a segment shorter than `2 l_b` stays one element whatever
    /// `elements_per_segment` and `max_element_length` ask (see [`MeshOptions`]).
    #[serde(default = "default_min_element_bending_lengths")]
    pub min_element_bending_lengths: f64,
    /// Axial strain measure of the elements: `"chord"`, `"bowing"` or `"arc-length"`. Default
    /// `"arc-length"` (see [`AxialStrain`](crate::AxialStrain)).
    #[serde(default)]
    pub axial_strain: crate::AxialStrain,
    /// Grading of each segment's elements toward its crosslinks (finite, in `[0, 1)`). Default
    /// [`DEFAULT_MESH_GRADING`](crate::DEFAULT_MESH_GRADING) (see [`MeshOptions::grading`]).
    #[serde(default = "default_grading")]
    pub grading: f64,
}

fn default_grading() -> f64 {
    crate::options::DEFAULT_MESH_GRADING
}

fn default_min_element_bending_lengths() -> f64 {
    crate::options::DEFAULT_MIN_ELEMENT_BENDING_LENGTHS
}

fn default_max_element_length() -> f64 {
    crate::options::DEFAULT_MAX_ELEMENT_FRACTION
}

fn one() -> usize {
    1
}

impl Default for MeshSection {
    fn default() -> Self {
        MeshSection {
            elements_per_segment: 1,
            max_element_length: default_max_element_length(),
            min_element_bending_lengths: default_min_element_bending_lengths(),
            axial_strain: crate::AxialStrain::default(),
            grading: default_grading(),
        }
    }
}

impl MeshSection {
    /// The validated mesh options.
    pub fn options(&self) -> Result<MeshOptions, SceneError> {
        if self.elements_per_segment == 0 || self.elements_per_segment > 10_000 {
            return Err(out_of_range(
                "mesh.elements_per_segment",
                self.elements_per_segment,
                "an integer in 1..=10000",
            ));
        }
        let h = self.max_element_length;
        if !(h.is_finite() && h > 0.0) {
            return Err(out_of_range(
                "mesh.max_element_length",
                h,
                "finite and > 0 (units of L)",
            ));
        }
        let f = self.min_element_bending_lengths;
        if !(f.is_finite() && f >= 0.0) {
            return Err(out_of_range(
                "mesh.min_element_bending_lengths",
                f,
                "finite and >= 0 (bending lengths; 0: no floor)",
            ));
        }
        let a = self.grading;
        if !mikado_network::MeshOptions::valid_grading(a) {
            return Err(out_of_range(
                "mesh.grading",
                a,
                mikado_network::MeshOptions::GRADING_ALLOWED,
            ));
        }
        Ok(MeshOptions {
            elements_per_segment: self.elements_per_segment,
            max_element_length: None,
            max_element_fraction: Some(h),
            min_element_bending_lengths: f,
            axial_strain: self.axial_strain,
            grading: a,
        })
    }
}

/// One `[[stages]]` entry.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StageSection {
    /// Name. Default `stage<i>` (from 1).
    pub name: Option<String>,
    /// Number of steps (≥ 1).
    pub steps: usize,
    /// Target Γ at the stage end. Omitted: U12 held.
    pub gamma: Option<f64>,
    /// Target ε1 = ln(lx/lx0). Omitted: U1 held, unless `bc` frees it.
    pub eps1: Option<f64>,
    /// Target ε2 = ln(ly/ly0). Omitted: U2 held, unless `bc` frees it.
    pub eps2: Option<f64>,
    /// Which of U1, U2 are force-free (§4.3). Default `fixed`.
    pub bc: BcSet,
    /// U12 force-free. Default false.
    #[serde(skip_serializing_if = "is_false")]
    pub free_shear: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

impl StageSection {
    /// The stage, with range checks on the keys (consistency is checked by
    /// [`Config::validate`]).
    pub fn stage(&self, index: usize) -> Result<Stage, SceneError> {
        if self.steps == 0 || self.steps > 10_000_000 {
            return Err(out_of_range(
                format!("stages[{index}].steps"),
                self.steps,
                "an integer in 1..=10000000",
            ));
        }
        for (key, v) in [
            ("gamma", self.gamma),
            ("eps1", self.eps1),
            ("eps2", self.eps2),
        ] {
            if let Some(v) = v {
                if !v.is_finite() || v.abs() > 100.0 {
                    return Err(out_of_range(
                        format!("stages[{index}].{key}"),
                        v,
                        "finite, in [-100, 100]",
                    ));
                }
            }
        }
        let [f1, f2] = self.bc.free();
        Ok(Stage {
            name: self
                .name
                .clone()
                .unwrap_or_else(|| format!("stage{}", index + 1)),
            steps: self.steps,
            macro_dofs: [
                MacroSpec {
                    target: self.eps1,
                    free: f1,
                },
                MacroSpec {
                    target: self.eps2,
                    free: f2,
                },
                MacroSpec {
                    target: self.gamma,
                    free: self.free_shear,
                },
            ],
        })
    }
}

/// The liquid kind named in a scene or on the command line.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LiquidKind {
    /// No liquid.
    #[default]
    None,
    /// Bulk-modulus penalty (eq. 5.1–5.5).
    Penalty,
    /// Exact incompressibility.
    Incompressible,
}

impl std::str::FromStr for LiquidKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(LiquidKind::None),
            "penalty" => Ok(LiquidKind::Penalty),
            "incompressible" => Ok(LiquidKind::Incompressible),
            _ => Err(format!(
                "liquid `{s}` is not one of: none, penalty, incompressible"
            )),
        }
    }
}

/// `[liquid]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LiquidSection {
    /// Kind. Default none.
    pub kind: LiquidKind,
    /// Bulk modulus k (penalty only; units of EA/L; > 0). Default [`DEFAULT_BULK_MODULUS`].
    pub bulk_modulus: Option<f64>,
    /// Filament diameter D (units of L; ≥ 0). Default [`DEFAULT_DIAMETER`].
    pub diameter: Option<f64>,
}

impl LiquidSection {
    /// The validated liquid.
    pub fn liquid(&self) -> Result<Liquid, SceneError> {
        let d = self.diameter.unwrap_or(DEFAULT_DIAMETER);
        if self.kind != LiquidKind::None && !(d.is_finite() && (0.0..1.0).contains(&d)) {
            return Err(out_of_range(
                "liquid.diameter",
                d,
                "finite, in [0, 1) (units of L)",
            ));
        }
        match self.kind {
            LiquidKind::None => {
                if self.bulk_modulus.is_some() || self.diameter.is_some() {
                    return Err(conflict(
                        "liquid: `bulk_modulus` and `diameter` need kind = \"penalty\" or \"incompressible\"",
                    ));
                }
                Ok(Liquid::None)
            }
            LiquidKind::Penalty => {
                let k = self.bulk_modulus.unwrap_or(DEFAULT_BULK_MODULUS);
                if !(k.is_finite() && k > 0.0) {
                    return Err(out_of_range(
                        "liquid.bulk_modulus",
                        k,
                        "finite and > 0 (units of EA/L)",
                    ));
                }
                Ok(Liquid::Penalty {
                    bulk_modulus: k,
                    diameter: d,
                })
            }
            LiquidKind::Incompressible => {
                if self.bulk_modulus.is_some() {
                    return Err(conflict(
                        "liquid: `bulk_modulus` is for kind = \"penalty\"; the incompressible liquid has none",
                    ));
                }
                Ok(Liquid::Incompressible { diameter: d })
            }
        }
    }
}

/// `[solver]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SolverSection {
    /// Nonlinear solver.
    pub kind: SolverKind,
    /// Residual tolerance, in (0, 1): see `SolverOptions::tolerance`.
    pub tolerance: f64,
    /// Iterations per (sub)step, ≥ 1.
    pub max_iterations: usize,
    /// Step halvings before a failure, ≥ 0.
    pub max_step_cuts: usize,
    /// Continuations of a solve still minimising at its iteration limit, 0..=1000 (see
    /// `SolverOptions::max_continuations`).
    pub max_continuations: usize,
    /// Predictor: `tangent` (default), `secant`, `auto` or `none`.
    pub predictor: crate::options::PredictorKind,
    /// The tangent predictor's guard (see `SolverOptions::predictor_guard`). Default true.
    pub predictor_guard: bool,
    /// Linear solver: `llt` or `ldlt`; absent: the nonlinear solver's default.
    pub linear_solver: Option<crate::options::LinearSolverKind>,
    /// Newton's globalisation: `LineSearch` (default) or `TrustRegion`.
    pub globalisation: crate::options::Globalisation,
    /// Parallel assembly (bit-identical results). Default false.
    pub parallel_assembly: bool,
    /// Newton's retraction of trial points (see `SolverOptions::retraction`). Default false.
    pub retraction: bool,
    /// Smallest reduction of one line-search backtrack, in (0, 0.5] (see
    /// `SolverOptions::backtrack_floor`).
    pub backtrack_floor: f64,
    /// Newton's relaxation of the nodes inside segments (see `SolverOptions::relaxation`).
    pub relaxation: bool,
    /// Crosslink patches relaxed with the segments, 0..=10000 (see `SolverOptions::patches`).
    pub patches: usize,
    /// Which failing segments are relaxed, finite and ≥ 0 (see
    /// `SolverOptions::relaxation_threshold`).
    pub relaxation_threshold: f64,
    /// Relax trial points before the chord corrections too (see
    /// `SolverOptions::relax_before_corrections`). Default true.
    pub relax_before_corrections: bool,
    /// How much further below the tracked Levenberg shift the first retry goes, finite and ≥ 1
    /// (see `SolverOptions::shift_reach`). Default 10.
    pub shift_reach: f64,
}

impl Default for SolverSection {
    fn default() -> Self {
        let d = SolverOptions::default();
        SolverSection {
            kind: d.kind,
            tolerance: d.tolerance,
            max_iterations: d.max_iterations,
            max_step_cuts: d.max_step_cuts,
            max_continuations: d.max_continuations,
            predictor: d.predictor,
            predictor_guard: d.predictor_guard,
            linear_solver: d.linear_solver,
            globalisation: d.globalisation,
            parallel_assembly: d.parallel_assembly,
            retraction: d.retraction,
            backtrack_floor: d.backtrack_floor,
            relaxation: d.relaxation,
            patches: d.patches,
            relaxation_threshold: d.relaxation_threshold,
            relax_before_corrections: d.relax_before_corrections,
            shift_reach: d.shift_reach,
        }
    }
}

impl SolverSection {
    /// The validated solver options.
    pub fn options(&self) -> Result<SolverOptions, SceneError> {
        if !(self.tolerance.is_finite() && self.tolerance > 0.0 && self.tolerance < 1.0) {
            return Err(out_of_range(
                "solver.tolerance",
                self.tolerance,
                "in (0, 1)",
            ));
        }
        if self.max_iterations == 0 || self.max_iterations > 1_000_000 {
            return Err(out_of_range(
                "solver.max_iterations",
                self.max_iterations,
                "an integer in 1..=1000000",
            ));
        }
        if self.max_step_cuts > 60 {
            return Err(out_of_range(
                "solver.max_step_cuts",
                self.max_step_cuts,
                "an integer in 0..=60",
            ));
        }
        if self.max_continuations > 1000 {
            return Err(out_of_range(
                "solver.max_continuations",
                self.max_continuations,
                "an integer in 0..=1000",
            ));
        }
        if self.patches > 10_000 {
            return Err(out_of_range(
                "solver.patches",
                self.patches,
                "an integer in 0..=10000",
            ));
        }
        if !(self.shift_reach.is_finite() && self.shift_reach >= 1.0) {
            return Err(out_of_range(
                "solver.shift_reach",
                self.shift_reach,
                "finite and >= 1",
            ));
        }
        let t = self.relaxation_threshold;
        if !(t.is_finite() && t >= 0.0) {
            return Err(out_of_range(
                "solver.relaxation_threshold",
                t,
                "finite and >= 0",
            ));
        }
        if !(self.backtrack_floor > 0.0 && self.backtrack_floor <= 0.5) {
            return Err(out_of_range(
                "solver.backtrack_floor",
                self.backtrack_floor,
                "in (0, 0.5]",
            ));
        }
        Ok(SolverOptions {
            kind: self.kind,
            tolerance: self.tolerance,
            max_iterations: self.max_iterations,
            max_step_cuts: self.max_step_cuts,
            max_continuations: self.max_continuations,
            predictor: self.predictor,
            predictor_guard: self.predictor_guard,
            linear_solver: self.linear_solver,
            globalisation: self.globalisation,
            parallel_assembly: self.parallel_assembly,
            retraction: self.retraction,
            backtrack_floor: self.backtrack_floor,
            relaxation: self.relaxation,
            patches: self.patches,
            relaxation_threshold: self.relaxation_threshold,
            relax_before_corrections: self.relax_before_corrections,
            shift_reach: self.shift_reach,
        })
    }
}

/// `[outputs]`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct OutputsSection {
    /// Output directory. Default `out`.
    pub directory: PathBuf,
    /// Γ values at which a snapshot is written: `orientation_<step>.csv` and
    /// `orientation_<step>.json` of the converged step nearest each value (see
    /// [`crate::post`]). Γ = 0 is the state before shear (the reference, or the end of a
    /// pre-strain).
    pub snapshot_strains: Vec<f64>,
    /// Number of orientation bins over [0, π) of the snapshots, 1 to 100 000. Default 18
    /// (10° each).
    pub orientation_bins: usize,
    /// VTK snapshots `snapshot_<step>.vtp` at the snapshot strains' steps and at the end, with
    /// periodic images unwrapped or cut at the box edge ([`crate::vtk`]); absent (the default):
    /// none.
    pub vtk: Option<crate::vtk::PeriodicImages>,
}

/// Default of `outputs.orientation_bins` (10° bins).
pub const DEFAULT_ORIENTATION_BINS: usize = 18;

impl Default for OutputsSection {
    fn default() -> Self {
        OutputsSection {
            directory: PathBuf::from("out"),
            snapshot_strains: Vec::new(),
            orientation_bins: DEFAULT_ORIENTATION_BINS,
            vtk: None,
        }
    }
}

/// A whole scene file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scene {
    /// Boundary model. Default rve.
    #[serde(default)]
    pub model: Model,
    /// Crosslink kind. Default rigid.
    #[serde(default)]
    pub crosslinks: CrosslinkKind,
    /// The network.
    pub network: NetworkSection,
    /// The material.
    #[serde(default)]
    pub material: MaterialSection,
    /// The mesh.
    #[serde(default)]
    pub mesh: MeshSection,
    /// The liquid.
    #[serde(default)]
    pub liquid: LiquidSection,
    /// The solver.
    #[serde(default)]
    pub solver: SolverSection,
    /// The outputs.
    #[serde(default)]
    pub outputs: OutputsSection,
    /// The loading stages (at least one).
    pub stages: Vec<StageSection>,
}

/// Command-line style overrides of a scene (the flags of `mikado run`). `None` leaves the scene's
/// value.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Overrides {
    /// `--filaments FILE`: load the network from a filament list (replaces the scene's network).
    pub filaments: Option<PathBuf>,
    /// `--density`: generate the network with this density (replaces a file network).
    pub density: Option<f64>,
    /// `--box LX[,LY]`.
    pub box_size: Option<[f64; 2]>,
    /// `--seed`.
    pub seed: Option<u64>,
    /// `--model`.
    pub model: Option<Model>,
    /// `--crosslinks`.
    pub crosslinks: Option<CrosslinkKind>,
    /// `--bending-length` (replaces `ei` if the scene gives one; `ea` is kept).
    pub bending_length: Option<f64>,
    /// `--elements-per-segment`.
    pub elements_per_segment: Option<usize>,
    /// `--max-element-length` (units of L).
    pub max_element_length: Option<f64>,
    /// `--gamma-max`: the target Γ of the last stage.
    pub gamma_max: Option<f64>,
    /// `--steps`: the steps of the last stage.
    pub steps: Option<usize>,
    /// `--solver`.
    pub solver: Option<SolverKind>,
    /// `--liquid`.
    pub liquid: Option<LiquidKind>,
    /// `--bulk-modulus K` (units of EA/L).
    pub bulk_modulus: Option<f64>,
    /// `--diameter D` (units of L).
    pub diameter: Option<f64>,
    /// `--bc`: the §4.3 set of the last stage.
    pub bc: Option<BcSet>,
    /// `--merge-distance` (units of L): replaces `network.merge_distance`, for any network source.
    pub merge_distance: Option<f64>,
    /// `--axial-strain`: replaces `mesh.axial_strain`.
    pub axial_strain: Option<crate::AxialStrain>,
    /// `--mesh-grading`: replaces `mesh.grading`.
    pub mesh_grading: Option<f64>,
    /// `--predictor`: replaces `solver.predictor`.
    pub predictor: Option<crate::options::PredictorKind>,
}

impl NetworkSource {
    /// Generates or loads the network. A `file` may hold a network JSON (as written by
    /// [`Network::to_json`](mikado_network::Network::to_json)) or a whole network document
    /// (`{"network": …, "mesh": …}`, as written by `mikado generate --out`). Crossings closer
    /// than the merge distance are merged when the crosslinks are built, whatever the source.
    pub fn load(&self) -> Result<mikado_network::Network, SceneError> {
        use mikado_network::{
            DegeneracyPolicy, FilamentCount, FilamentList, GeneratorOptions, Network,
            NetworkBuilder, NetworkDocument,
        };
        let mean = |lengths: &mut dyn Iterator<Item = f64>| {
            let (sum, n) = lengths.fold((0.0, 0usize), |(s, n), l| (s + l, n + 1));
            if n > 0 {
                sum / n as f64
            } else {
                1.0
            }
        };
        let read = |p: &Path| {
            std::fs::read_to_string(p).map_err(|e| SceneError::Network {
                origin: p.display().to_string(),
                message: e.to_string(),
            })
        };
        let fail = |p: &Path, e: &dyn std::fmt::Display| SceneError::Network {
            origin: p.display().to_string(),
            message: e.to_string(),
        };
        match self {
            NetworkSource::Generate {
                density,
                box_size,
                seed,
                length,
                merge_distance,
            } => Network::generate(&GeneratorOptions {
                box_size: *box_size,
                count: FilamentCount::Density(*density),
                length: *length,
                seed: *seed,
                degeneracy: mikado_network::DegeneracyPolicy {
                    coincidence_tolerance: *merge_distance,
                    ..mikado_network::DegeneracyPolicy::default()
                },
                ..GeneratorOptions::default()
            })
            .map_err(|e| SceneError::Network {
                origin: "generated".into(),
                message: match e {
                    mikado_network::NetworkError::FilamentTooLong { length, .. } => format!(
                        "network.box = [{}, {}] (--box) is too small for filaments of length \
                         {length}: min(lx, ly) must be at least 2 L = {}, so that no pair of \
                         filaments crosses twice through the periodic images; enlarge \
                         network.box (--box) or shorten network.length",
                        box_size[0],
                        box_size[1],
                        2.0 * length
                    ),
                    other => other.to_string(),
                },
            }),
            NetworkSource::File {
                path: p,
                merge_distance,
            } => {
                let text = read(p)?;
                let net = match Network::from_json(&text) {
                    Ok(n) => n,
                    Err(first) => match serde_json::from_str::<NetworkDocument>(&text) {
                        Ok(doc) => {
                            doc.network.check().map_err(|e| fail(p, &e))?;
                            doc.network
                        }
                        Err(_) => return Err(fail(p, &first)),
                    },
                };
                let Some(m) = merge_distance else {
                    return Ok(net);
                };
                let length = match &net.generator {
                    Some(g) => g.length,
                    None => mean(&mut net.filaments.iter().map(|f| f.length)),
                };
                net.with_degeneracy(DegeneracyPolicy {
                    coincidence_tolerance: m * length,
                    ..net.degeneracy
                })
                .map_err(|e| fail(p, &e))
            }
            NetworkSource::Filaments {
                path: p,
                merge_distance,
            } => {
                let list = FilamentList::from_json(&read(p)?).map_err(|e| fail(p, &e))?;
                let length = mean(&mut list.filaments.iter().map(|f| f.length));
                let list_box = list.box_size;
                NetworkBuilder::new(list.box_size)
                    .filaments(list.filaments)
                    .degeneracy(DegeneracyPolicy {
                        coincidence_tolerance: merge_distance * length,
                        ..DegeneracyPolicy::default()
                    })
                    .build()
                    .map_err(|e| match e {
                        mikado_network::NetworkError::FilamentTooLong { field, length, .. } => {
                            fail(
                                p,
                                &format!(
                                    "{field} = {length} is longer than half the list's box \
                                     {:?}: the box must be at least 2 L wide and high, so that \
                                     no pair of filaments crosses twice through the periodic \
                                     images; enlarge the list's \"box\"",
                                    list_box
                                ),
                            )
                        }
                        other => fail(p, &other),
                    })
            }
        }
    }
}

/// A TOML error with the key and the parser's message (which carries the allowed values) on the
/// first line, then the line and column, then the offending source line with carets:
///
/// ```text
/// network.density: invalid type: string "x", expected f64 (line 3, column 11)
///   |
/// 3 | density = "x"
///   |           ^^^
/// ```
fn toml_message(e: &toml::de::Error, text: &str) -> String {
    let msg = e.message().trim_end();
    let Some(span) = e.span() else {
        return msg.to_string();
    };
    // A missing top-level table or key (`network`, `stages`) comes with an empty span at the
    // start of the text: name the scene's top level, not the table that happens to open it.
    if span.is_empty() && span.start == 0 && msg.starts_with("missing field") {
        return format!("the scene's top level: {msg}");
    }
    let start = span.start.min(text.len());
    let line_start = text[..start].rfind('\n').map_or(0, |i| i + 1);
    let line_end = text[start..].find('\n').map_or(text.len(), |i| start + i);
    let line_no = text[..start].matches('\n').count() + 1;
    let column = text[line_start..start].chars().count() + 1;
    let source = text[line_start..line_end].trim_end_matches('\r');
    let width = text[start..span.end.min(line_end).max(start)]
        .chars()
        .count()
        .max(1);
    let key = toml_key_at(&text[..line_start], source);
    let head = match key {
        Some(k) => format!("{k}: {msg}"),
        None => msg.to_string(),
    };
    let gutter = " ".repeat(line_no.to_string().len());
    format!(
        "{head} (line {line_no}, column {column})\n{gutter} |\n{line_no} | {source}\n{gutter} | {}{}",
        " ".repeat(column - 1),
        "^".repeat(width)
    )
}

/// The dotted key of the TOML line `line` (`network.density`, `stages[1].steps`), from the last
/// table header in `before` (the text above it); for a header line, the table itself.
fn toml_key_at(before: &str, line: &str) -> Option<String> {
    let header = |l: &str| -> Option<(String, bool)> {
        let l = l.trim();
        if let Some(name) = l.strip_prefix("[[").and_then(|r| r.split("]]").next()) {
            Some((name.trim().to_string(), true))
        } else {
            l.strip_prefix('[')
                .and_then(|r| r.split(']').next())
                .map(|name| (name.trim().to_string(), false))
        }
    };
    // The table around `line`, with the index of an array-of-tables entry.
    let table = |extra: Option<(String, bool)>| -> Option<String> {
        let mut current: Option<(String, bool)> = None;
        let mut counts = std::collections::HashMap::<String, usize>::new();
        for h in before.lines().filter_map(header).chain(extra) {
            if h.1 {
                *counts.entry(h.0.clone()).or_default() += 1;
            }
            current = Some(h);
        }
        current.map(|(name, array)| {
            if array {
                format!("{name}[{}]", counts[&name] - 1)
            } else {
                name
            }
        })
    };
    if let Some(h) = header(line) {
        return table(Some(h));
    }
    let (key, _) = line.split_once('=')?;
    let key = key.trim().trim_matches('"');
    if key.is_empty() || key.starts_with('#') {
        return None;
    }
    Some(match table(None) {
        Some(t) => format!("{t}.{key}"),
        None => key.to_string(),
    })
}

impl Scene {
    /// The built-in example of `mikado run`: simple shear of an RVE at ρ̄ = 13 in a 4L × 4L box,
    /// `l_b/L = 1e-3`, fixed box (`U1 = U2 = 0`), Γ from 0 to 0.5 in 50 steps, seed 1, rigid
    /// crosslinks, the default mesh (graded 0.5, the element count of 0.0275 L), Newton.
    pub fn builtin_example() -> Scene {
        Scene {
            model: Model::Rve,
            crosslinks: CrosslinkKind::Rigid,
            network: NetworkSection {
                density: Some(13.0),
                box_size: Some([4.0, 4.0]),
                seed: Some(DEFAULT_SEED),
                length: Some(1.0),
                merge_distance: None,
                file: None,
                filaments: None,
            },
            material: MaterialSection {
                bending_length: Some(1e-3),
                ea: Some(1.0),
                ei: None,
            },
            mesh: MeshSection::default(),
            liquid: LiquidSection::default(),
            solver: SolverSection::default(),
            outputs: OutputsSection::default(),
            stages: vec![StageSection {
                name: Some("shear".into()),
                steps: 50,
                gamma: Some(0.5),
                eps1: None,
                eps2: None,
                bc: BcSet::Fixed,
                free_shear: false,
            }],
        }
    }

    /// Parses a scene from TOML text. `origin` names the text in errors.
    pub fn from_toml_str(text: &str, origin: &str) -> Result<Scene, SceneError> {
        toml::from_str(text).map_err(|e| SceneError::Parse {
            origin: origin.to_string(),
            message: toml_message(&e, text),
        })
    }

    /// Reads and parses a scene file (not yet validated: see [`Scene::config`]).
    pub fn from_file(path: &Path) -> Result<Scene, SceneError> {
        let text = std::fs::read_to_string(path).map_err(|source| SceneError::Io {
            path: path.to_path_buf(),
            source,
        })?;
        Scene::from_toml_str(&text, &path.display().to_string())
    }

    /// The scene as TOML (every key written, so that the file is the resolved scene).
    pub fn to_toml(&self) -> Result<String, SceneError> {
        toml::to_string(self).map_err(|e| SceneError::Serialize(e.to_string()))
    }

    /// The scene with its defaults written out: the material as `ea` and `bending_length` or
    /// `ei`, the generated network with box, seed and length, every stage named; relative
    /// network paths made relative to `base` joined. Fails on the same input as
    /// [`Scene::config`].
    pub fn resolved(&self, base: &Path) -> Result<Scene, SceneError> {
        let mut s = self.clone();
        s.network = match self.network.source(base)? {
            NetworkSource::Generate {
                density,
                box_size,
                seed,
                length,
                merge_distance,
            } => NetworkSection {
                density: Some(density),
                box_size: Some(box_size),
                seed: Some(seed),
                length: Some(length),
                merge_distance: Some(merge_distance / length),
                file: None,
                filaments: None,
            },
            NetworkSource::File {
                path,
                merge_distance,
            } => NetworkSection {
                file: Some(path),
                merge_distance,
                ..NetworkSection::default()
            },
            NetworkSource::Filaments {
                path,
                merge_distance,
            } => NetworkSection {
                filaments: Some(path),
                merge_distance: Some(merge_distance),
                ..NetworkSection::default()
            },
        };
        let m = self.material.material()?;
        s.material = if self.material.ei.is_some() {
            MaterialSection {
                bending_length: None,
                ea: Some(m.ea),
                ei: Some(m.ei),
            }
        } else {
            MaterialSection {
                bending_length: Some(self.material.bending_length.unwrap_or(1e-3)),
                ea: Some(m.ea),
                ei: None,
            }
        };
        let liquid = self.liquid.liquid()?;
        s.liquid = match liquid {
            Liquid::None => LiquidSection::default(),
            Liquid::Penalty {
                bulk_modulus,
                diameter,
            } => LiquidSection {
                kind: LiquidKind::Penalty,
                bulk_modulus: Some(bulk_modulus),
                diameter: Some(diameter),
            },
            Liquid::Incompressible { diameter } => LiquidSection {
                kind: LiquidKind::Incompressible,
                bulk_modulus: None,
                diameter: Some(diameter),
            },
        };
        for (i, st) in s.stages.iter_mut().enumerate() {
            if st.name.is_none() {
                st.name = Some(format!("stage{}", i + 1));
            }
        }
        s.config()?;
        Ok(s)
    }

    /// Warnings about values that are allowed but physically doubtful: a bending length, a
    /// filament diameter or a bulk modulus outside [`BENDING_LENGTH_RANGE`], [`DIAMETER_RANGE`]
    /// or [`BULK_MODULUS_RANGE`], a liquid area fraction `ρ̄ D/L` above 0.5, and a stage whose
    /// prescribed `eps1`/`eps2` shrinks a generated network's box below the filament length.
    /// Each names its key and value. Values that [`Scene::config`] rejects give no warning.
    pub fn warnings(&self) -> Vec<String> {
        let mut w = Vec::new();
        let (length, generated) = match self.network.source(Path::new("")) {
            Ok(NetworkSource::Generate {
                length,
                box_size,
                density,
                ..
            }) => (length, Some((box_size, density))),
            _ => (1.0, None),
        };
        if let Ok(m) = self.material.material() {
            let lb = (m.ei / m.ea).sqrt() / length;
            let [lo, hi] = BENDING_LENGTH_RANGE;
            if !(lo..=hi).contains(&lb) {
                let key = if self.material.ei.is_some() {
                    "material.ei (l_b = sqrt(ei/ea))"
                } else {
                    "material.bending_length"
                };
                w.push(format!(
                    "{key}: l_b = {lb:e} L is outside the physical range [{lo:e}, {hi:e}] L of \
                     slender biopolymer filaments"
                ));
            }
        }
        if let Ok(liquid) = self.liquid.liquid() {
            let d = match liquid {
                Liquid::None => None,
                Liquid::Penalty {
                    bulk_modulus,
                    diameter,
                } => {
                    let [lo, hi] = BULK_MODULUS_RANGE;
                    if !(lo..=hi).contains(&bulk_modulus) {
                        w.push(format!(
                            "liquid.bulk_modulus = {bulk_modulus:e} EA/L is outside [{lo:e}, \
                             {hi:e}]: softer does not conserve the volume, stiffer cannot be \
                             resolved in f64"
                        ));
                    }
                    Some(diameter)
                }
                Liquid::Incompressible { diameter } => Some(diameter),
            };
            if let Some(d) = d.filter(|&d| d > 0.0) {
                let [lo, hi] = DIAMETER_RANGE;
                if !(lo..=hi).contains(&d) {
                    w.push(format!(
                        "liquid.diameter = {d:e} L is outside the physical range [{lo:e}, \
                         {hi:e}] L of slender biopolymer filaments"
                    ));
                }
                if let Some((_, density)) = generated {
                    let f = density * d;
                    if f > 0.5 {
                        w.push(format!(
                            "liquid.diameter = {d:e} L at density {density} covers a fraction \
                             f = density D/L = {f:.3} of the box (eq. 5.3), more than 0.5"
                        ));
                    }
                }
            }
        }
        if let Some((box_size, _)) = generated {
            for (i, st) in self.stages.iter().enumerate() {
                for (axis, eps) in [(0, st.eps1), (1, st.eps2)] {
                    let Some(eps) = eps.filter(|e| e.is_finite()) else {
                        continue;
                    };
                    let l = box_size[axis] * eps.exp();
                    if l < length {
                        w.push(format!(
                            "stages[{i}].eps{} = {eps} shrinks the box to {} = {l:.4} L, below \
                             the filament length {length} L",
                            axis + 1,
                            ["lx", "ly"][axis]
                        ));
                    }
                }
            }
        }
        w
    }

    /// Validates every section and returns the simulation configuration (everything but the
    /// network). Consistency across options (a DOF both prescribed and free, a unit cell with a
    /// free DOF, …) is checked too, through [`Config::validate`], and reported as
    /// [`SceneError::Conflict`] naming the stage.
    pub fn config(&self) -> Result<Config, SceneError> {
        if self.stages.is_empty() {
            return Err(conflict("scene: at least one [[stages]] entry is required"));
        }
        let stages = self
            .stages
            .iter()
            .enumerate()
            .map(|(i, s)| s.stage(i))
            .collect::<Result<Vec<_>, _>>()?;
        for v in &self.outputs.snapshot_strains {
            if !v.is_finite() {
                return Err(out_of_range("outputs.snapshot_strains", v, "finite values"));
            }
        }
        if !(1..=100_000).contains(&self.outputs.orientation_bins) {
            return Err(out_of_range(
                "outputs.orientation_bins",
                self.outputs.orientation_bins,
                "an integer from 1 to 100000",
            ));
        }
        let config = Config {
            model: self.model,
            crosslinks: self.crosslinks,
            material: self.material.material()?,
            mesh: self.mesh.options()?,
            stages,
            liquid: self.liquid.liquid()?,
            solver: self.solver.options()?,
        };
        config.validate().map_err(|e| conflict(e.to_string()))?;
        Ok(config)
    }

    /// Applies command-line overrides (see [`Overrides`] for what each one replaces). Conflicts
    /// (e.g. `--bulk-modulus` without a penalty liquid) are errors; ranges are checked later by
    /// [`Scene::config`].
    pub fn apply(&mut self, o: &Overrides) -> Result<(), SceneError> {
        if o.filaments.is_some()
            && (o.density.is_some() || o.box_size.is_some() || o.seed.is_some())
        {
            return Err(conflict(
                "--filaments loads a network: it excludes --density, --box and --seed",
            ));
        }
        if let Some(f) = &o.filaments {
            self.network = NetworkSection {
                filaments: Some(f.clone()),
                ..NetworkSection::default()
            };
        }
        if o.density.is_some() || o.box_size.is_some() || o.seed.is_some() {
            if self.network.file.is_some() || self.network.filaments.is_some() {
                // Switch to a generated network; unspecified fields take the defaults.
                self.network = NetworkSection::default();
            }
            if let Some(d) = o.density {
                self.network.density = Some(d);
            }
            if let Some(b) = o.box_size {
                self.network.box_size = Some(b);
            }
            if let Some(s) = o.seed {
                self.network.seed = Some(s);
            }
            if self.network.density.is_none() {
                return Err(conflict(
                    "--box/--seed generate a network: the scene or --density must give its density",
                ));
            }
        }
        if let Some(m) = o.merge_distance {
            self.network.merge_distance = Some(m);
        }
        if let Some(m) = o.model {
            self.model = m;
        }
        if let Some(c) = o.crosslinks {
            self.crosslinks = c;
        }
        if let Some(lb) = o.bending_length {
            self.material.bending_length = Some(lb);
            self.material.ei = None;
        }
        if let Some(n) = o.elements_per_segment {
            self.mesh.elements_per_segment = n;
        }
        if let Some(h) = o.max_element_length {
            self.mesh.max_element_length = h;
        }
        if let Some(a) = o.axial_strain {
            self.mesh.axial_strain = a;
        }
        if let Some(a) = o.mesh_grading {
            self.mesh.grading = a;
        }
        if let Some(k) = o.solver {
            self.solver.kind = k;
        }
        if let Some(p) = o.predictor {
            self.solver.predictor = p;
        }
        if let Some(kind) = o.liquid {
            if kind != self.liquid.kind {
                self.liquid = LiquidSection {
                    kind,
                    bulk_modulus: None,
                    diameter: None,
                };
            }
        }
        if let Some(k) = o.bulk_modulus {
            if self.liquid.kind != LiquidKind::Penalty {
                return Err(conflict("--bulk-modulus needs --liquid penalty"));
            }
            self.liquid.bulk_modulus = Some(k);
        }
        if let Some(d) = o.diameter {
            if self.liquid.kind == LiquidKind::None {
                return Err(conflict(
                    "--diameter needs --liquid penalty or incompressible",
                ));
            }
            self.liquid.diameter = Some(d);
        }
        if o.gamma_max.is_some() || o.steps.is_some() || o.bc.is_some() {
            let last = self.stages.last_mut().ok_or_else(|| {
                conflict("--gamma-max/--steps/--bc act on the last stage, and the scene has none")
            })?;
            if let Some(g) = o.gamma_max {
                last.gamma = Some(g);
            }
            if let Some(n) = o.steps {
                last.steps = n;
            }
            if let Some(bc) = o.bc {
                last.bc = bc;
            }
        }
        Ok(())
    }
}
