//! A few cases of the hard-case suite (issue 10, part 6) as `#[ignore]`d tests: each case must
//! converge every scheduled step (every stage finished) with no step over 50 Newton iterations,
//! the issue's target ("All hard cases converge. No step needs more than 50 iterations.").
//!
//! The cases are those of `tests/support/hardcases.rs`, the definitions the `hardcases` example
//! runs, so a test and the report's row are the same computation. Each test's doc comment gives
//! its command, and the example command that writes the same case's row. No time cap is applied
//! (no timed tests): a step is bounded by the solver's iteration limit and step cuts.

// The example uses the report helpers that these tests do not.
#[allow(dead_code)]
#[path = "support/hardcases.rs"]
mod hardcases;

/// Runs the named case and asserts the issue's targets for it.
fn assert_converges(name: &str) {
    let case = hardcases::by_name(name).unwrap_or_else(|| panic!("no hard case named `{name}`"));
    let out = hardcases::run(&case, f64::INFINITY);
    assert_eq!(
        out.status,
        hardcases::Status::Converged,
        "{name}: {} after {} of {} steps",
        out.status.describe(),
        out.iterations.len(),
        out.scheduled
    );
    assert!(
        !out.iterations.is_empty(),
        "{name}: converged without a single step"
    );
    let worst = out.worst_iterations().unwrap_or(0);
    let at = out.iterations.iter().position(|&n| n == worst).unwrap_or(0) + 1;
    assert!(
        worst <= hardcases::MAX_ITERATIONS_PER_STEP,
        "{name}: step {at} took {worst} Newton iterations (target ≤ {}); mean {:.2} per step",
        hardcases::MAX_ITERATIONS_PER_STEP,
        out.mean_iterations().unwrap_or(f64::NAN)
    );
}

/// ρ̄ 13, l_b 1e-3, seed 1, RVE: the network and loading of `mikado run`'s built-in example.
///
/// `cargo test --release -p mikado-workspace --test hardcases -- --ignored --exact sweep_rho13_lb1e3_seed1_rve`
/// (row: `cargo run --release -p mikado-workspace --example hardcases -- --filter sweep/rho13/lb1e-3/seed1/rve`)
#[test]
#[ignore = "release-mode solver run; see the doc comment for the command"]
fn sweep_rho13_lb1e3_seed1_rve() {
    assert_converges("sweep/rho13/lb1e-3/seed1/rve");
}

/// The stiff end of the sweep: ρ̄ 13, l_b 1e-4, seed 1, unit cell.
///
/// `cargo test --release -p mikado-workspace --test hardcases -- --ignored --exact sweep_rho13_lb1e4_seed1_unit_cell`
/// (row: `cargo run --release -p mikado-workspace --example hardcases -- --filter sweep/rho13/lb1e-4/seed1/unit-cell`)
#[test]
#[ignore = "release-mode solver run; see the doc comment for the command"]
fn sweep_rho13_lb1e4_seed1_unit_cell() {
    assert_converges("sweep/rho13/lb1e-4/seed1/unit-cell");
}

/// ρ̄ 13, l_b 1e-4, seed 2, unit cell: at step 10 (from Γ = 0.09, next to an instability) the
/// tangent prediction puts nodes far away, and the predictor guard's shifted tangent
/// (`StepperSettings::predictor_guard_shifts`) keeps the step at 21 iterations; from the plain
/// prediction it took 84.
///
/// `cargo test --release -p mikado-workspace --test hardcases -- --ignored --exact sweep_rho13_lb1e4_seed2_unit_cell`
/// (row: `cargo run --release -p mikado-workspace --example hardcases -- --filter sweep/rho13/lb1e-4/seed2/unit-cell`)
#[test]
#[ignore = "release-mode solver run; see the doc comment for the command"]
fn sweep_rho13_lb1e4_seed2_unit_cell() {
    assert_converges("sweep/rho13/lb1e-4/seed2/unit-cell");
}

/// A free box (F1 = F2 = 0) without liquid to Γ = 0.8, ρ̄ 13, seed 1.
///
/// `cargo test --release -p mikado-workspace --test hardcases -- --ignored --exact free_box_rho13_seed1`
/// (row: `cargo run --release -p mikado-workspace --example hardcases -- --filter free-box/rho13/seed1`)
#[test]
#[ignore = "release-mode solver run; see the doc comment for the command"]
fn free_box_rho13_seed1() {
    assert_converges("free-box/rho13/seed1");
}

/// Pre-compression by 5 % (F1 = 0), then shear to Γ = 0.5 at that box, ρ̄ 13, seed 1.
///
/// `cargo test --release -p mikado-workspace --test hardcases -- --ignored --exact precompression_rho13_seed1`
/// (row: `cargo run --release -p mikado-workspace --example hardcases -- --filter precompression/rho13/seed1`)
#[test]
#[ignore = "release-mode solver run; see the doc comment for the command"]
fn precompression_rho13_seed1() {
    assert_converges("precompression/rho13/seed1");
}

/// Crossings 1e-6 L apart with a merge distance of 1e-6 L, ρ̄ 13, seed 1.
///
/// `cargo test --release -p mikado-workspace --test hardcases -- --ignored --exact close_crossings_rho13_seed1`
/// (row: `cargo run --release -p mikado-workspace --example hardcases -- --filter close-crossings/rho13/seed1`)
#[test]
#[ignore = "release-mode solver run; see the doc comment for the command"]
fn close_crossings_rho13_seed1() {
    assert_converges("close-crossings/rho13/seed1");
}

/// Hinged crosslinks, ρ̄ 13, seed 1.
///
/// `cargo test --release -p mikado-workspace --test hardcases -- --ignored --exact hinged_rho13_seed1`
/// (row: `cargo run --release -p mikado-workspace --example hardcases -- --filter hinged/rho13/seed1`)
#[test]
#[ignore = "release-mode solver run; see the doc comment for the command"]
fn hinged_rho13_seed1() {
    assert_converges("hinged/rho13/seed1");
}

/// The suite is what the issue lists: unique names; the sweep is ρ̄ {7, 13, 20} × l_b × seeds
/// 1–6 × 2 models plus ρ̄ 38 with seeds 1–2 (3·3·6·2 + 3·2·2 = 120 cases, 50 steps to Γ = 0.5);
/// every other kind is present; the quick subset is at ρ̄ 13 in a 4L box and has each kind it
/// runs more than once only in the sweep.
#[test]
fn suite_lists_the_issue_cases() {
    use hardcases::{Kind, NetworkSpec};
    let all = hardcases::all();
    let mut names: Vec<_> = all.iter().map(|c| c.name.as_str()).collect();
    names.sort_unstable();
    let n = names.len();
    names.dedup();
    assert_eq!(names.len(), n, "case names must be unique");
    let sweep: Vec<_> = all.iter().filter(|c| c.kind == Kind::Sweep).collect();
    assert_eq!(sweep.len(), 120);
    for c in &sweep {
        assert_eq!(c.scheduled_steps(), 50, "{}", c.name);
        assert_eq!(c.stages[0].spec(mikado::MacroDof::U12).target, Some(0.5));
    }
    for k in Kind::ALL {
        assert!(all.iter().any(|c| c.kind == k), "no case of kind {k:?}");
    }
    let quick: Vec<_> = all.iter().filter(|c| c.quick).collect();
    assert!(!quick.is_empty());
    for c in &quick {
        let (density, side) = match c.network {
            NetworkSpec::Generated {
                density, box_side, ..
            }
            | NetworkSpec::CloseCrossings {
                density, box_side, ..
            } => (density, box_side),
        };
        assert_eq!((density, side), (13.0, hardcases::BOX), "{}", c.name);
    }
    for k in Kind::ALL.into_iter().filter(|&k| k != Kind::LargeBox) {
        assert!(quick.iter().any(|c| c.kind == k), "quick has no {k:?} case");
    }
}

/// The close-crossings recipe places the crossing where it says. With a merge distance below
/// the offset (0.5e-6 L) nothing merges and the shortest segment is the piece of A between the
/// two crossings, `CLOSE_OFFSET` long: positions are O(4 L), so round-off in the crossing arcs
/// is O(1e-15 L), far inside the 1e-12 L allowed. The recipe's other two distances,
/// `1e-6 |tan φ|` along the new filament and `1e-6/|cos φ|` along B, are at most 1.73e-6 and
/// 2e-6 L for its angles (0.5 ≤ |cos φ| ≤ 0.87); with a merge distance of 2.5e-6 L, above all
/// three, the crossings near the anchor merge and no segment is shorter than 2.5e-6 L.
#[test]
fn close_crossings_network_places_the_crossing_1e6_from_another() {
    let shortest = |merge: f64| {
        let (net, note) = hardcases::close_crossings_network(
            13.0,
            hardcases::BOX,
            1,
            hardcases::CLOSE_OFFSET,
            merge,
        )
        .expect("network builds");
        let s = net
            .segments
            .iter()
            .map(|s| s.length)
            .fold(f64::INFINITY, f64::min);
        (s, note)
    };
    let (apart, note) = shortest(0.5e-6);
    assert!(
        (apart - hardcases::CLOSE_OFFSET).abs() <= 1e-12,
        "shortest segment {apart:e} L, expected {:e}; {note}",
        hardcases::CLOSE_OFFSET
    );
    let (merged, note) = shortest(2.5e-6);
    assert!(merged > 2.5e-6, "shortest segment {merged:e} L; {note}");
}
