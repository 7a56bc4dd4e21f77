//! `mikado figure ID [--quick] [--out DIR] [--threads N] [--force] [--png] [--runs-from DIR]`: the
//! ensemble behind one figure of the thesis (chapters 4–6), and the figure drawn from it.
//!
//! `ID` is one of [`IDS`]. Each figure has a scene file `scenes/figures/fig_<a>_<b>.toml`
//! (compiled into the binary) holding everything its curves share; it is an ordinary scene, and
//! `mikado run scenes/figures/fig_4_2.toml` runs the figure's first curve with seed 1. Each
//! curve of the figure is a *variant* of that scene that changes only what the figure compares
//! (the boundary model, the density, the §4.3 boundary conditions, the liquid, the pre-strain
//! stage, tension or compression), listed in the scene's header and in [`figures`].
//!
//! Every variant runs as an ensemble of seeds (`mikado run --seeds 1..R`, [`crate::ensemble`])
//! into `DIR/runs/<variant>/`, with its `seed_<s>/` directories and `ensemble.csv`; the figure
//! is drawn from the ensembles' files with the panels of `mikado plot` ([`crate::plot::panel`]):
//! the mean over the seeds with a band of ± one standard error.
//!
//! * `--quick`: fewer seeds, smaller boxes and fewer steps (by density, the same for every
//!   figure: [`QUICK`], and written in each scene's header), so that every figure takes under 2
//!   minutes with a release build on two cores;
//! * without it, the thesis's parameters where two cores allow (10 realisations in chapters 4
//!   and 5, 40 in chapter 6, box 4L × 4L, l_b/L = 1e-3); what is reduced is in the scene header.
//! * `--runs-from DIR`: a curve whose complete ensemble is already in `DIR/runs/<curve>/` (an
//!   earlier figure's output) is drawn from there instead of being run again, when that
//!   ensemble's `scene.toml` is this curve's scene (the output directory aside), over the same
//!   seeds, and its marker says it ended (`finished`, or `failed` with its failed seeds reported
//!   as this figure's). Figures 6.1, 6.2 and 6.4 draw the same six ensembles, so
//!   `mikado figure 6.1 --out F && mikado figure 6.2 --runs-from F` runs them once. Every other
//!   curve is run into this figure's own `runs/`; the figure's JSON line lists the reused curves
//!   in `reused`.
//!
//! # Output
//! `DIR` (default `out/figure_<a>_<b>`, `_quick` appended with `--quick`) gets
//! `figure_<a>_<b>.svg` (and `.png` at 300 dpi with `--png`) and `figure_<a>_<b>.csv`, with columns
//! `panel,curve,quantity,x_name,x,mean,se,n`: one row per drawn point (`panel` from 1, `curve`
//! the variant, `quantity` the curve.csv column or `<column>@<snapshot Γ>` of an orientation
//! snapshot, `x` the abscissa's mean, `mean` and `se` the ordinate's mean and standard error over
//! the `n` seeds; `se` is empty for `n < 2`). A used `DIR` is refused unless `--force`.
//! On stdout, each ensemble's JSON line (as `mikado run --seeds` prints it), then the figure's:
//! `{"figure", "svg", "csv", "png", "seconds", "failed_seeds", "reused"}` (`png` is `null` without
//! `--png`). A seed
//! that fails is reported on stderr and in `failed_seeds`, and keeps its converged steps in the
//! mean (as `n` shows); the figure is still drawn, and the command then exits with status 1.

use crate::plot::panel::{Corner, Label, Line, Panel, Panels, Series};
use crate::plot::{Format, Table, PALETTE};
use crate::progress::Log;
use crate::run::BoxError;
use crate::CliResult;
use mikado::scene::StageSection;
use mikado::{BcSet, Model, Scene};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// The figures `mikado figure` draws, by their number in the thesis.
pub const IDS: [&str; 10] = [
    "4.2", "4.4", "4.5", "5.1", "5.2", "5.3", "6.1", "6.2", "6.3", "6.4",
];

/// Arguments of `mikado figure`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// The thesis figure: 4.2, 4.4, 4.5, 5.1, 5.2, 5.3, 6.1, 6.2, 6.3 or 6.4.
    #[arg(value_name = "ID", value_parser = parse_id)]
    pub id: &'static str,
    /// Fewer seeds, smaller boxes, fewer steps: every figure in under 2 minutes (release build,
    /// two cores). What is reduced is written in the figure's scene file.
    #[arg(long)]
    pub quick: bool,
    /// Output directory [default: out/figure_<a>_<b>, with _quick appended for --quick].
    #[arg(long, value_name = "DIR", allow_hyphen_values = true)]
    pub out: Option<PathBuf>,
    /// Seeds run at once, at most 1024 [default, or 0: the available cores].
    #[arg(long, value_name = "N", value_parser = crate::args::parse_threads, allow_hyphen_values = true)]
    pub threads: Option<usize>,
    /// Run into a directory that holds an earlier figure's files (they are removed first).
    #[arg(long)]
    pub force: bool,
    /// No per-step lines (warnings and errors are still printed).
    #[arg(long)]
    pub quiet: bool,
    /// Also write the figure as a PNG (300 dpi) beside the SVG.
    #[arg(long)]
    pub png: bool,
    /// For tests: two seeds, box 2L, three steps per stage, strains cut to 30 %.
    #[arg(long, hide = true, conflicts_with = "quick")]
    pub tiny: bool,
    /// Take each curve's ensemble from DIR/runs/<curve>/ (the output of an earlier `mikado
    /// figure`, e.g. 6.1 for 6.2 and 6.4, which draw the same ensembles) where it holds a
    /// complete ensemble of this curve's scene and seeds; the other curves are run as usual.
    #[arg(long, value_name = "DIR", allow_hyphen_values = true)]
    pub runs_from: Option<PathBuf>,
}

/// Parses a figure id, naming the allowed ones otherwise.
fn parse_id(s: &str) -> Result<&'static str, String> {
    IDS.iter()
        .find(|&&id| id == s.trim())
        .copied()
        .ok_or_else(|| {
            format!(
                "figure `{s}` is not one of the thesis figures mikado draws: {}",
                IDS.join(", ")
            )
        })
}

/// How large an ensemble runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) enum Size {
    /// The thesis's parameters where two cores allow.
    Full,
    /// Under 2 minutes per figure.
    Quick,
    /// For tests.
    Tiny,
}

/// One density's reduction for `--quick`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Reduction {
    /// Seeds 1..=seeds.
    pub seeds: u64,
    /// Box side, units of L.
    pub box_side: f64,
    /// Steps of each stage divided by this (at least 1 step).
    pub step_divisor: usize,
}

/// One curve of a figure: a change of the figure's scene.
pub(crate) struct Variant {
    /// Its directory under `DIR/runs/` and its name in the figure's CSV.
    pub name: &'static str,
    /// Its legend entry.
    pub label: &'static str,
    /// The change.
    pub edit: fn(&mut Scene),
}

impl Variant {
    fn new(name: &'static str, label: &'static str, edit: fn(&mut Scene)) -> Self {
        Variant { name, label, edit }
    }
}

/// What a trace draws.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Quantity {
    /// `y` against `x`, columns of curve.csv (their `_mean`/`_se` in ensemble.csv), over the
    /// steps of the stage named `stage` (all steps if `None`).
    Curve {
        x: &'static str,
        y: &'static str,
        stage: Option<&'static str>,
    },
    /// A column of the `snapshot`-th orientation snapshot (in step order) of each seed against
    /// the bin centre φ in degrees.
    Orientation {
        snapshot: usize,
        column: &'static str,
    },
}

/// One drawn line: a quantity of a variant.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Trace {
    pub variant: usize,
    pub quantity: Quantity,
    pub dashed: bool,
    /// Name the variant in the legend (once per variant and panel).
    pub legend: bool,
    /// Draw in black instead of the variant's colour (the affine CODF).
    pub black: bool,
    /// The legend entry instead of the variant's label.
    pub name: Option<&'static str>,
}

/// An extra line computed from theory, not from the runs.
#[derive(Clone, Copy, Debug)]
pub(crate) enum Theory {
    /// The affine normal stress of eq. 5.6, `σ̄2 − σ̄1` of straight isotropic filaments that carry
    /// tension only, at the density of `variant`, over Γ in [0, Γ of its last stage].
    AffineNormalStress { variant: usize },
    /// `ε1 = −ε2` (an incompressible cell without network), over the ε2 of the variants.
    VolumeConserving,
}

/// One panel of a figure.
pub(crate) struct PanelDef {
    pub caption: Option<&'static str>,
    pub x_desc: Label,
    pub y_desc: Label,
    pub traces: Vec<Trace>,
    pub styles: Vec<(Label, bool)>,
    pub theory: Option<Theory>,
    /// Mark the principal directions of this snapshot (the first seed of variant 0).
    pub principal_of_snapshot: Option<usize>,
    pub legend_at: Corner,
}

/// A thesis figure.
pub(crate) struct Figure {
    pub id: &'static str,
    /// The scene file (`scene_file!`).
    pub scene: SceneFile,
    pub variants: Vec<Variant>,
    /// Seeds of the full figure.
    pub full_seeds: u64,
    pub panels: Vec<PanelDef>,
}

/// A scene file of `scenes/figures/`, compiled in.
#[derive(Clone, Copy)]
pub(crate) struct SceneFile {
    /// The file's text.
    pub text: &'static str,
    /// The file's path in the repository.
    pub path: &'static str,
}

/// The [`SceneFile`] `scenes/figures/<stem>.toml`: its path written once, for the text and the
/// path alike.
macro_rules! scene_file {
    ($stem:literal) => {
        SceneFile {
            text: include_str!(concat!("../../../scenes/figures/", $stem, ".toml")),
            path: concat!("scenes/figures/", $stem, ".toml"),
        }
    };
}

impl Figure {
    /// The scene file parsed.
    pub fn base_scene(&self) -> Result<Scene, BoxError> {
        Ok(Scene::from_toml_str(self.scene.text, self.scene.path)?)
    }

    /// The scene of variant `v` at `size`, resolved and validated.
    pub fn variant_scene(&self, v: usize, size: Size) -> Result<Scene, BoxError> {
        let mut scene = self.base_scene()?;
        (self.variants[v].edit)(&mut scene);
        let density = scene.network.density.unwrap_or(13.0);
        let r = match size {
            Size::Full => None,
            Size::Quick => Some(QUICK[usize::from(density >= 20.0)]),
            Size::Tiny => Some(Reduction {
                seeds: 2,
                box_side: 2.0,
                step_divisor: usize::MAX,
            }),
        };
        if let Some(r) = r {
            scene.network.box_size = Some([r.box_side, r.box_side]);
            for st in &mut scene.stages {
                st.steps = (st.steps / r.step_divisor).max(if size == Size::Tiny { 3 } else { 1 });
            }
        }
        if size == Size::Tiny {
            for st in &mut scene.stages {
                st.gamma = st.gamma.map(|g| 0.3 * g);
                st.eps1 = st.eps1.map(|e| 0.3 * e);
                st.eps2 = st.eps2.map(|e| 0.3 * e);
            }
        }
        let resolved = scene.resolved(Path::new(""))?;
        resolved.config()?;
        Ok(resolved)
    }

    /// The seeds of variant `v` at `size`.
    pub fn seeds(&self, v: usize, size: Size) -> Result<u64, BoxError> {
        Ok(match size {
            Size::Full => self.full_seeds,
            Size::Tiny => 2,
            Size::Quick => {
                let mut scene = self.base_scene()?;
                (self.variants[v].edit)(&mut scene);
                let dense = scene.network.density.unwrap_or(13.0) >= 20.0;
                QUICK[usize::from(dense)].seeds
            }
        })
    }

    /// `fig_4_2`.
    fn stem(&self) -> String {
        format!("fig_{}", self.id.replace('.', "_"))
    }
}

/// The figure `id` (one of [`IDS`]).
pub(crate) fn figure(id: &str) -> Option<Figure> {
    figures().into_iter().find(|f| f.id == id)
}

fn set_density(s: &mut Scene, rho: f64) {
    s.network.density = Some(rho);
}
fn last_bc(s: &mut Scene, bc: BcSet) {
    if let Some(st) = s.stages.last_mut() {
        st.bc = bc;
    }
}
/// Drops the pre-strain: only the last (shear) stage remains.
fn shear_only(s: &mut Scene) {
    let last: StageSection = s.stages.last().cloned().expect("a scene has a stage");
    s.stages = vec![last];
}
fn no_liquid(s: &mut Scene) {
    s.liquid = mikado::scene::LiquidSection::default();
}

const SHEAR_X: &str = "gamma";
fn gamma_label() -> Label {
    Label::plain("shear strain Γ")
}
fn tau_label() -> Label {
    Label::marked("τ̄ = τL/EA", "shear stress τL/EA")
}
fn sigma2_label() -> Label {
    Label::marked("σ̄₂ = σ₂L/EA", "normal stress σ₂L/EA")
}
fn strain_label() -> Label {
    Label::marked("ε₁ (solid), ε₂ (dashed)", "ε1 (solid), ε2 (dashed)")
}
fn phi_label() -> Label {
    Label::plain("element angle φ (degrees)")
}
fn eps_styles() -> Vec<(Label, bool)> {
    vec![
        (Label::marked("ε₁", "ε1"), false),
        (Label::marked("ε₂", "ε2"), true),
    ]
}
fn snapshot_styles() -> Vec<(Label, bool)> {
    vec![
        (Label::plain("Γ = 0.3"), false),
        (Label::plain("Γ = 0 (after pre-strain)"), true),
    ]
}

fn curve(variant: usize, y: &'static str, dashed: bool, legend: bool) -> Trace {
    Trace {
        variant,
        quantity: Quantity::Curve {
            x: SHEAR_X,
            y,
            stage: None,
        },
        dashed,
        legend,
        black: false,
        name: None,
    }
}
fn shear_curve(variant: usize, y: &'static str) -> Trace {
    Trace {
        quantity: Quantity::Curve {
            x: SHEAR_X,
            y,
            stage: Some("shear"),
        },
        ..curve(variant, y, false, true)
    }
}
fn snapshot(variant: usize, snapshot: usize, column: &'static str, legend: bool) -> Trace {
    Trace {
        variant,
        quantity: Quantity::Orientation { snapshot, column },
        dashed: snapshot == 0,
        legend,
        black: false,
        name: None,
    }
}

fn panel(x_desc: Label, y_desc: Label, traces: Vec<Trace>) -> PanelDef {
    PanelDef {
        caption: None,
        x_desc,
        y_desc,
        traces,
        styles: Vec::new(),
        theory: None,
        principal_of_snapshot: None,
        legend_at: Corner::UpperLeft,
    }
}

/// The four §4.3 boundary-condition sets as variants of a fixed-box scene.
fn bc_variants() -> Vec<Variant> {
    vec![
        Variant::new("fixed", "U1 = U2 = 0", |s| last_bc(s, BcSet::Fixed)),
        Variant::new("free", "F1 = F2 = 0", |s| last_bc(s, BcSet::Free)),
        Variant::new("free-x", "F1 = 0, U2 = 0", |s| last_bc(s, BcSet::FreeX)),
        Variant::new("free-y", "U1 = 0, F2 = 0", |s| last_bc(s, BcSet::FreeY)),
    ]
}

/// The three networks of chapter 6, at ρ̄ 13 and at ρ̄ 38: the reference (shear only, no
/// liquid), the pre-strained network without liquid and the pre-strained one in the liquid cell.
fn prestrain_variants() -> Vec<Variant> {
    fn reference(s: &mut Scene, rho: f64) {
        set_density(s, rho);
        shear_only(s);
        no_liquid(s);
    }
    fn prestrain(s: &mut Scene, rho: f64) {
        set_density(s, rho);
        no_liquid(s);
    }
    vec![
        Variant::new("reference-13", "reference, ρ̄ 13", |s| reference(s, 13.0)),
        Variant::new("prestrain-13", "pre-strain, no liquid, ρ̄ 13", |s| {
            prestrain(s, 13.0)
        }),
        Variant::new("prestrain-liquid-13", "pre-strain, liquid, ρ̄ 13", |s| {
            set_density(s, 13.0)
        }),
        Variant::new("reference-38", "reference, ρ̄ 38", |s| reference(s, 38.0)),
        Variant::new("prestrain-38", "pre-strain, no liquid, ρ̄ 38", |s| {
            prestrain(s, 38.0)
        }),
        Variant::new("prestrain-liquid-38", "pre-strain, liquid, ρ̄ 38", |s| {
            set_density(s, 38.0)
        }),
    ]
}

/// `--quick` of every figure: [`QUICK_13`] for ρ̄ < 20, [`QUICK_38`] for the denser networks.
const QUICK: [Reduction; 2] = [QUICK_13, QUICK_38];
/// `--quick` at ρ̄ 13: 4 seeds, box 3L, half the steps.
const QUICK_13: Reduction = Reduction {
    seeds: 4,
    box_side: 3.0,
    step_divisor: 2,
};
/// `--quick` at ρ̄ 38: 2 seeds, box 2L, half the steps.
const QUICK_38: Reduction = Reduction {
    seeds: 2,
    box_side: 2.0,
    step_divisor: 2,
};

/// The orientation figures 6.2 and 6.4: `column` of the three chapter-6 networks at Γ = 0
/// (dashed) and Γ = 0.3 (solid), one panel per density.
fn prestrain_orientation(column: &'static str, y_desc: Label) -> Vec<PanelDef> {
    let mut panels = Vec::new();
    for (first, caption) in [(0, "ρ̄ = 13"), (3, "ρ̄ = 38")] {
        let mut traces = Vec::new();
        for v in first..first + 3 {
            traces.push(snapshot(v, 1, column, true));
            traces.push(snapshot(v, 0, column, false));
        }
        panels.push(PanelDef {
            caption: Some(caption),
            styles: snapshot_styles(),
            principal_of_snapshot: Some(1),
            legend_at: Corner::UpperRight,
            ..panel(phi_label(), y_desc.clone(), traces)
        });
    }
    panels
}

/// Every figure of [`IDS`].
pub(crate) fn figures() -> Vec<Figure> {
    let models = || {
        vec![
            Variant::new("rve-13", "RVE, ρ̄ 13", |s| set_density(s, 13.0)),
            Variant::new("unit-cell-13", "unit cell, ρ̄ 13", |s| {
                set_density(s, 13.0);
                s.model = Model::UnitCell;
            }),
            Variant::new("rve-38", "RVE, ρ̄ 38", |s| set_density(s, 38.0)),
            Variant::new("unit-cell-38", "unit cell, ρ̄ 38", |s| {
                set_density(s, 38.0);
                s.model = Model::UnitCell;
            }),
        ]
    };
    let bcs_tau_strain = |liquid: bool| {
        let tau = panel(
            gamma_label(),
            tau_label(),
            (0..4).map(|v| curve(v, "tau", false, true)).collect(),
        );
        let mut traces = Vec::new();
        for v in 0..4 {
            traces.push(curve(v, "eps1", false, false));
            traces.push(curve(v, "eps2", true, false));
        }
        let strains = PanelDef {
            styles: eps_styles(),
            legend_at: if liquid {
                Corner::UpperLeft
            } else {
                Corner::LowerLeft
            },
            ..panel(gamma_label(), strain_label(), traces)
        };
        vec![tau, strains]
    };
    vec![
        Figure {
            id: "4.2",
            scene: scene_file!("fig_4_2"),
            variants: models(),
            full_seeds: 10,
            panels: vec![
                PanelDef {
                    caption: Some("ρ̄ = 13"),
                    ..panel(
                        gamma_label(),
                        tau_label(),
                        vec![curve(0, "tau", false, true), curve(1, "tau", false, true)],
                    )
                },
                PanelDef {
                    caption: Some("ρ̄ = 38"),
                    ..panel(
                        gamma_label(),
                        tau_label(),
                        vec![curve(2, "tau", false, true), curve(3, "tau", false, true)],
                    )
                },
            ],
        },
        Figure {
            id: "4.4",
            scene: scene_file!("fig_4_4"),
            variants: bc_variants(),
            full_seeds: 10,
            panels: bcs_tau_strain(false),
        },
        Figure {
            id: "4.5",
            scene: scene_file!("fig_4_5"),
            variants: bc_variants(),
            full_seeds: 10,
            panels: vec![panel(
                gamma_label(),
                sigma2_label(),
                (0..4).map(|v| curve(v, "sigma2", false, true)).collect(),
            )],
        },
        Figure {
            id: "5.1",
            scene: scene_file!("fig_5_1"),
            variants: bc_variants(),
            full_seeds: 10,
            panels: bcs_tau_strain(true),
        },
        Figure {
            id: "5.2",
            scene: scene_file!("fig_5_2"),
            variants: vec![
                Variant::new("fixed", "U1 = U2 = 0, no liquid", |s| {
                    no_liquid(s);
                    last_bc(s, BcSet::Fixed);
                }),
                Variant::new("free-x-liquid", "F1 = 0, U2 = 0, liquid", |s| {
                    last_bc(s, BcSet::FreeX)
                }),
            ],
            full_seeds: 10,
            panels: vec![PanelDef {
                theory: Some(Theory::AffineNormalStress { variant: 0 }),
                ..panel(
                    gamma_label(),
                    sigma2_label(),
                    vec![
                        curve(0, "sigma2", false, true),
                        curve(1, "sigma2", false, true),
                    ],
                )
            }],
        },
        Figure {
            id: "5.3",
            scene: scene_file!("fig_5_3"),
            variants: vec![
                Variant::new("tension", "tension", |_| {}),
                Variant::new("compression", "compression", |s| {
                    for st in &mut s.stages {
                        st.eps2 = st.eps2.map(|e| -e);
                    }
                }),
            ],
            full_seeds: 10,
            panels: {
                let eps2 = |y, dashed, legend| Trace {
                    quantity: Quantity::Curve {
                        x: "eps2",
                        y,
                        stage: None,
                    },
                    ..curve(0, y, dashed, legend)
                };
                let x = || Label::marked("normal strain ε₂ = ln(l_y/l_y⁰)", "normal strain ε2");
                vec![
                    PanelDef {
                        styles: vec![
                            (Label::marked("σ̄₂", "σ₂L/EA"), false),
                            (Label::marked("τ̄", "τL/EA"), true),
                        ],
                        ..panel(
                            x(),
                            Label::marked("σ̄₂, τ̄ (stress · L/EA)", "stress · L/EA"),
                            vec![
                                eps2("sigma2", false, true),
                                eps2("tau", true, false),
                                Trace {
                                    variant: 1,
                                    ..eps2("sigma2", false, true)
                                },
                                Trace {
                                    variant: 1,
                                    ..eps2("tau", true, false)
                                },
                            ],
                        )
                    },
                    PanelDef {
                        theory: Some(Theory::VolumeConserving),
                        legend_at: Corner::UpperRight,
                        ..panel(
                            x(),
                            Label::marked("normal strain ε₁ = ln(l_x/l_x⁰)", "normal strain ε1"),
                            vec![
                                eps2("eps1", false, true),
                                Trace {
                                    variant: 1,
                                    ..eps2("eps1", false, true)
                                },
                            ],
                        )
                    },
                ]
            },
        },
        Figure {
            id: "6.1",
            scene: scene_file!("fig_6_1"),
            variants: prestrain_variants(),
            full_seeds: 40,
            panels: [(0, "ρ̄ = 13"), (3, "ρ̄ = 38")]
                .into_iter()
                .map(|(first, caption)| PanelDef {
                    caption: Some(caption),
                    ..panel(
                        gamma_label(),
                        tau_label(),
                        (first..first + 3).map(|v| shear_curve(v, "tau")).collect(),
                    )
                })
                .collect(),
        },
        Figure {
            id: "6.2",
            scene: scene_file!("fig_6_2"),
            variants: prestrain_variants(),
            full_seeds: 40,
            panels: prestrain_orientation(
                "dodf_length",
                Label::plain("DODF, length-weighted (1/rad)"),
            ),
        },
        Figure {
            id: "6.3",
            scene: scene_file!("fig_6_3"),
            variants: vec![Variant::new("shear-38", "DODF", |_| {})],
            full_seeds: 40,
            panels: vec![PanelDef {
                styles: vec![
                    (Label::plain("Γ = 0.3"), false),
                    (Label::plain("Γ = 0"), true),
                ],
                principal_of_snapshot: Some(1),
                legend_at: Corner::UpperRight,
                ..panel(
                    phi_label(),
                    Label::plain("distribution (1/rad)"),
                    vec![
                        snapshot(0, 1, "dodf_length", true),
                        snapshot(0, 0, "dodf_length", false),
                        Trace {
                            black: true,
                            name: Some("CODF (affine)"),
                            ..snapshot(0, 1, "codf", true)
                        },
                        Trace {
                            black: true,
                            ..snapshot(0, 0, "codf", false)
                        },
                    ],
                )
            }],
        },
        Figure {
            id: "6.4",
            scene: scene_file!("fig_6_4"),
            variants: prestrain_variants(),
            full_seeds: 40,
            panels: prestrain_orientation("sof", Label::plain("SOF: slack in the bin (L)")),
        },
    ]
}

/// Runs `mikado figure`.
pub fn run(args: Args) -> CliResult {
    let t0 = Instant::now();
    let fig = figure(args.id).ok_or_else(|| format!("no figure {}", args.id))?;
    let size = if args.tiny {
        Size::Tiny
    } else if args.quick {
        Size::Quick
    } else {
        Size::Full
    };
    let stem = fig.stem().replace("fig_", "figure_");
    let out = args.out.clone().unwrap_or_else(|| {
        PathBuf::from("out").join(match size {
            Size::Full => stem.clone(),
            _ => format!("{stem}_quick"),
        })
    });
    let log = Log::new(args.quiet);
    // Every variant's scene first: a bad one fails before anything runs.
    let scenes = (0..fig.variants.len())
        .map(|v| fig.variant_scene(v, size))
        .collect::<Result<Vec<_>, _>>()?;
    if let Some(from) = &args.runs_from {
        let same = match (std::fs::canonicalize(from), std::fs::canonicalize(&out)) {
            (Ok(a), Ok(b)) => a == b,
            _ => from == &out,
        };
        if same {
            return Err(format!(
                "--runs-from {} is the output directory of this figure too: give it another \
                 --out (its runs/ would be taken over, or removed by --force)",
                from.display()
            )
            .into());
        }
        // A mistyped DIR would otherwise run every curve again, for an hour at full size.
        if !from.join("runs").is_dir() {
            return Err(format!(
                "--runs-from {}: {} is not a directory; give the --out of an earlier \
                 `mikado figure`, which holds runs/<curve>/",
                from.display(),
                from.join("runs").display()
            )
            .into());
        }
    }
    prepare(&out, &stem, args.force)?;
    let runs = out.join("runs");
    let mut failed_seeds = Vec::new();
    let mut dirs = Vec::with_capacity(scenes.len());
    let mut reused = Vec::new();
    for (v, scene) in scenes.iter().enumerate() {
        let dir = runs.join(fig.variants[v].name);
        let seeds: Vec<u64> = (1..=fig.seeds(v, size)?).collect();
        let what = format!(
            "mikado figure {}: {} ({} seeds)",
            fig.id,
            fig.variants[v].name,
            seeds.len()
        );
        if let Some(from) = &args.runs_from {
            let candidate = from.join("runs").join(fig.variants[v].name);
            match reusable(&candidate, scene, &seeds) {
                Ok(failed) => {
                    log.note(&format!("{what} reused from {}", candidate.display()));
                    if !failed.is_empty() {
                        failed_seeds.push(format!(
                            "{}: seeds {failed:?} failed in the reused ensemble {}",
                            fig.variants[v].name,
                            candidate.display()
                        ));
                    }
                    reused.push(fig.variants[v].name);
                    dirs.push(candidate);
                    continue;
                }
                Err(why) => log.warn(&format!(
                    "{what} is run: {} is not reused ({why})",
                    candidate.display()
                )),
            }
        }
        log.note(&format!("{what} -> {}", dir.display()));
        let plan = crate::ensemble::Plan {
            seeds,
            shard: None,
            threads: args.threads,
        };
        if let Err(e) = crate::ensemble::run(scene, &dir, &plan, &log, true, Instant::now(), None) {
            log.warn(&format!(
                "mikado figure {}: {}: {e}",
                fig.id, fig.variants[v].name
            ));
            failed_seeds.push(format!("{}: {e}", fig.variants[v].name));
        }
        dirs.push(dir);
    }
    let drawn = draw(&fig, &scenes, &dirs)?;
    let svg = out.join(format!("{stem}.svg"));
    let csv = out.join(format!("{stem}.csv"));
    std::fs::write(&csv, &drawn.csv).map_err(|e| format!("cannot write {}: {e}", csv.display()))?;
    crate::plot::render(&drawn.figure, &svg, Format::Svg)?;
    let png = out.join(format!("{stem}.png"));
    if args.png {
        crate::plot::render(&drawn.figure, &png, Format::Png)?;
    }
    println!(
        "{}",
        serde_json::json!({
            "figure": fig.id,
            "svg": svg.display().to_string(),
            "csv": csv.display().to_string(),
            "png": args.png.then(|| png.display().to_string()),
            "seconds": t0.elapsed().as_secs_f64(),
            "failed_seeds": failed_seeds,
            "reused": reused,
        })
    );
    if failed_seeds.is_empty() {
        Ok(())
    } else {
        Err(format!(
            "figure {} is drawn, but seeds failed (their converged steps count, see n in {}): {}",
            fig.id,
            csv.display(),
            failed_seeds.join("; ")
        )
        .into())
    }
}

/// Makes `out` ready: refused if it holds a figure's files (`<stem>.svg`, `<stem>.csv`,
/// `runs/`) unless `force`, which removes them.
fn prepare(out: &Path, stem: &str, force: bool) -> Result<(), BoxError> {
    let own = [
        out.join(format!("{stem}.svg")),
        out.join(format!("{stem}.csv")),
        out.join(format!("{stem}.png")),
        out.join("runs"),
    ];
    let found: Vec<&PathBuf> = own.iter().filter(|p| p.exists()).collect();
    if !found.is_empty() {
        if !force {
            return Err(format!(
                "the output directory {} holds an earlier figure ({}): choose another --out, or \
                 pass --force to remove it and start clean",
                out.display(),
                found
                    .iter()
                    .map(|p| p.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
            .into());
        }
        for p in found {
            let r = if p.is_dir() {
                std::fs::remove_dir_all(p)
            } else {
                std::fs::remove_file(p)
            };
            r.map_err(|e| format!("cannot remove {}: {e}", p.display()))?;
        }
    }
    std::fs::create_dir_all(out.join("runs"))
        .map_err(|e| format!("cannot create {}: {e}", out.display()))?;
    Ok(())
}

/// The drawn figure and its CSV text.
struct Drawn {
    figure: Panels,
    csv: String,
}

/// The header of a figure's CSV.
pub(crate) const FIGURE_CSV_HEADER: &str = "panel,curve,quantity,x_name,x,mean,se,n";

/// A series with the seed count of each point.
struct Counted {
    series: Series,
    n: Vec<usize>,
    x_name: String,
    quantity: String,
}

/// A panel caption in both spellings: the PNG's rasteriser draws a combining macron beside its
/// letter instead of over it, so `ρ̄` is spelled out there as `NL²/A` (N filaments of length L
/// in the box area A, the definition of ρ̄).
fn caption_label(caption: &str) -> Label {
    Label::marked(caption, caption.replace("ρ̄", "NL²/A"))
}

/// Whether `dir` holds a complete ensemble (its marker `finished`, or `failed` with every seed
/// ended) of exactly `scene` (its `scene.toml`, the output directory aside) over exactly `seeds`;
/// `Ok` with the seeds that failed there, or why it does not.
fn reusable(dir: &Path, scene: &Scene, seeds: &[u64]) -> Result<Vec<u64>, String> {
    let record = crate::ensemble::EnsembleRecordOnDisk::read(dir)
        .map_err(|e| e.to_string())?
        .ok_or("no ensemble's status.json there")?;
    if record.seeds != seeds || record.shard.is_some() || record.shard_seeds != seeds {
        return Err(format!(
            "its seeds are {:?}{}, this curve's {seeds:?}",
            record.seeds,
            record
                .shard
                .map(|s| format!(" (shard {s})"))
                .unwrap_or_default()
        ));
    }
    if record.status != "finished" && record.status != "failed" {
        return Err(format!("its status is {}", record.status));
    }
    let stored = Scene::from_file(&dir.join("scene.toml")).map_err(|e| e.to_string())?;
    let text = |s: &Scene| {
        let mut s = s.clone();
        s.outputs.directory = PathBuf::new();
        s.to_toml().map_err(|e| e.to_string())
    };
    if text(&stored)? != text(scene)? {
        return Err("its scene.toml is another scene".into());
    }
    Table::read(&dir.join(crate::ensemble::ENSEMBLE_CSV)).map_err(|e| e.to_string())?;
    Ok(record.failed)
}

/// Builds the panels from the ensembles in `dirs` (one per variant, in order).
fn draw(fig: &Figure, scenes: &[Scene], dirs: &[PathBuf]) -> Result<Drawn, BoxError> {
    let mut csv = String::from(FIGURE_CSV_HEADER);
    csv.push('\n');
    let mut panels = Vec::new();
    for (k, def) in fig.panels.iter().enumerate() {
        let mut p = Panel::new(def.x_desc.clone(), def.y_desc.clone());
        p.caption = def.caption.map(caption_label);
        p.styles = def.styles.clone();
        p.legend_at = def.legend_at;
        p.x_from_zero = matches!(
            def.traces.first().map(|t| t.quantity),
            Some(Quantity::Curve { x: "gamma", .. })
        );
        for t in &def.traces {
            let dir = &dirs[t.variant];
            let c = match t.quantity {
                Quantity::Curve { x, y, stage } => ensemble_series(dir, x, y, stage)?,
                Quantity::Orientation { snapshot, column } => {
                    orientation_series(dir, snapshot, column)?
                }
            };
            write_rows(&mut csv, k + 1, fig.variants[t.variant].name, &c);
            let color = if t.black {
                plotters::style::BLACK
            } else {
                PALETTE[t.variant % PALETTE.len()]
            };
            p.lines.push(Line {
                series: c.series,
                color,
                dashed: t.dashed,
                legend: t
                    .legend
                    .then(|| t.name.unwrap_or(fig.variants[t.variant].label).to_string()),
            });
        }
        if let Some(th) = def.theory {
            let (name, series, label) = theory(th, scenes, &p.lines)?;
            let n = vec![0; series.points.len()];
            let c = Counted {
                series,
                n,
                x_name: match th {
                    Theory::AffineNormalStress { .. } => "gamma".into(),
                    Theory::VolumeConserving => "eps2".into(),
                },
                quantity: name.into(),
            };
            write_rows(&mut csv, k + 1, "theory", &c);
            p.lines.push(Line {
                series: c.series,
                color: plotters::style::BLACK,
                dashed: true,
                legend: Some(label.into()),
            });
        }
        if let Some(snap) = def.principal_of_snapshot {
            for (angle, label) in principal_angles(&dirs[0], snap)? {
                p.markers.push((angle, label));
            }
        }
        panels.push(p);
    }
    Ok(Drawn {
        figure: Panels { panels },
        csv,
    })
}

fn write_rows(csv: &mut String, panel: usize, curve: &str, c: &Counted) {
    let se = c.series.se.as_deref();
    for (i, &(x, y)) in c.series.points.iter().enumerate() {
        let e = se
            .and_then(|s| s.get(i))
            .filter(|_| c.n[i] >= 2)
            .map_or(String::new(), |e| format!("{e}"));
        let _ = writeln!(
            csv,
            "{panel},{curve},{},{},{x},{y},{e},{}",
            c.quantity, c.x_name, c.n[i]
        );
    }
}

/// `y` against `x` from `dir/ensemble.csv` (means, with the standard error of `y`).
fn ensemble_series(dir: &Path, x: &str, y: &str, stage: Option<&str>) -> Result<Counted, BoxError> {
    let t = Table::read(&dir.join(crate::ensemble::ENSEMBLE_CSV))?;
    let n = t.column("n")?;
    let xs = t.column(&format!("{x}_mean"))?;
    let ys = t.column(&format!("{y}_mean"))?;
    let se = t.column(&format!("{y}_se"))?;
    let stages = t.text_column("stage")?;
    let mut c = Counted {
        series: Series {
            points: Vec::new(),
            se: Some(Vec::new()),
        },
        n: Vec::new(),
        x_name: x.to_string(),
        quantity: y.to_string(),
    };
    // The reference state (step 0) is not in curve.csv: every quantity is 0 there.
    if stage.is_none_or(|s| stages.first().is_some_and(|f| f == s)) {
        c.series.points.push((0.0, 0.0));
        c.series.se.as_mut().expect("set").push(0.0);
        c.n.push(n.iter().flatten().fold(0.0, |a: f64, &b| a.max(b)) as usize);
    }
    for i in 0..t.len() {
        if stage.is_some_and(|s| stages[i] != s) {
            continue;
        }
        if let (Some(n), Some(xv), Some(yv)) = (n[i], xs[i], ys[i]) {
            if n >= 1.0 {
                c.series.points.push((xv, yv));
                c.series
                    .se
                    .as_mut()
                    .expect("set")
                    .push(se[i].unwrap_or(0.0));
                c.n.push(n as usize);
            }
        }
    }
    // A stage after a pre-strain starts where the pre-strain ended, not at 0.
    if let (Some(s), Some(first)) = (stage, stages.first()) {
        if first != s {
            if let Some(i) = stages.iter().rposition(|st| st != s) {
                if let (Some(n), Some(xv), Some(yv)) = (n[i], xs[i], ys[i]) {
                    c.series.points.insert(0, (xv, yv));
                    c.series
                        .se
                        .as_mut()
                        .expect("set")
                        .insert(0, se[i].unwrap_or(0.0));
                    c.n.insert(0, n as usize);
                }
            }
        }
    }
    Ok(c)
}

/// The seeds' directories of an ensemble, by seed.
fn seed_dirs(dir: &Path) -> Result<Vec<PathBuf>, BoxError> {
    let mut seeds: Vec<(u64, PathBuf)> = std::fs::read_dir(dir)
        .map_err(|e| format!("cannot list {}: {e}", dir.display()))?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            let s = crate::ensemble::seed_of_dir(&e.file_name().to_string_lossy())?;
            Some((s, e.path()))
        })
        .collect();
    seeds.sort();
    Ok(seeds.into_iter().map(|(_, p)| p).collect())
}

/// The `snapshot`-th orientation snapshot's step of a seed directory (in step order).
fn snapshot_step(seed_dir: &Path, snapshot: usize) -> Result<Option<usize>, BoxError> {
    let steps = crate::plot::steps_with(seed_dir, "orientation_", ".csv")?;
    Ok(steps.get(snapshot).copied())
}

/// The mean and standard error per bin of `column` of the `snapshot`-th orientation snapshot
/// over the seeds of `dir` that have it (`mikado_post::stats::ensemble_histogram`), against the
/// bin centre in degrees.
fn orientation_series(dir: &Path, snapshot: usize, column: &str) -> Result<Counted, BoxError> {
    let mut hists: Vec<Vec<f64>> = Vec::new();
    let mut centres: Option<Vec<f64>> = None;
    let mut gamma = None;
    for seed in seed_dirs(dir)? {
        let Some(step) = snapshot_step(&seed, snapshot)? else {
            continue;
        };
        let t = Table::read(&seed.join(mikado::post::orientation_file_name(step)))?;
        let num = |name: &str| -> Result<Vec<f64>, BoxError> {
            Ok(t.column(name)?
                .into_iter()
                .map(|v| v.unwrap_or(0.0))
                .collect())
        };
        let (lo, hi) = (num("phi_lo")?, num("phi_hi")?);
        let c: Vec<f64> = lo
            .iter()
            .zip(&hi)
            .map(|(a, b)| 0.5 * (a + b).to_degrees())
            .collect();
        centres.get_or_insert(c);
        hists.push(num(column)?);
        if gamma.is_none() {
            gamma = summary_gamma(&seed, step);
        }
    }
    let centres = centres.ok_or_else(|| {
        format!(
            "{}: no seed has an orientation snapshot number {} (the run's snapshot strains)",
            dir.display(),
            snapshot + 1
        )
    })?;
    let refs: Vec<&[f64]> = hists.iter().map(Vec::as_slice).collect();
    let stats = mikado_post::stats::ensemble_histogram(&refs)?;
    let quantity = match gamma {
        Some(g) => format!("{column}@gamma={g:.3}"),
        None => format!("{column}@snapshot{snapshot}"),
    };
    Ok(Counted {
        series: Series {
            points: stats
                .iter()
                .zip(&centres)
                .map(|(p, &x)| (x, p.mean.unwrap_or(0.0)))
                .collect(),
            se: Some(stats.iter().map(|p| p.std_error.unwrap_or(0.0)).collect()),
        },
        n: stats.iter().map(|p| p.n).collect(),
        x_name: "phi_deg".into(),
        quantity,
    })
}

/// Γ of a snapshot's summary JSON.
fn summary_gamma(seed: &Path, step: usize) -> Option<f64> {
    let text = std::fs::read_to_string(seed.join(mikado::post::summary_file_name(step))).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    v["gamma"].as_f64()
}

/// The principal directions (degrees in [0, 180)) of the first seed's `snapshot`-th snapshot of
/// the ensemble in `dir`, labelled `v₁ (λ₁ = …)`; none if that snapshot is not there.
fn principal_angles(dir: &Path, snapshot: usize) -> Result<Vec<(f64, Label)>, BoxError> {
    let Some(seed) = seed_dirs(dir)?.into_iter().next() else {
        return Ok(Vec::new());
    };
    let Some(step) = snapshot_step(&seed, snapshot)? else {
        return Ok(Vec::new());
    };
    let text = std::fs::read_to_string(seed.join(mikado::post::summary_file_name(step)))
        .unwrap_or_default();
    let Ok(v) = serde_json::from_str::<serde_json::Value>(&text) else {
        return Ok(Vec::new());
    };
    let p = &v["principal"];
    let mut out = Vec::new();
    for (k, (a, l)) in [("angle1_deg", "lambda1"), ("angle2_deg", "lambda2")]
        .into_iter()
        .enumerate()
    {
        if let (Some(a), Some(l)) = (p[a].as_f64(), p[l].as_f64()) {
            let sub = ["₁", "₂"][k];
            out.push((
                a.rem_euclid(180.0),
                Label::marked(
                    format!("v{sub} (λ{sub} = {l:.3})"),
                    format!("v{} (λ{} = {l:.3})", k + 1, k + 1),
                ),
            ));
        }
    }
    Ok(out)
}

/// A theory line: its CSV quantity name, its points and its legend entry.
fn theory(
    th: Theory,
    scenes: &[Scene],
    lines: &[Line],
) -> Result<(&'static str, Series, &'static str), BoxError> {
    match th {
        Theory::AffineNormalStress { variant } => {
            use mikado_post::affine::{affine_stress_continuum, Buckling};
            let scene = &scenes[variant];
            let rho = scene.network.density.unwrap_or(13.0);
            let g_max = scene.stages.last().and_then(|s| s.gamma).unwrap_or(0.5);
            let mut points = Vec::new();
            for i in 0..=50 {
                let g = g_max * i as f64 / 50.0;
                let f = [[1.0, g], [0.0, 1.0]];
                let s = affine_stress_continuum(&f, rho, Buckling::TensionOnly)?;
                points.push((g, s.stress.normal_difference()));
            }
            Ok((
                "affine_sigma2_minus_sigma1",
                Series { points, se: None },
                "affine, eq. 5.6",
            ))
        }
        Theory::VolumeConserving => {
            let (lo, hi) = crate::plot::range(
                lines
                    .iter()
                    .flat_map(|l| l.series.points.iter().map(|p| p.0)),
                0.0,
            );
            Ok((
                "eps1_of_incompressible_cell",
                Series {
                    points: vec![(lo, -lo), (hi, -hi)],
                    se: None,
                },
                "ε1 = −ε2 (cell alone)",
            ))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use mikado::scene::LiquidKind;

    /// Every figure's scene file parses and validates, and so does every variant at every size;
    /// the panels name only variants that exist, and each figure has one scene file per id.
    #[test]
    fn every_figure_scene_and_variant_validates() {
        let figs = figures();
        assert_eq!(figs.iter().map(|f| f.id).collect::<Vec<_>>(), IDS.to_vec());
        for f in &figs {
            let base = f.base_scene().unwrap();
            base.config().unwrap();
            assert!(f.scene.path.ends_with(&format!("{}.toml", f.stem())));
            for v in 0..f.variants.len() {
                for size in [Size::Full, Size::Quick, Size::Tiny] {
                    let s = f
                        .variant_scene(v, size)
                        .unwrap_or_else(|e| panic!("{} {}: {e}", f.id, f.variants[v].name));
                    assert!(f.seeds(v, size).unwrap() >= 2, "{}", f.id);
                    if size == Size::Full {
                        assert_eq!(s.network.box_size, Some([4.0, 4.0]), "{}", f.id);
                    }
                }
            }
            for p in &f.panels {
                for t in &p.traces {
                    assert!(t.variant < f.variants.len(), "{}", f.id);
                }
            }
        }
    }

    /// No caption a PNG draws has a combining mark (U+0300–U+036F), which its rasteriser puts
    /// beside the letter; the SVG keeps `ρ̄`.
    #[test]
    fn png_captions_have_no_combining_marks() {
        let mut captions = 0;
        for f in &figures() {
            for p in &f.panels {
                if let Some(c) = p.caption {
                    captions += 1;
                    let label = caption_label(c);
                    assert_eq!(label.get(true), c);
                    assert!(
                        !label
                            .get(false)
                            .chars()
                            .any(|ch| ('\u{300}'..='\u{36f}').contains(&ch)),
                        "{}: {:?}",
                        f.id,
                        label.get(false)
                    );
                }
            }
        }
        assert!(captions > 0);
        assert_eq!(caption_label("ρ̄ = 13").get(false), "NL²/A = 13");
    }

    #[test]
    fn figure_ids_parse_and_unknown_ones_list_the_allowed() {
        assert_eq!(parse_id("6.3"), Ok("6.3"));
        let e = parse_id("4.3").unwrap_err();
        for id in IDS {
            assert!(e.contains(id), "{e}");
        }
    }

    /// The chapter-6 variants differ only in what the figure compares: the reference has no
    /// pre-strain stage and no liquid, the pre-strained ones keep both stages.
    #[test]
    fn prestrain_variants_keep_or_drop_the_prestrain() {
        let f = figure("6.1").unwrap();
        let s = |v| f.variant_scene(v, Size::Full).unwrap();
        assert_eq!(s(0).stages.len(), 1);
        assert_eq!(s(0).liquid.kind, LiquidKind::None);
        assert_eq!(s(1).stages.len(), 2);
        assert_eq!(s(1).liquid.kind, LiquidKind::None);
        assert_eq!(s(2).liquid.kind, LiquidKind::Incompressible);
        assert_eq!(s(5).network.density, Some(38.0));
    }
}
