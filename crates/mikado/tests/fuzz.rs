//! Issue 13 target: no panic on any fuzzed scene or filament list. Scene TOML and filament-list
//! JSON go through the path of `mikado run`: [`Scene::from_toml_str`] (or
//! [`Scene::from_file`] for raw bytes), [`Scene::apply`] with random overrides (the flags),
//! [`Scene::resolved`], [`Scene::warnings`], [`Scene::config`], the network source's
//! [`load`](mikado::scene::NetworkSource::load) (generated, or the fuzzed filament list),
//! `Simulation::builder(..).config(..).build()` and, for small problems, the first steps.
//! Every input gives `Ok` or a typed error whose message is not empty; a panic fails the test.
//! A scene that resolves also writes itself as TOML and reads back to the same scene.
//!
//! The inputs are built near the valid ones, so that they reach the later stages: every known
//! key of every section, each present with probability 1/2, holding one of a few plausible
//! values for that key (valid ones, and some of the right type but out of range or in
//! conflict) or, in 1 of 40, any TOML value of any type (numbers degenerate and huge, strings,
//! booleans, dates, arrays, inline tables); in 1 of 40 tables an unknown key (`lenght`,
//! `bogus`), in 1 of 100 a section of the wrong type. Filament lists are JSON built the same
//! way (`box`, 40 to 89 `filaments` with `x`, `y`, `theta`, `length`, `points`; in a third of
//! the lists one filament with a field removed, of any JSON value or type, or an unknown key). Raw bytes (any, or from a TOML/JSON alphabet)
//! go to both parsers.
//!
//! Case counts (the default run, the test profile: about 6 s on the shared 2 cores): 192
//! structured scenes, 192 structured filament lists, 256 byte strings (about half each as a
//! scene file and as a filament list). How far they got on one run (printed with
//! `--nocapture`; `FUZZ_DEBUG=1` prints why each input stopped): of the scenes, 91 parsed, 31
//! resolved and configured, 27 loaded a network, 13 built a simulation and took 14 steps; of the
//! lists, 111 loaded, 91 built and took 182 steps; of the byte strings, 123 parsed (the
//! filament-list half, with a valid scene) and none loaded. The larger run, 5 000 scenes, 5 000
//! lists and 20 000 byte strings, is `cargo test -p mikado --test fuzz -- --ignored` (660 s on
//! the shared machine; of the scenes 2312 parsed, 778 configured, 632 loaded, 224 built; of the
//! lists 2877 loaded, 2424 built; no panic). The
//! spliced scenes and lists of `tests/scene.rs` (`mod fuzz`) and mikado-network's
//! `tests/no_panic.rs` complement these.

use mikado::{Overrides, Scene, Simulation};
use proptest::prelude::*;
use proptest::test_runner::{Config as RunnerConfig, TestRunner};
use std::path::Path;

/// A fresh directory for one test's files, removed when the test passes.
fn temp_dir(tag: &str) -> mikado_testkit::TempDir {
    mikado_testkit::TempDir::new("mikado-fuzz", tag)
}

/// A number as TOML writes it, `nan` and `inf` included.
fn toml_float(v: f64) -> String {
    if v.is_nan() {
        "nan".into()
    } else if v.is_infinite() {
        if v > 0.0 { "inf" } else { "-inf" }.into()
    } else {
        format!("{v:?}")
    }
}

/// The names that the scene's enums take, and some that they do not.
const WORDS: [&str; 37] = [
    "rve",
    "unit-cell",
    "periodic",
    "rigid",
    "hinged",
    "fixed",
    "free",
    "free-x",
    "free-y",
    "none",
    "penalty",
    "incompressible",
    "newton",
    "incremental",
    "fire",
    "fire-newton",
    "tangent",
    "hermite",
    "secant",
    "auto",
    "llt",
    "ldlt",
    "LineSearch",
    "TrustRegion",
    "chord",
    "bowing",
    "arc-length",
    "unwrap",
    "cut",
    "",
    "list.json",
    "missing.json",
    "..",
    "/",
    "shear",
    "Γ é √",
    "a\"b\\c",
];

/// Any TOML value, of any type, often degenerate (an integer past i64 too).
fn any_value() -> impl Strategy<Value = String> {
    let scalar = prop_oneof![
        prop::sample::select(vec![
            "0", "1", "-1", "2", "13", "0.5", "-0.5", "1e-3", "1e300", "-1e300", "1e-300", "nan",
            "inf", "-inf", "-0.0", "4.0", "100", "1e7", "1e12",
        ])
        .prop_map(String::from),
        any::<f64>().prop_map(toml_float),
        any::<i64>().prop_map(|v| v.to_string()),
        Just("18446744073709551615".to_string()),
        prop::sample::select(WORDS.to_vec()).prop_map(|w| format!("{w:?}")),
        any::<bool>().prop_map(|b| b.to_string()),
        Just("1979-05-27T07:32:00Z".to_string()),
        Just("07:32:00".to_string()),
    ];
    scalar.prop_recursive(2, 12, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(|v| format!("[{}]", v.join(", "))),
            prop::collection::vec(
                (prop::sample::select(vec!["x", "steps", "kind"]), inner),
                0..3
            )
            .prop_map(|kv| {
                let mut seen = std::collections::HashSet::new();
                let body: Vec<String> = kv
                    .into_iter()
                    .filter(|(k, _)| seen.insert(*k))
                    .map(|(k, v)| format!("{k} = {v}"))
                    .collect();
                format!("{{ {} }}", body.join(", "))
            }),
        ]
    })
}

/// A key's value: one of the key's `plausible` values (the valid ones come first, then a few of
/// the right type but out of range or in conflict): from the first half in 31 of 40, from all
/// in 8 of 40; in 1 of 40, anything.
fn value(plausible: &'static [&'static str]) -> impl Strategy<Value = String> {
    prop_oneof![
        31 => prop::sample::select(plausible[..plausible.len().div_ceil(2)].to_vec()).prop_map(String::from),
        8 => prop::sample::select(plausible.to_vec()).prop_map(String::from),
        1 => any_value(),
    ]
}

/// How often key `k` is present: the required ones nearly always, those that conflict with
/// others seldom, the rest half the time.
fn presence(k: &str) -> f64 {
    match k {
        "density" | "steps" => 0.95,
        "gamma" => 0.8,
        "eps1" | "eps2" | "ei" => 0.15,
        "free_shear" => 0.1,
        "bulk_modulus" | "diameter" => 0.1,
        _ => 0.5,
    }
}

/// One table: each key present with probability [`presence`], and in 1 of 40 tables an
/// unknown key.
fn table(keys: &'static [(&'static str, &'static [&'static str])]) -> BoxedStrategy<Vec<String>> {
    let entries: Vec<BoxedStrategy<Option<String>>> = keys
        .iter()
        .map(|&(k, plausible)| {
            let p = presence(k);
            prop::option::weighted(p, value(plausible))
                .prop_map(move |v| v.map(|v| format!("{k} = {v}")))
                .boxed()
        })
        .collect();
    (
        entries,
        prop::option::weighted(
            0.025,
            (
                prop::sample::select(vec!["lenght", "bogus", "Density"]),
                any_value(),
            ),
        ),
    )
        .prop_map(|(lines, extra)| {
            let mut lines: Vec<String> = lines.into_iter().flatten().collect();
            if let Some((k, v)) = extra {
                lines.push(format!("{k} = {v}"));
            }
            lines
        })
        .boxed()
}

const TOP: &[(&str, &[&str])] = &[
    ("model", &["\"rve\"", "\"unit-cell\"", "\"periodic\""]),
    ("crosslinks", &["\"rigid\"", "\"hinged\""]),
];
const NETWORK_GENERATED: &[(&str, &[&str])] = &[
    (
        "density",
        &["3.0", "5.0", "8.0", "3.0", "5.0", "8.0", "0.2", "1e-6"],
    ),
    (
        "box",
        &[
            "[2.5, 2.5]",
            "[3.0, 2.5]",
            "[2.5, 2.5]",
            "[3.0, 2.5]",
            "[1.5, 1.5]",
            "[4.0, 4.0, 4.0]",
            "[]",
        ],
    ),
    ("seed", &["1", "2", "3", "0", "9223372036854775807"]),
    ("length", &["1.0", "0.8", "1.0", "0.8", "2.0"]),
    (
        "merge_distance",
        &["1e-4", "0.01", "1e-4", "0.01", "0.02", "0.0"],
    ),
];
const NETWORK_FILES: &[(&str, &[&str])] = &[
    ("merge_distance", &["1e-4", "0.01", "0.02"]),
    ("file", &["\"list.json\"", "\"missing.json\""]),
    (
        "filaments",
        &["\"list.json\"", "\"list.json\"", "\"missing.json\""],
    ),
];
const MATERIAL: &[(&str, &[&str])] = &[
    (
        "bending_length",
        &["1e-2", "1e-3", "1e-2", "1e-3", "10.0", "1e-9"],
    ),
    ("ea", &["1.0", "2.0", "1.0", "2.0", "0.0"]),
    ("ei", &["1e-4", "1e-6"]),
];
const MESH: &[(&str, &[&str])] = &[
    ("elements_per_segment", &["1", "2", "1", "2", "0", "10001"]),
    (
        "max_element_length",
        &["0.1", "0.5", "100.0", "0.1", "0.5", "100.0", "0.0"],
    ),
    (
        "min_element_bending_lengths",
        &["1.0", "0.0", "1.0", "0.0", "-1.0"],
    ),
    (
        "axial_strain",
        &["\"chord\"", "\"bowing\"", "\"arc-length\"", "\"arc\""],
    ),
    ("grading", &["0.0", "0.5", "0.0", "0.5", "1.0", "-0.1"]),
];
const STAGE: &[(&str, &[&str])] = &[
    ("name", &["\"shear\"", "\"a,b\"", "\"\""]),
    ("steps", &["1", "2", "3", "1", "2", "3", "0"]),
    (
        "gamma",
        &["0.05", "-0.05", "0.2", "0.05", "-0.05", "0.2", "101.0"],
    ),
    ("eps1", &["0.05", "-0.05", "-1.94"]),
    ("eps2", &["-0.05", "0.1"]),
    ("bc", &["\"fixed\"", "\"free\"", "\"free-x\"", "\"free-y\""]),
    ("free_shear", &["true", "false"]),
];
const LIQUID: &[(&str, &[&str])] = &[
    ("kind", &["\"none\"", "\"penalty\"", "\"incompressible\""]),
    (
        "bulk_modulus",
        &["2.15e9", "1e3", "2.15e9", "1e3", "1e13", "-1.0"],
    ),
    ("diameter", &["7e-4", "0.0", "7e-4", "0.0", "0.5", "1.0"]),
];
const SOLVER: &[(&str, &[&str])] = &[
    (
        "kind",
        &[
            "\"newton\"",
            "\"incremental\"",
            "\"fire\"",
            "\"fire-newton\"",
        ],
    ),
    ("tolerance", &["1e-6", "1e-3", "1e-6", "1e-3", "1.0", "0.0"]),
    ("max_iterations", &["5", "200", "5", "200", "0"]),
    ("max_step_cuts", &["0", "2", "0", "2", "61"]),
    ("max_continuations", &["0", "10", "0", "10", "1001"]),
    (
        "predictor",
        &["\"tangent\"", "\"secant\"", "\"auto\"", "\"none\""],
    ),
    ("linear_solver", &["\"llt\"", "\"ldlt\""]),
    ("globalisation", &["\"LineSearch\"", "\"TrustRegion\""]),
    ("parallel_assembly", &["true", "false"]),
    ("retraction", &["true", "false"]),
    ("relaxation", &["true", "false"]),
    ("predictor_guard", &["true", "false"]),
];
const OUTPUTS: &[(&str, &[&str])] = &[
    ("directory", &["\"out\"", "\"\""]),
    (
        "snapshot_strains",
        &["[]", "[0.0, 0.05]", "[]", "[0.0, 0.05]", "[nan]", "[1e300]"],
    ),
    ("orientation_bins", &["18", "1", "18", "1", "0", "100001"]),
    ("vtk", &["\"unwrap\"", "\"cut\"", "\"both\""]),
];

/// A section `[name]` with its lines, or none; in 1 of 100 scenes the section is a plain key of
/// another type instead.
fn section(
    name: &'static str,
    keys: &'static [(&'static str, &'static [&'static str])],
) -> BoxedStrategy<String> {
    prop_oneof![
        99 => prop::option::of(table(keys)).prop_map(move |t| match t {
            Some(lines) => format!("[{name}]\n{}\n", lines.join("\n")),
            None => String::new(),
        }),
        1 => any_value().prop_map(move |v| format!("{name} = {v}\n")),
    ]
    .boxed()
}

/// A whole scene: the top keys, then the sections; the network generated (with `file` or
/// `filaments` too, a conflict, in 1 of 10), or from `file` / `filaments`; 1 to 2 stages (none
/// in 1 of 20).
fn scene_text() -> impl Strategy<Value = String> {
    let network = prop_oneof![
        6 => (table(NETWORK_GENERATED), prop::option::weighted(0.1, table(NETWORK_FILES)))
            .prop_map(|(a, b)| format!("[network]\n{}\n{}\n", a.join("\n"), b.unwrap_or_default().join("\n"))),
        3 => table(NETWORK_FILES).prop_map(|l| format!("[network]\n{}\n", l.join("\n"))),
        1 => section("network", NETWORK_GENERATED),
    ];
    (
        table(TOP),
        network,
        section("material", MATERIAL),
        section("mesh", MESH),
        prop_oneof![19 => prop::collection::vec(table(STAGE), 1..3), 1 => Just(Vec::new())],
        section("liquid", LIQUID),
        section("solver", SOLVER),
        section("outputs", OUTPUTS),
    )
        .prop_map(
            |(top, network, material, mesh, stages, liquid, solver, outputs)| {
                let mut text = top.join("\n") + "\n";
                for s in [network, material, mesh] {
                    text.push_str(&s);
                }
                for st in stages {
                    text.push_str(&format!("[[stages]]\n{}\n", st.join("\n")));
                }
                for s in [liquid, solver, outputs] {
                    text.push_str(&s);
                }
                text
            },
        )
}

/// The flags of `mikado run` as overrides, mostly absent, sometimes degenerate.
fn overrides() -> impl Strategy<Value = Overrides> {
    let num = |plausible: &'static [f64]| {
        prop::option::weighted(
            0.02,
            prop_oneof![
                3 => prop::sample::select(plausible.to_vec()),
                1 => prop::sample::select(vec![0.0, -1.0, f64::NAN, f64::INFINITY, 1e300, -13.0]),
            ],
        )
    };
    (
        num(&[8.0, 13.0]),
        prop::option::weighted(
            0.1,
            prop::sample::select(vec![[2.5, 2.5], [1.5, 1.5], [f64::NAN, 2.0]]),
        ),
        num(&[1e-2, 1e-3]),
        num(&[0.1, -0.1, -0.5]),
        prop::option::weighted(0.02, prop::sample::select(vec![0usize, 1, 2, usize::MAX])),
        num(&[2.15e9, 1e3]),
        num(&[7e-4, 0.0]),
        prop::option::weighted(0.02, prop::sample::select(vec![0usize, 1, 3, usize::MAX])),
        num(&[0.1, 100.0]),
        num(&[1e-4, 0.01]),
    )
        .prop_map(
            |(density, box_size, lb, gamma, steps, k, d, eps, h, merge)| Overrides {
                density,
                box_size,
                bending_length: lb,
                gamma_max: gamma,
                steps,
                bulk_modulus: k,
                diameter: d,
                elements_per_segment: eps,
                max_element_length: h,
                merge_distance: merge,
                ..Overrides::default()
            },
        )
}

/// Any JSON value, of any type, often degenerate.
fn any_json() -> impl Strategy<Value = String> {
    let scalar = prop_oneof![
        prop::sample::select(vec![
            "0",
            "1",
            "-1",
            "0.5",
            "3.0",
            "1e300",
            "-1e300",
            "1e-300",
            "1e400",
            "-0.0",
            "null",
            "true",
            "\"x\"",
            "\"\"",
            "18446744073709551616",
        ])
        .prop_map(String::from),
        any::<f64>()
            .prop_filter("finite", |v| v.is_finite())
            .prop_map(|v| format!("{v:?}")),
    ];
    scalar.prop_recursive(2, 10, 3, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..3).prop_map(|v| format!("[{}]", v.join(","))),
            prop::collection::vec(inner, 0..2).prop_map(|v| {
                let body: Vec<String> = v
                    .iter()
                    .enumerate()
                    .map(|(i, v)| format!("\"k{i}\":{v}"))
                    .collect();
                format!("{{{}}}", body.join(","))
            }),
        ]
    })
}

/// One filament object, valid: `x`, `y`, `theta` and `length` (0.8 to 1.2), and in 1 of 200 a
/// polyline `points` (2 to 4 points, steps up to 0.4 L in x and y) with `length` its contour
/// length.
fn filament_json() -> impl Strategy<Value = Vec<(&'static str, String)>> {
    let num = |r: std::ops::Range<f64>| r.prop_map(|v| format!("{v:?}"));
    (
        num(-1.0..4.0),
        num(-1.0..4.0),
        num(-4.0..4.0),
        num(0.8..1.2),
        prop::option::weighted(
            0.005,
            (
                (0.0f64..2.5, 0.0f64..2.5),
                prop::collection::vec((-0.4f64..0.4, -0.4f64..0.4), 1..4),
            ),
        ),
    )
        .prop_map(|(x, y, theta, length, points)| {
            let mut fields = vec![("x", x), ("y", y), ("theta", theta)];
            match points {
                None => fields.push(("length", length)),
                Some(((x0, y0), steps)) => {
                    let mut p = vec![(x0, y0)];
                    for (dx, dy) in &steps {
                        let (px, py) = p[p.len() - 1];
                        p.push((px + dx, py + dy));
                    }
                    let contour: f64 = steps.iter().map(|(dx, dy)| dx.hypot(*dy)).sum();
                    let pts: Vec<String> =
                        p.iter().map(|(a, b)| format!("[{a:?},{b:?}]")).collect();
                    fields.push(("length", format!("{contour:?}")));
                    fields.push(("points", format!("[{}]", pts.join(","))));
                }
            }
            fields
        })
}

/// What is done to one filament of a list: a field removed, a field's value replaced by any
/// JSON value, or an unknown key added.
#[derive(Clone, Debug)]
enum Corruption {
    Remove,
    Replace(String),
    Unknown(&'static str, String),
}

/// A filament list: `box` (odd or of another type in 1 of 10), `filaments` (40 to 89 of length
/// 0.8 to 1.2 in a 2.5 L box: ρ̄ from about 6 to 14, around the rigidity percolation; another
/// type in 1 of 40), one filament corrupted in 1 of 3 lists, an unknown top-level key in 1 of
/// 40.
fn filament_list_json() -> impl Strategy<Value = String> {
    let corruption = prop_oneof![
        Just(Corruption::Remove),
        any_json().prop_map(Corruption::Replace),
        (prop::sample::select(vec!["lenght", "bogus"]), any_json())
            .prop_map(|(k, v)| Corruption::Unknown(k, v)),
    ];
    (
        prop_oneof![
            36 => prop::sample::select(vec!["[2.5,2.5]", "[3.0,2.5]"]).prop_map(String::from),
            3 => prop::sample::select(vec!["[1.0,1.0]", "[2.5]", "[2.5,2.5,2.5]", "[0,2.5]", "[-1,2]"]).prop_map(String::from),
            1 => any_json(),
        ],
        prop_oneof![
            39 => (
                prop::collection::vec(filament_json(), 40..90),
                prop::option::weighted(1.0 / 3.0, (any::<prop::sample::Index>(), 0usize..5, corruption)),
            )
                .prop_map(|(mut fil, bad)| {
                    if let Some((i, field, c)) = bad {
                        let f = &mut fil[i.index(40)];
                        let k = field.min(f.len() - 1);
                        match c {
                            Corruption::Remove => {
                                f.remove(k);
                            }
                            Corruption::Replace(v) => f[k].1 = v,
                            Corruption::Unknown(name, v) => f.push((name, v)),
                        }
                    }
                    let items: Vec<String> = fil
                        .iter()
                        .map(|f| {
                            let body: Vec<String> =
                                f.iter().map(|(k, v)| format!("\"{k}\":{v}")).collect();
                            format!("{{{}}}", body.join(","))
                        })
                        .collect();
                    format!("[{}]", items.join(","))
                }),
            1 => any_json(),
        ],
        prop::option::weighted(0.025, (prop::sample::select(vec!["bogus", "Box"]), any_json())),
    )
        .prop_map(|(bx, fil, extra)| {
            let extra = extra.map(|(k, v)| format!(",\"{k}\":{v}")).unwrap_or_default();
            format!("{{\"box\":{bx},\"filaments\":{fil}{extra}}}")
        })
}

/// How far the inputs got, printed with `--nocapture`: parsed, resolved and configured, network
/// loaded, simulation built, a step taken.
#[derive(Default, Debug)]
struct Reached {
    parsed: usize,
    configured: usize,
    loaded: usize,
    built: usize,
    stepped: usize,
}

/// With `FUZZ_DEBUG` set, prints where and why an input stopped (to tune the generators).
fn debug(stage: &str, e: &dyn std::fmt::Display) {
    if std::env::var_os("FUZZ_DEBUG").is_some() {
        eprintln!("{stage}: {}", e.to_string().lines().next().unwrap_or(""));
    }
}

/// Unknowns up to which the first steps are taken (a debug step of this size takes
/// milliseconds).
const STEP_UNKNOWNS: usize = 1500;

/// The path of `mikado run` for a scene `text` in `dir` (the filament list at `dir/list.json`).
/// Errors must display; any panic fails the caller.
fn drive_scene(
    parsed: Result<Scene, mikado::SceneError>,
    overrides: &Overrides,
    dir: &Path,
    r: &mut Reached,
) {
    let mut scene = match parsed {
        Ok(s) => s,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            debug("parse", &e);
            return;
        }
    };
    r.parsed += 1;
    let _ = scene.warnings();
    let _ = scene.config();
    if let Err(e) = scene.apply(overrides) {
        assert!(!e.to_string().is_empty());
        debug("apply", &e);
        return;
    }
    let resolved = match scene.resolved(dir) {
        Ok(s) => s,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            debug("resolve", &e);
            return;
        }
    };
    let _ = resolved.warnings();
    let config = match resolved.config() {
        Ok(c) => c,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            debug("config", &e);
            return;
        }
    };
    r.configured += 1;
    // The resolved scene is what `mikado run` writes as scene.toml: it reads back unchanged.
    let text = resolved
        .to_toml()
        .expect("a configured scene writes as TOML");
    let back = Scene::from_toml_str(&text, "scene.toml").expect("scene.toml reads back");
    assert_eq!(back.to_toml().unwrap(), text, "scene.toml round trip");
    let network = match resolved
        .network
        .source(Path::new(""))
        .and_then(|s| s.load())
    {
        Ok(n) => n,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            debug("load", &e);
            return;
        }
    };
    r.loaded += 1;
    let mut sim = match Simulation::builder(network).config(config).build() {
        Ok(s) => s,
        Err(e) => {
            assert!(!e.to_string().is_empty());
            debug("build", &e);
            return;
        }
    };
    r.built += 1;
    if sim.n_unknowns() <= STEP_UNKNOWNS {
        for _ in 0..2 {
            match sim.step() {
                Ok(Some(rec)) => {
                    r.stepped += 1;
                    let _ = rec.row.to_csv();
                }
                Ok(None) => break,
                Err(e) => {
                    assert!(!e.to_string().is_empty());
                    break;
                }
            }
        }
    }
}

/// Runs `cases` structured scenes, each with a structured filament list at `list.json`.
fn structured(cases: u32) {
    let dir = temp_dir("structured");
    let r = std::cell::RefCell::new(Reached::default());
    let mut runner = TestRunner::new(RunnerConfig::with_cases(cases));
    let strategy = (scene_text(), filament_list_json(), overrides());
    runner
        .run(&strategy, |(text, list, o)| {
            std::fs::write(dir.join("list.json"), &list).unwrap();
            drive_scene(
                Scene::from_toml_str(&text, "fuzz.toml"),
                &o,
                &dir,
                &mut r.borrow_mut(),
            );
            Ok(())
        })
        .unwrap();
    let r = r.into_inner();
    eprintln!("structured scenes ({cases}): {r:?}");
    // The generator must reach every stage, or the test tests little.
    assert!(
        r.parsed > 0 && r.configured > 0 && r.loaded > 0 && r.built > 0,
        "{r:?}"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Runs `cases` structured filament lists through a minimal scene that loads them.
fn lists(cases: u32) {
    let dir = temp_dir("lists");
    let scene = "[network]\nfilaments = \"list.json\"\n\n[material]\nbending_length = 1e-2\n\n\
                 [mesh]\nmax_element_length = 100.0\n\n[[stages]]\nsteps = 2\ngamma = 0.05\n";
    let r = std::cell::RefCell::new(Reached::default());
    let mut runner = TestRunner::new(RunnerConfig::with_cases(cases));
    runner
        .run(&filament_list_json(), |list| {
            std::fs::write(dir.join("list.json"), &list).unwrap();
            drive_scene(
                Scene::from_toml_str(scene, "lists.toml"),
                &Overrides::default(),
                &dir,
                &mut r.borrow_mut(),
            );
            // A list with an unknown key never loads (issue 13, item 6).
            let unknown = list.replacen("{\"box\"", "{\"bogus\":1,\"box\"", 1);
            std::fs::write(dir.join("list.json"), &unknown).unwrap();
            let source = mikado::scene::NetworkSource::Filaments {
                path: dir.join("list.json"),
                merge_distance: 1e-4,
            };
            prop_assert!(source.load().is_err());
            Ok(())
        })
        .unwrap();
    let r = r.into_inner();
    eprintln!("filament lists ({cases}): {r:?}");
    assert!(r.loaded > 0 && r.built > 0, "{r:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Raw bytes: any, or from an alphabet of TOML and JSON punctuation, as a scene file and as a
/// filament list.
fn bytes(cases: u32) {
    let dir = temp_dir("bytes");
    let scene = "[network]\nfilaments = \"list.json\"\n\n[[stages]]\nsteps = 1\ngamma = 0.05\n";
    let r = std::cell::RefCell::new(Reached::default());
    let mut runner = TestRunner::new(RunnerConfig::with_cases(cases));
    let strategy = prop_oneof![
        prop::collection::vec(any::<u8>(), 0..200),
        "[\\[\\]{}=,.:\"'#\n a-z0-9_\\-+eé]{0,120}".prop_map(String::into_bytes),
    ];
    runner
        .run(&(strategy, any::<bool>()), |(b, as_list)| {
            if as_list {
                std::fs::write(dir.join("list.json"), &b).unwrap();
                drive_scene(
                    Scene::from_toml_str(scene, "bytes.toml"),
                    &Overrides::default(),
                    &dir,
                    &mut r.borrow_mut(),
                );
            } else {
                let path = dir.join("scene.toml");
                std::fs::write(&path, &b).unwrap();
                drive_scene(
                    Scene::from_file(&path),
                    &Overrides::default(),
                    &dir,
                    &mut r.borrow_mut(),
                );
            }
            Ok(())
        })
        .unwrap();
    let r = r.into_inner();
    eprintln!("byte strings ({cases}): {r:?}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn structured_scenes_give_typed_errors_not_panics() {
    structured(192);
}

#[test]
fn structured_filament_lists_give_typed_errors_not_panics() {
    lists(192);
}

#[test]
fn byte_strings_give_typed_errors_not_panics() {
    bytes(256);
}

/// The larger run: `cargo test -p mikado --test fuzz -- --ignored` (the workspace's test
/// profile optimises the dependencies; about 11 minutes on the shared 2 cores).
#[test]
#[ignore]
fn many_fuzzed_inputs_give_typed_errors_not_panics() {
    structured(5_000);
    lists(5_000);
    bytes(20_000);
}
