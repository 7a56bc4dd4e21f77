//! `mikado plot network|curve|orientation` on tiny runs (box 2, 3 steps): each writes a
//! well-formed figure with the elements it should hold, and bad input is a clear error (exit 1,
//! `error: …` naming what was wrong), never a panic.

mod common;

use common::{mikado, read};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The runs every test reads (made once per test binary): `run` (box 2, Γ to 0.15 in 3 steps,
/// snapshots at Γ = 0.05 and the end, `--vtk`), `plain` (no snapshots, no VTK) and `ens` (two
/// seeds). They outlive every test of the binary (a static is never dropped), so they live in
/// Cargo's scratch directory for tests (`target/tmp`), emptied at the start, not in the system's.
fn runs() -> &'static Path {
    static DIR: OnceLock<PathBuf> = OnceLock::new();
    DIR.get_or_init(|| {
        let dir = PathBuf::from(env!("CARGO_TARGET_TMPDIR")).join("mikado-cli-plot-runs");
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let small = [
            "--box",
            "2",
            "--steps",
            "3",
            "--gamma-max",
            "0.15",
            "--quiet",
        ];
        for (out, extra) in [
            ("run", &["--snapshots", "0.05,0.15", "--vtk"][..]),
            ("plain", &[][..]),
            ("ens", &["--seeds", "1..2", "--threads", "1"][..]),
        ] {
            let mut args = vec!["run", "--out", out];
            args.extend(small);
            args.extend(extra);
            let o = mikado(&dir, &args);
            assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        }
        dir
    })
}

/// Runs `mikado plot …` in the runs' directory; on success returns the figure's path from the
/// JSON line, on failure panics with stderr.
fn plot(args: &[&str]) -> PathBuf {
    let dir = runs();
    let mut all = vec!["plot"];
    all.extend(args);
    let o = mikado(dir, &all);
    assert!(
        o.status.success(),
        "mikado {all:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("one JSON line");
    dir.join(v["out"].as_str().expect("out"))
}

/// `mikado plot …` that must fail: its stderr, checked to be one clear error and no panic.
fn plot_error(args: &[&str]) -> String {
    let mut all = vec!["plot"];
    all.extend(args);
    let o = mikado(runs(), &all);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert_eq!(o.status.code(), Some(1), "mikado {all:?}: {err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    err
}

/// An SVG's text, checked to be one `<svg>` document whose every text element is closed.
fn svg(path: &Path) -> String {
    let text = String::from_utf8(read(path)).expect("UTF-8");
    assert!(text.starts_with("<svg "), "{}", &text[..text.len().min(80)]);
    assert!(text.trim_end().ends_with("</svg>"));
    assert_eq!(text.matches("<svg").count(), 1);
    assert_eq!(
        text.matches("<text").count(),
        text.matches("</text>").count()
    );
    text
}

/// The `<tag …/>` elements of an SVG with their attribute `stroke`.
fn strokes<'a>(svg: &'a str, tag: &str) -> Vec<(&'a str, &'a str)> {
    svg.match_indices(&format!("<{tag} "))
        .map(|(i, _)| {
            let el = &svg[i..i + svg[i..].find('>').expect("closed tag")];
            let stroke = el
                .split("stroke=\"")
                .nth(1)
                .and_then(|r| r.split('"').next())
                .unwrap_or("");
            (el, stroke)
        })
        .collect()
}

/// The text contents of an SVG's `<text>` elements.
fn texts(svg: &str) -> Vec<String> {
    svg.split("<text")
        .skip(1)
        .map(|t| {
            let body = &t[t.find('>').unwrap() + 1..t.find("</text>").unwrap()];
            body.trim().to_string()
        })
        .collect()
}

/// The network figure draws one line per VTK line (one per element, in the default unwrap
/// mode), each in a colour of the force map (never the axes' black), plus the box outline
/// (a closed polyline of 5 corners); the largest |N| gets an end colour of the map; without
/// `--step` the last snapshot is drawn.
#[test]
fn network_draws_every_element_and_the_box() {
    let dir = runs().join("run");
    let mut steps: Vec<usize> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| {
            let n = e.unwrap().file_name().into_string().unwrap();
            n.strip_prefix("snapshot_")?
                .strip_suffix(".vtp")?
                .parse()
                .ok()
        })
        .collect();
    steps.sort_unstable();
    assert_eq!(steps, [1, 3]);
    let path = plot(&["network", "run"]);
    assert_eq!(path, dir.join("network_3.svg"));
    for (step, path) in [(3, path), (1, plot(&["network", "run", "--step", "1"]))] {
        let text = svg(&path);
        let vtp = String::from_utf8(read(dir.join(format!("snapshot_{step}.vtp")))).unwrap();
        let data = mikado::vtk::PolyData::from_xml(&vtp).unwrap();
        let elements = data.cell_array("element").unwrap().values.len();
        assert_eq!(elements, data.lines.len(), "unwrap: one line per element");
        let lines = strokes(&text, "polyline");
        let outline: Vec<_> = lines.iter().filter(|l| l.1 == "#282828").collect();
        assert_eq!(outline.len(), 1, "one box outline");
        let corners = outline[0].0.split("points=\"").nth(1).unwrap();
        let corners = corners.split('"').next().unwrap();
        assert_eq!(corners.split_whitespace().count(), 5, "{corners}");
        let coloured = lines
            .iter()
            .filter(|l| l.1 != "#000000" && l.1 != "#282828")
            .count();
        assert_eq!(coloured, elements, "step {step}");
        let force = &data.cell_array("axial_force").unwrap().values;
        let extreme = force
            .iter()
            .copied()
            .fold(0.0f64, |a, b| if b.abs() > a.abs() { b } else { a });
        let end = if extreme > 0.0 { "#B40426" } else { "#3B4CC0" };
        assert!(lines.iter().any(|l| l.1 == end), "max |N| = {extreme}");
        assert!(texts(&text)
            .iter()
            .any(|t| t.contains(&format!("step {step}"))));
    }
}

/// Two directories on one curve figure: a legend entry for each, a band (polygon) for each of
/// the ensemble's four quantities and none for the single run; the default file is the first
/// directory's curve.svg, `--out` puts it elsewhere.
#[test]
fn curve_has_a_legend_entry_per_run_and_bands_for_ensembles() {
    let path = plot(&["curve", "run", "ens/"]);
    assert_eq!(path, runs().join("run").join("curve.svg"));
    let text = svg(&path);
    let labels = texts(&text);
    assert!(labels.iter().any(|t| t == "run"), "{labels:?}");
    assert!(
        labels.iter().any(|t| t == "ens (2 seeds, ± s.e.)"),
        "{labels:?}"
    );
    assert!(labels.iter().any(|t| t.contains("Γ")), "{labels:?}");
    assert!(labels.iter().any(|t| t.contains("τL/EA")), "{labels:?}");
    assert_eq!(text.matches("<polygon").count(), 4);

    let single = svg(&plot(&["curve", "plain", "--out", "single.svg"]));
    assert_eq!(single.matches("<polygon").count(), 0);
    assert!(texts(&single).iter().any(|t| t == "plain"));
    assert!(runs().join("single.svg").is_file());
}

/// The orientation figure of a snapshot: both panels' legends, the principal directions from
/// the JSON, Γ in the caption.
#[test]
fn orientation_draws_dodf_codf_sof_and_the_principal_directions() {
    let path = plot(&["orientation", "run", "--step", "3"]);
    assert_eq!(path, runs().join("run").join("orientation_3.svg"));
    let labels = texts(&svg(&path));
    for want in [
        "DODF, length",
        "DODF, count",
        "CODF (affine)",
        "Γ = 0.150, step 3",
    ] {
        assert!(labels.iter().any(|t| t == want), "{want}: {labels:?}");
    }
    // Each principal direction is labelled in both panels.
    assert_eq!(
        labels.iter().filter(|t| t.starts_with("v₁ (λ₁ = ")).count(),
        2
    );
    assert_eq!(
        labels.iter().filter(|t| t.starts_with("v₂ (λ₂ = ")).count(),
        2
    );
}

/// `--png`: a PNG at 300 dpi (the SVG's 326 px width × 300/96), text drawn with the embedded
/// font (this machine's fonts are not read).
#[test]
fn png_figures_are_pngs_at_300_dpi() {
    for args in [
        &["network", "run", "--png"][..],
        &["curve", "run", "ens", "--png"][..],
        &["orientation", "run", "--step", "1", "--out", "o.png"][..],
    ] {
        let path = plot(args);
        assert_eq!(path.extension().unwrap(), "png");
        let bytes = read(&path);
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n");
        let width = u32::from_be_bytes(bytes[16..20].try_into().unwrap());
        assert_eq!(width, (326.0f64 * 300.0 / 96.0).round() as u32);
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        let partial = path.with_file_name(format!(".{name}.partial.png"));
        assert!(!partial.exists(), "no temporary left");
    }
}

/// Bad input: each is one `error:` line naming the problem and what is allowed.
#[test]
fn bad_input_is_a_clear_error() {
    let e = plot_error(&["network", "nowhere"]);
    assert!(e.contains("nowhere: no such directory"), "{e}");
    let e = plot_error(&["curve", "run", "nowhere"]);
    assert!(e.contains("nowhere: no such directory"), "{e}");

    std::fs::create_dir_all(runs().join("empty")).unwrap();
    for kind in [
        &["network", "empty"][..],
        &["curve", "empty"],
        &["orientation", "empty", "--step", "1"],
    ] {
        let e = plot_error(kind);
        assert!(e.contains("empty: not a mikado run directory"), "{e}");
    }

    let e = plot_error(&["network", "run", "--step", "2"]);
    assert!(e.contains("step 2 has no VTK snapshot"), "{e}");
    assert!(e.contains("the steps that have one: 1, 3"), "{e}");
    let e = plot_error(&["orientation", "run", "--step", "7"]);
    assert!(e.contains("step 7 has no orientation snapshot"), "{e}");
    assert!(e.contains("the steps that have one: 1, 3"), "{e}");

    for kind in [
        &["network", "ens"][..],
        &["orientation", "ens", "--step", "1"],
    ] {
        let e = plot_error(kind);
        assert!(
            e.contains("ens: an ensemble directory") && e.contains("seed_1"),
            "{e}"
        );
    }
    let e = plot_error(&["network", "plain", "--step", "3"]);
    assert!(e.contains("no VTK snapshot") && e.contains("--vtk"), "{e}");
    let e = plot_error(&["network", "plain"]);
    assert!(e.contains("no VTK snapshot") && e.contains("--vtk"), "{e}");
    let e = plot_error(&["orientation", "plain", "--step", "3"]);
    assert!(
        e.contains("no orientation snapshot") && e.contains("--snapshots"),
        "{e}"
    );

    let e = plot_error(&["curve", "run", "--png", "--out", "x.svg"]);
    assert!(e.contains("--png") && e.contains(".svg"), "{e}");
    let e = plot_error(&["network", "run", "--force-limit", "-1"]);
    assert!(e.contains("--force-limit -1"), "{e}");
    for out in ["no/such/dir/c.svg", "no/such/dir/c.png"] {
        let e = plot_error(&["curve", "run", "--out", out]);
        assert!(
            e.contains("the directory no/such/dir does not exist"),
            "{e}"
        );
    }

    // A partial run is drawn, and labelled with its status.
    let partial = runs().join("partial");
    std::fs::create_dir_all(&partial).unwrap();
    std::fs::copy(runs().join("plain/curve.csv"), partial.join("curve.csv")).unwrap();
    std::fs::write(partial.join("status.json"), r#"{"status": "running"}"#).unwrap();
    let text = svg(&plot(&["curve", "partial"]));
    assert!(texts(&text).iter().any(|t| t == "partial (running)"));

    // A damaged file names itself.
    let bad = runs().join("bad");
    std::fs::create_dir_all(&bad).unwrap();
    std::fs::write(bad.join("curve.csv"), "stage,step,gamma,tau\nshear,1,0.1\n").unwrap();
    let e = plot_error(&["curve", "bad"]);
    assert!(
        e.contains("curve.csv: row 1 has 3 fields, the header 4"),
        "{e}"
    );
    std::fs::write(
        bad.join("curve.csv"),
        "stage,step,gamma,tau\nshear,1,0.1,x\n",
    )
    .unwrap();
    let e = plot_error(&["curve", "bad"]);
    assert!(
        e.contains("curve.csv: row 1: tau = `x` is not a finite number"),
        "{e}"
    );
}
