//! `mikado figure`: one cheap figure (5.3, two curves at ρ̄ 13) end to end at the test-only tiny size (`--tiny`: two seeds, box
//! 2L, three steps per stage, strains cut to 30 %), and the errors of a bad figure id and a used
//! output directory. The scene files of every figure (and every variant at every size) are
//! parsed and validated by the unit test `figure::tests::every_figure_scene_and_variant_validates`.
//! `--quick` itself is not run here (about a minute per figure in a release build); its
//! commands, `mikado figure <id> --quick`, are timed in docs/validation.md.

mod common;

use common::{mikado, temp_dir};

/// The CSV header of a figure (`figure::FIGURE_CSV_HEADER`, a contract of the figure's file).
const HEADER: &str = "panel,curve,quantity,x_name,x,mean,se,n";

/// Figure 5.3 (tension and compression in the liquid cell, ρ̄ 13) at the tiny size: the SVG and
/// the CSV are written, the CSV has the contract's columns and, per curve and quantity, the
/// reference state and three steps with n = 2 seeds; ε2 ends at ±0.3 × 0.25 as prescribed; the
/// incompressible cell keeps its area, so ε1 = −ε2 to round-off (1e-12: ln and exp of O(0.1)
/// values in f64, no solve in between: the liquid eliminates the dependent box DOF exactly);
/// the exact line of the cell alone is there as `theory`; each curve's ensemble is in
/// runs/<curve>/, and the SVG names the curves in its legend.
#[test]
fn figure_5_3_writes_its_svg_and_csv() {
    let dir = temp_dir("figure", "tiny");
    let o = mikado(
        &dir,
        &[
            "figure",
            "5.3",
            "--tiny",
            "--threads",
            "2",
            "--quiet",
            "--out",
            "f",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stdout = String::from_utf8_lossy(&o.stdout);
    let last: serde_json::Value =
        serde_json::from_str(stdout.lines().last().expect("a JSON line")).unwrap();
    assert_eq!(last["figure"], "5.3");
    assert_eq!(last["failed_seeds"].as_array().map(Vec::len), Some(0));
    let svg = std::fs::read_to_string(dir.join("f/figure_5_3.svg")).unwrap();
    assert!(svg.starts_with("<svg"), "{}", &svg[..40.min(svg.len())]);
    for label in ["tension", "compression", "ε1 = −ε2 (cell alone)"] {
        assert!(svg.contains(label), "{label} not in the SVG");
    }
    let csv = std::fs::read_to_string(dir.join("f/figure_5_3.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next(), Some(HEADER));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert!(rows.iter().all(|r| r.len() == 8), "8 fields per row");
    let num = |s: &str| s.parse::<f64>().unwrap();
    for (curve, sign) in [("tension", 1.0), ("compression", -1.0)] {
        for (panel, quantity) in [("1", "sigma2"), ("1", "tau"), ("2", "eps1")] {
            let mine: Vec<_> = rows
                .iter()
                .filter(|r| r[0] == panel && r[1] == curve && r[2] == quantity)
                .collect();
            assert_eq!(
                mine.len(),
                4,
                "{curve} {quantity}: the reference and three steps"
            );
            assert!(mine.iter().all(|r| r[3] == "eps2" && r[7] == "2"));
            let end = mine.last().unwrap();
            assert!(
                (num(end[4]) - sign * 0.075).abs() < 1e-12,
                "{curve}: ε2 {}",
                end[4]
            );
            if quantity == "eps1" {
                for r in &mine {
                    assert!((num(r[5]) + num(r[4])).abs() < 1e-12, "{curve}: {r:?}");
                }
            }
        }
        assert!(dir
            .join("f/runs")
            .join(curve)
            .join("ensemble.csv")
            .is_file());
    }
    let theory: Vec<_> = rows.iter().filter(|r| r[1] == "theory").collect();
    assert_eq!(theory.len(), 2);
    assert!(theory
        .iter()
        .all(|r| r[2] == "eps1_of_incompressible_cell" && num(r[5]) == -num(r[4])));
    // A used directory is refused without --force, and nothing is removed.
    let again = mikado(&dir, &["figure", "5.3", "--tiny", "--quiet", "--out", "f"]);
    assert_eq!(again.status.code(), Some(1));
    let e = String::from_utf8_lossy(&again.stderr);
    assert!(e.contains("--force") && e.contains("figure_5_3.svg"), "{e}");
    assert!(dir.join("f/figure_5_3.csv").is_file());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// An unknown figure id is refused before anything runs, naming every allowed id.
#[test]
fn an_unknown_figure_lists_the_allowed_ones() {
    let dir = temp_dir("figure", "unknown");
    let o = mikado(&dir, &["figure", "4.3", "--quick"]);
    assert!(!o.status.success());
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("4.3") && !e.contains("panicked"), "{e}");
    for id in [
        "4.2", "4.4", "4.5", "5.1", "5.2", "5.3", "6.1", "6.2", "6.3", "6.4",
    ] {
        assert!(e.contains(id), "{id} missing from: {e}");
    }
    assert_eq!(
        std::fs::read_dir(&dir).unwrap().count(),
        0,
        "nothing written"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `--runs-from`: figure 5.3 drawn again from the ensembles of an earlier 5.3 reuses both curves
/// (nothing is run: the new `runs/` stays empty) and writes the same CSV byte for byte; a
/// curve whose stored scene differs (here a bending length edited in its `scene.toml`) is not
/// reused but run, and the other one still is; a directory without `runs/` and the source
/// directory as `--out` are refused.
#[test]
fn runs_from_reuses_matching_ensembles_only() {
    let dir = temp_dir("figure", "runsfrom");
    let tiny = |out: &str, extra: &[&str]| {
        let mut a = vec!["figure", "5.3", "--tiny", "--threads", "2", "--quiet"];
        a.extend_from_slice(&["--out", out]);
        a.extend_from_slice(extra);
        mikado(&dir, &a)
    };
    let reused = |o: &std::process::Output| -> Vec<String> {
        let stdout = String::from_utf8_lossy(&o.stdout);
        let last: serde_json::Value =
            serde_json::from_str(stdout.lines().last().expect("a JSON line")).unwrap();
        last["reused"]
            .as_array()
            .expect("reused is a list")
            .iter()
            .map(|v| v.as_str().unwrap().to_string())
            .collect()
    };
    let o = tiny("a", &[]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(reused(&o).is_empty());
    let o = tiny("b", &["--runs-from", "a"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(reused(&o), ["tension", "compression"]);
    assert_eq!(
        std::fs::read_dir(dir.join("b/runs")).unwrap().count(),
        0,
        "nothing was run"
    );
    let csv = |d: &str| std::fs::read(dir.join(d).join("figure_5_3.csv")).unwrap();
    assert_eq!(csv("a"), csv("b"), "the same ensembles draw the same CSV");

    let scene = dir.join("a/runs/compression/scene.toml");
    let text = std::fs::read_to_string(&scene).unwrap();
    let edited: String = text
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("bending_length") {
                "bending_length = 0.02".to_string()
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    assert_ne!(edited, text, "the scene names its bending length");
    std::fs::write(&scene, edited).unwrap();
    let o = tiny("c", &["--runs-from", "a"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(reused(&o), ["tension"]);
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("another scene"), "{e}");
    assert!(dir.join("c/runs/compression/ensemble.csv").is_file());
    assert!(!dir.join("c/runs/tension").exists());
    assert_eq!(csv("a"), csv("c"), "the rerun curve is the same ensemble");

    // A DIR that holds no earlier figure's runs/ is refused before anything runs.
    let o = tiny("d", &["--runs-from", "no-such-figure"]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("no-such-figure") && e.contains("runs"), "{e}");
    assert!(!dir.join("d").exists(), "nothing written");

    let o = tiny("a", &["--runs-from", "a", "--force"]);
    assert_eq!(o.status.code(), Some(1));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(e.contains("--runs-from") && !e.contains("panicked"), "{e}");
    assert!(
        dir.join("a/runs/tension/ensemble.csv").is_file(),
        "nothing removed"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
