//! Why Newton's iterations per step grow with the box (issue 10, "iterations that do not grow
//! with the box"): measures whether a large box converges each step as slowly as the slowest of
//! its independent parts.
//!
//! A box of side `k·4L` holds about `k²` statistically independent regions of side 4L. If a
//! global Newton iteration resolves the regions in parallel and a step of the large box ends
//! when its slowest region is done, the large box needs, per step, the *maximum* over `k²`
//! regions of a 4L box's iterations. The example runs the built-in example scene (the hard-case
//! suite's `box/…` settings: periodic RVE, fixed box, ρ̄ 13, l_b 1e-3 L, simple shear to Γ = 0.5
//! in 50 steps) on `--seeds` independent 4L networks and on the large boxes, then prints, for
//! each large box, its measured iterations per step beside the per-step maximum over `k²` of the
//! 4L seeds (averaged over every choice of `k²` seeds, or over `--draws` random choices when
//! there are too many).
//!
//! ```sh
//! cargo run --release -p mikado-workspace --example growth                          # 8L, ~2 min
//! cargo run --release -p mikado-workspace --example growth -- --boxes 8,16 --seeds 20  # ~10 min
//! ```
//!
//! Iteration counts do not depend on the machine or its load; only the seconds printed do.

#[allow(dead_code)]
#[path = "../tests/support/hardcases.rs"]
mod hardcases;

use mikado::Simulation;

const USAGE: &str = "usage: growth [--boxes B1,B2,...] [--seeds N] [--draws D]";

/// The hard case whose settings every run takes (its network is replaced).
const TEMPLATE: &str = "box/8L/rho13/seed1";

/// Side of the small box, units of L.
const SMALL: f64 = 4.0;

/// Prints `message` and the usage, and exits with status 2.
fn fail(message: &str) -> ! {
    eprintln!("growth: {message}\n{USAGE}");
    std::process::exit(2);
}

/// Newton iterations of every step of the template scene on a generated ρ̄ 13 network of side
/// `side` and seed `seed`, and the wall seconds of the curve.
fn run(side: f64, seed: u64) -> (Vec<usize>, f64) {
    let mut case = hardcases::by_name(TEMPLATE).unwrap_or_else(|| fail("template case missing"));
    case.network = hardcases::NetworkSpec::Generated {
        density: 13.0,
        box_side: side,
        seed,
    };
    let (network, _) = hardcases::network(&case.network).unwrap_or_else(|e| fail(&e));
    let mut builder = Simulation::builder(network)
        .model(case.model)
        .crosslinks(case.crosslinks)
        .bending_length(case.bending_length);
    for s in &case.stages {
        builder = builder.stage(s.clone());
    }
    let mut sim = builder
        .build()
        .unwrap_or_else(|e| fail(&format!("{side}L seed {seed} does not build: {e}")));
    let start = std::time::Instant::now();
    let mut its = Vec::new();
    loop {
        match sim.step() {
            Ok(Some(rec)) => its.push(rec.row.newton_iterations),
            Ok(None) => break,
            Err(e) => fail(&format!("{side}L seed {seed}: {e}")),
        }
    }
    (its, start.elapsed().as_secs_f64())
}

fn mean(v: &[usize]) -> f64 {
    v.iter().sum::<usize>() as f64 / v.len().max(1) as f64
}

/// Mean over steps of the per-step maximum over the seeds `pick` of `runs`.
fn max_over(runs: &[Vec<usize>], pick: &[usize]) -> f64 {
    let steps = runs.iter().map(Vec::len).min().unwrap_or(0);
    let total: usize = (0..steps)
        .map(|s| pick.iter().map(|&r| runs[r][s]).max().unwrap_or(0))
        .sum();
    total as f64 / steps.max(1) as f64
}

/// Number of ways to choose `k` of `n`, saturating.
fn binomial(n: usize, k: usize) -> u128 {
    (0..k as u128).fold(1u128, |acc, i| acc.saturating_mul(n as u128 - i) / (i + 1))
}

/// Every `k`-subset of `0..n` in lexicographic order, passed to `f`.
fn for_each_subset(n: usize, k: usize, f: &mut dyn FnMut(&[usize])) {
    let mut idx: Vec<usize> = (0..k).collect();
    if k > n {
        return;
    }
    loop {
        f(&idx);
        let Some(i) = (0..k).rev().find(|&i| idx[i] != i + n - k) else {
            return;
        };
        idx[i] += 1;
        for j in i + 1..k {
            idx[j] = idx[j - 1] + 1;
        }
    }
}

/// Mean of [`max_over`] over every `k`-subset of the runs, or over `draws` pseudo-random subsets
/// (splitmix64 from a fixed seed: the same figures every time) when there are more than `draws`.
fn expected_max(runs: &[Vec<usize>], k: usize, draws: usize) -> (f64, String) {
    let n = runs.len();
    if binomial(n, k) <= draws as u128 {
        let (mut sum, mut count) = (0.0, 0usize);
        for_each_subset(n, k, &mut |pick| {
            sum += max_over(runs, pick);
            count += 1;
        });
        return (sum / count as f64, format!("all {count} choices"));
    }
    let mut state = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    };
    let mut order: Vec<usize> = (0..n).collect();
    let mut total = 0.0;
    for _ in 0..draws {
        // The first k of a partial Fisher–Yates shuffle.
        for i in 0..k {
            let j = i + (next() % (n - i) as u64) as usize;
            order.swap(i, j);
        }
        total += max_over(runs, &order[..k]);
    }
    (
        total / draws as f64,
        format!("{draws} pseudo-random choices"),
    )
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let mut boxes = vec![8.0_f64];
    let mut seeds = 6usize;
    let mut draws = 2000usize;
    let mut k = 0;
    while k < args.len() {
        let flag = args[k].as_str();
        let value = || {
            args.get(k + 1)
                .cloned()
                .unwrap_or_else(|| fail(&format!("{flag} needs a value")))
        };
        let count = || {
            value()
                .parse::<usize>()
                .ok()
                .filter(|c| *c >= 1)
                .unwrap_or_else(|| fail(&format!("{flag}: allowed a count >= 1")))
        };
        match flag {
            "--boxes" => {
                boxes = value()
                    .split(',')
                    .map(|v| {
                        v.parse::<f64>()
                            .ok()
                            .filter(|b| *b > SMALL && (b / SMALL).fract() == 0.0)
                            .unwrap_or_else(|| {
                                fail("--boxes: allowed multiples of 4 above 4 (units of L)")
                            })
                    })
                    .collect();
            }
            "--seeds" => seeds = count(),
            "--draws" => draws = count(),
            other => fail(&format!("unknown argument `{other}`")),
        }
        k += 2;
    }
    let mut small = Vec::new();
    for seed in 1..=seeds as u64 {
        let (its, secs) = run(SMALL, seed);
        println!(
            "{SMALL}L seed {seed}: {:.2} it./step, worst {}, {secs:.1} s",
            mean(&its),
            its.iter().max().unwrap_or(&0)
        );
        small.push(its);
    }
    println!();
    println!("| box | regions of 4L | measured it./step | max over that many 4L seeds, per step | from |");
    println!("|---|---|---|---|---|");
    let (one, _) = expected_max(&small, 1, draws);
    println!("| 4L | 1 | {one:.2} (mean of {seeds} seeds) | {one:.2} | the seeds themselves |");
    for &side in &boxes {
        let regions = ((side / SMALL) * (side / SMALL)).round() as usize;
        let (its, secs) = run(side, 1);
        let (m, from) = if regions <= seeds {
            expected_max(&small, regions, draws)
        } else {
            (f64::NAN, format!("needs >= {regions} seeds"))
        };
        println!(
            "| {side}L (seed 1, {secs:.0} s) | {regions} | {:.2} | {m:.2} | {from} |",
            mean(&its)
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_subset_once_in_order() {
        let mut seen = Vec::new();
        for_each_subset(5, 3, &mut |s| seen.push(s.to_vec()));
        assert_eq!(seen.len() as u128, binomial(5, 3));
        assert_eq!(seen.len(), 10);
        assert!(
            seen.windows(2).all(|w| w[0] < w[1]),
            "lexicographic, no repeats"
        );
        assert!(seen.iter().all(|s| s.windows(2).all(|p| p[0] < p[1])));
        let mut none = 0;
        for_each_subset(2, 3, &mut |_| none += 1);
        assert_eq!(none, 0, "no 3-subsets of 2 items");
    }

    #[test]
    fn the_maximum_is_taken_per_step() {
        // Two runs whose worst steps differ: the per-step maximum is 3 + 3 = 6 over 2 steps,
        // not the larger of the two means (2).
        let runs = vec![vec![3, 1], vec![1, 3]];
        assert_eq!(max_over(&runs, &[0, 1]), 3.0);
        assert_eq!(max_over(&runs, &[0]), 2.0);
        let (exact, how) = expected_max(&runs, 1, 10);
        assert_eq!(exact, 2.0);
        assert!(how.starts_with("all 2"));
    }

    #[test]
    fn sampled_choices_approach_the_exact_mean() {
        // 16 runs of 3 steps; C(16, 4) = 1820 choices, so 2000 draws take them all and 500 draw
        // at random. The tolerance is 4 standard errors of a mean of 500 draws, from the
        // spread of the quantity over all choices.
        let runs: Vec<Vec<usize>> = (1..=16)
            .map(|i| vec![i, 17 - i, (i * 5) % 16 + 1])
            .collect();
        let (exact, how) = expected_max(&runs, 4, 2000);
        assert!(how.starts_with("all 1820"));
        let mut sq = 0.0;
        for_each_subset(16, 4, &mut |pick| {
            sq += (max_over(&runs, pick) - exact).powi(2)
        });
        let sigma = (sq / 1820.0).sqrt();
        assert!(
            sigma > 0.1,
            "the choices must differ for the test to mean something"
        );
        let (sampled, how) = expected_max(&runs, 4, 500);
        assert!(how.contains("pseudo-random"));
        let tol = 4.0 * sigma / 500f64.sqrt();
        assert!(
            (exact - sampled).abs() < tol,
            "{exact} against {sampled} (tolerance {tol})"
        );
    }
}
