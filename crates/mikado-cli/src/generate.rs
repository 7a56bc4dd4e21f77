//! `mikado generate`: a periodic Mikado network (thesis §3.1), its statistics, and its files.
//!
//! ```text
//! mikado generate --box 4 --density 13 --seed 1 --stats
//! mikado generate --box 6,4 --count 300 --seed 2 --out network.json --filaments-out list.json
//! mikado generate --filaments list.json --model unit-cell --crosslinks hinged --stats
//! ```
//!
//! With `--stats` one JSON object is printed on stdout. Its keys: the network statistics before
//! pruning (`filaments`, `crosslinks`, `segments`, `dangling_length_fraction`,
//! `crossings_per_filament` = 2·crosslinks/filaments, `expected_crossings_per_filament` =
//! 2(N−1)L²/(π lx ly), `spanning` = {"x", "y"}, `density`, `total_length`, `box_size`), then
//! the mesh of the pruned network for the chosen model (`model`, `crosslink_kind`, `nodes`,
//! `elements`, `rotations`, `dofs`), the `pruning` report, `seed` and `seconds` (wall time of
//! generation plus crosslinking, or of the import).
//!
//! `dofs` counts every unknown before boundary conditions: two displacements per mesh node, one
//! per rotation (one per node for rigid crosslinks; one per filament through a crosslink node for
//! hinged ones), plus the three macro DOFs U1, U2, U12 of the periodic model (none for the unit
//! cell, whose plate nodes are counted as ordinary nodes). With rigid crosslinks and the
//! periodic model this is `3 · nodes + 3`.

use crate::CliResult;
use mikado_network::{
    BoundaryModel, CoincidencePolicy, CrosslinkKind, DegeneracyPolicy, FilamentCount, FilamentList,
    GeneratorOptions, MeshOptions, Network, NetworkDocument, DEFAULT_MERGE_DISTANCE,
};
use std::time::Instant;

/// Arguments of `mikado generate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Box size `LX` or `LX,LY` (in units of the filament length unless --length is given).
    #[arg(long = "box", value_name = "LX[,LY]", value_parser = crate::args::parse_box, allow_hyphen_values = true)]
    box_size: Option<[f64; 2]>,
    /// Density ρ̄ = N L² / (lx ly); N = round(ρ̄ lx ly / L²).
    #[arg(
        long,
        value_name = "RHO",
        allow_hyphen_values = true,
        conflicts_with = "count"
    )]
    density: Option<f64>,
    /// Number of filaments N (instead of --density).
    #[arg(long, value_name = "N", allow_hyphen_values = true)]
    count: Option<usize>,
    /// Seed of the random generator (ChaCha8, portable).
    #[arg(long, value_name = "S", allow_hyphen_values = true)]
    seed: Option<u64>,
    /// Filament length L.
    #[arg(
        long,
        value_name = "L",
        default_value_t = 1.0,
        allow_hyphen_values = true
    )]
    length: f64,
    /// Persistence length of the initial undulation (default: straight filaments).
    #[arg(long, value_name = "LP", allow_hyphen_values = true)]
    persistence_length: Option<f64>,
    /// Straight pieces per undulated filament.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 10,
        allow_hyphen_values = true
    )]
    chain_pieces: usize,
    /// Accept filaments longer than min(lx, ly)/2.
    #[arg(long)]
    allow_long_filaments: bool,
    /// Read the filaments from a plain filament list instead of generating them.
    #[arg(long, value_name = "FILE", conflicts_with_all = GENERATOR_ARGS)]
    filaments: Option<std::path::PathBuf>,
    /// Write the whole network (with pruning record and mesh) as JSON.
    #[arg(long, value_name = "FILE")]
    out: Option<std::path::PathBuf>,
    /// Write the plain filament list as JSON.
    #[arg(long, value_name = "FILE")]
    filaments_out: Option<std::path::PathBuf>,
    /// Print the statistics as one JSON object on stdout.
    #[arg(long)]
    stats: bool,
    /// Boundary model used for pruning and meshing: `rve` (fully periodic; `periodic` is an
    /// alias) or `unit-cell`, the names of `mikado run --model`.
    #[arg(long, value_enum, default_value_t = Model::Rve)]
    model: Model,
    /// Crosslink kind used for meshing.
    #[arg(long, value_enum, default_value_t = Kind::Rigid)]
    crosslinks: Kind,
    /// Minimum number of elements per segment (piece).
    #[arg(
        long,
        value_name = "N",
        default_value_t = 1,
        allow_hyphen_values = true
    )]
    elements_per_segment: usize,
    /// Maximum element length (e.g. 0.1 for the thesis's 10 elements per filament of length 1).
    #[arg(long, value_name = "H", allow_hyphen_values = true)]
    max_element_length: Option<f64>,
    /// Shortest element that subdivision may create (absolute length; e.g. the bending length,
    /// as `mikado run` does): segments shorter than twice it stay one element.
    #[arg(long, value_name = "H", allow_hyphen_values = true)]
    min_element_length: Option<f64>,
    /// Grading of the subdivisions toward the ends of each segment, in [0, 1) (default 0: equal
    /// elements), as `mikado run --mesh-grading`.
    #[arg(
        long,
        value_name = "A",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    mesh_grading: f64,
    /// Do not prune before meshing.
    #[arg(long)]
    no_prune: bool,
    /// What to do with crossings closer than the coincidence tolerance.
    #[arg(long, value_enum, default_value_t = Coincidence::Merge)]
    coincident: Coincidence,
    /// Arc-length tolerance for coincident crossings: the merge distance (absolute length; the
    /// default is the network library's DEFAULT_MERGE_DISTANCE, the same 1e-4 L as `mikado run`).
    #[arg(long, alias = "merge-distance", value_name = "TOL", default_value_t = DEFAULT_MERGE_DISTANCE, allow_hyphen_values = true)]
    coincidence_tolerance: f64,
    /// Sine of the angle below which two filament pieces count as parallel.
    #[arg(
        long,
        value_name = "TOL",
        default_value_t = 1e-9,
        allow_hyphen_values = true
    )]
    parallel_tolerance: f64,
}

/// The arguments that describe the network to generate, all refused with --filaments.
const GENERATOR_ARGS: [&str; 7] = [
    "box_size",
    "density",
    "count",
    "seed",
    "length",
    "persistence_length",
    "chain_pieces",
];

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum Model {
    /// The fully periodic RVE.
    #[value(alias = "periodic")]
    Rve,
    /// The unit cell.
    UnitCell,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum Kind {
    Rigid,
    Hinged,
}

#[derive(clap::ValueEnum, Clone, Copy, Debug)]
enum Coincidence {
    Merge,
    Reject,
}

/// Runs `mikado generate`.
pub fn run(args: Args) -> CliResult {
    let degeneracy = DegeneracyPolicy {
        parallel_tolerance: args.parallel_tolerance,
        coincidence_tolerance: args.coincidence_tolerance,
        coincident: match args.coincident {
            Coincidence::Merge => CoincidencePolicy::Merge,
            Coincidence::Reject => CoincidencePolicy::Reject,
        },
        ..DegeneracyPolicy::default()
    };
    let t0 = Instant::now();
    let mut net = match &args.filaments {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .map_err(|e| format!("cannot read {}: {e}", path.display()))?;
            let list =
                FilamentList::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))?;
            mikado_network::NetworkBuilder::new(list.box_size)
                .filaments(list.filaments)
                .degeneracy(degeneracy)
                .allow_long_filaments(args.allow_long_filaments)
                .build()?
        }
        None => {
            let box_size = args
                .box_size
                .ok_or("--box LX[,LY] is required (or --filaments FILE)")?;
            let count = match (args.density, args.count) {
                (Some(rho), None) => FilamentCount::Density(rho),
                (None, Some(n)) => FilamentCount::Number(n),
                _ => return Err("give --density RHO or --count N".into()),
            };
            let seed = args.seed.ok_or("--seed S is required")?;
            Network::generate(&GeneratorOptions {
                box_size,
                count,
                length: args.length,
                seed,
                persistence_length: args.persistence_length,
                chain_pieces: args.chain_pieces,
                degeneracy,
                allow_long_filaments: args.allow_long_filaments,
            })?
        }
    };
    let seconds = t0.elapsed().as_secs_f64();
    let stats = net.stats();
    let model = match args.model {
        Model::Rve => BoundaryModel::Periodic,
        Model::UnitCell => BoundaryModel::UnitCell,
    };
    let report = if args.no_prune {
        None
    } else {
        Some(net.prune(model)?.clone())
    };
    let mesh_opts = MeshOptions {
        model,
        crosslinks: match args.crosslinks {
            Kind::Rigid => CrosslinkKind::Rigid,
            Kind::Hinged => CrosslinkKind::Hinged,
        },
        elements_per_segment: args.elements_per_segment,
        max_element_length: args.max_element_length,
        min_element_length: args.min_element_length,
        grading: args.mesh_grading,
    };
    let mesh = net.mesh(&mesh_opts)?;
    let macro_dofs = if model == BoundaryModel::Periodic {
        3
    } else {
        0
    };
    let dofs = 2 * mesh.nodes.len() + mesh.n_rotations + macro_dofs;

    if let Some(path) = &args.filaments_out {
        std::fs::write(path, net.filament_list().to_json())
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    if let Some(path) = &args.out {
        let doc = NetworkDocument {
            network: net.clone(),
            mesh: Some(mesh.clone()),
        };
        std::fs::write(path, doc.to_json())
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    if args.stats {
        let mut obj = match serde_json::to_value(&stats)? {
            serde_json::Value::Object(m) => m,
            _ => unreachable!("NetworkStats serialises to an object"),
        };
        let kind = serde_json::to_value(mesh.crosslinks)?;
        let model_v = serde_json::to_value(model)?;
        obj.insert("model".into(), model_v);
        obj.insert("crosslink_kind".into(), kind);
        obj.insert("nodes".into(), mesh.nodes.len().into());
        obj.insert("elements".into(), mesh.elements.len().into());
        obj.insert("rotations".into(), mesh.n_rotations.into());
        obj.insert("dofs".into(), dofs.into());
        obj.insert("pruning".into(), serde_json::to_value(&report)?);
        if let Some(g) = &net.generator {
            obj.insert("seed".into(), g.seed.into());
        }
        obj.insert("seconds".into(), seconds.into());
        println!("{}", serde_json::Value::Object(obj));
    } else {
        eprintln!(
            "{} filaments, {} crosslinks, {} segments; mesh: {} nodes, {} elements, {} dofs",
            stats.filaments,
            stats.crosslinks,
            stats.segments,
            mesh.nodes.len(),
            mesh.elements.len(),
            dofs
        );
    }
    Ok(())
}
