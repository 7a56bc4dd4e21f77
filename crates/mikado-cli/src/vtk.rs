//! `mikado run --vtk`: the VTK snapshots `snapshot_<step>.vtp` of a run (`mikado::vtk` builds
//! and writes them; this is the call from `run` and its log line).

use crate::progress::Log;
use crate::run::BoxError;
use mikado::Simulation;
use std::path::Path;

/// Writes the VTK snapshots `snapshot_<step>.vtp` (the steps of `snapshots` and the last
/// converged step, `mikado::vtk::write_vtk_snapshots`) when `vtk` asks for them.
pub(crate) fn write_vtk(
    sim: &Simulation,
    snapshots: &[f64],
    vtk: Option<mikado::vtk::PeriodicImages>,
    out: &Path,
    log: &Log,
) -> Result<(), BoxError> {
    let Some(periodic) = vtk else { return Ok(()) };
    let options = mikado::vtk::VtkOptions {
        periodic,
        ..Default::default()
    };
    let files = mikado::vtk::write_vtk_snapshots(sim, snapshots, out, &options)?;
    let names: Vec<_> = files.iter().filter_map(|f| f.file_name()).collect();
    log.note(&format!("mikado run: VTK snapshots {names:?}"));
    Ok(())
}

#[cfg(test)]
mod tests {
    use crate::run::{run, Args};
    use mikado::Scene;

    /// `mikado run … --vtk-periodic cut` without snapshot strains: only the end,
    /// `snapshot_2.vtp`, is written; it reads back with a line per element at least, and the
    /// resolved scene records `outputs.vtk`.
    #[test]
    fn vtk_without_snapshot_strains_writes_only_the_end() {
        use clap::Parser;
        #[derive(clap::Parser)]
        struct Wrapper {
            #[command(flatten)]
            args: Args,
        }
        let out = std::env::temp_dir().join(format!("mikado-cli-vtk-{}", std::process::id()));
        let w = Wrapper::try_parse_from(["mikado", "--vtk-periodic", "cut"]).unwrap();
        assert!(Wrapper::try_parse_from(["mikado", "--vtk-periodic", "wrap"]).is_err());
        let args = Args {
            density: Some(13.0),
            box_size: Some([2.5, 2.5]),
            gamma_max: Some(0.1),
            steps: Some(2),
            ..w.args
        };
        run(Args {
            out: Some(out.clone()),
            quiet: true,
            ..args
        })
        .unwrap();
        let vtp: Vec<_> = std::fs::read_dir(&out)
            .unwrap()
            .filter_map(|e| e.unwrap().file_name().into_string().ok())
            .filter(|n| n.ends_with(".vtp"))
            .collect();
        assert_eq!(vtp, ["snapshot_2.vtp"]);
        let text = std::fs::read_to_string(out.join("snapshot_2.vtp")).unwrap();
        let data = mikado::vtk::PolyData::from_xml(&text).unwrap();
        // Every element has a line, and the elements across the box have two or more (cut).
        let element = &data.cell_array("element").unwrap().values;
        let mut seen: Vec<usize> = element.iter().map(|&e| e as usize).collect();
        seen.sort_unstable();
        seen.dedup();
        assert_eq!(seen, (0..seen.len()).collect::<Vec<_>>());
        assert!(data.lines.len() > seen.len() && seen.len() > 100);
        let scene = Scene::from_file(&out.join("scene.toml")).unwrap();
        assert_eq!(scene.outputs.vtk, Some(mikado::vtk::PeriodicImages::Cut));
        std::fs::remove_dir_all(&out).unwrap();
    }
}
