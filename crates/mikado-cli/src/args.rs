//! Value parsers shared by the subcommands: box sizes, seed lists and shards.
//!
//! Every value flag of `mikado` accepts values that begin with a hyphen (`--gamma-max -0.5`,
//! `--box -1` is then rejected by the parser below, naming the value, rather than by clap as an
//! unknown flag): negative shear and compression are physical.

/// Parses a box `LX` or `LX,LY` (units of L; one value: a square) into two finite positive
/// sizes. Three or more values are an error, as in scene files.
pub(crate) fn parse_box(s: &str) -> Result<[f64; 2], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let num = |name: &str, t: &str| -> Result<f64, String> {
        let v: f64 = t
            .parse()
            .map_err(|_| format!("box {name} = `{t}` is not a number (expected LX or LX,LY)"))?;
        if v.is_finite() && v > 0.0 {
            Ok(v)
        } else {
            Err(format!(
                "box {name} = {v} is not allowed: it must be finite and > 0"
            ))
        }
    };
    match parts.as_slice() {
        [a] => {
            let v = num("LX", a)?;
            Ok([v, v])
        }
        [a, b] => Ok([num("LX", a)?, num("LY", b)?]),
        _ => Err(format!(
            "`{s}` has {} values: expected LX or LX,LY",
            parts.len()
        )),
    }
}

/// Parses one seed: an integer in `0..=`[`mikado::scene::MAX_SEED`], the scene's own limit,
/// checked here already so that an ensemble refuses a bad seed before it runs any.
pub(crate) fn parse_seed(t: &str) -> Result<u64, String> {
    let v = t
        .trim()
        .parse::<u64>()
        .map_err(|_| format!("seed `{t}` is not an integer >= 0"))?;
    if v > mikado::scene::MAX_SEED {
        return Err(format!(
            "seed {v} is above {}: a seed is written to scene.toml as a TOML integer (signed \
             64-bit)",
            mikado::scene::MAX_SEED
        ));
    }
    Ok(v)
}

/// The largest `--threads` accepted.
pub(crate) const MAX_THREADS: usize = 1024;

/// Parses `--threads`: an integer in `0..=MAX_THREADS`, 0 for the available cores.
pub(crate) fn parse_threads(t: &str) -> Result<usize, String> {
    match t.trim().parse::<usize>() {
        Ok(v) if v <= MAX_THREADS => Ok(v),
        _ => Err(format!(
            "`{t}` is not allowed: an integer in 0..={MAX_THREADS} (0: the available cores)"
        )),
    }
}

/// The largest number of seeds one `--seeds` list may hold.
const MAX_SEEDS: u64 = 1_000_000;

/// Parses a seed list: `A..B` (inclusive, `A ≤ B`), `S1,S2,…`, or a mix (`1..4,9`). Seeds are
/// returned sorted; a seed given twice is an error.
pub(crate) fn parse_seeds(s: &str) -> Result<Vec<u64>, String> {
    let mut seeds = Vec::new();
    for part in s.split(',').map(str::trim) {
        let num = |t: &str| -> Result<u64, String> {
            parse_seed(t).map_err(|e| format!("{e} (expected A..B or S1,S2,...)"))
        };
        match part.split_once("..") {
            Some((a, b)) => {
                let (a, b) = (num(a)?, num(b.trim_start_matches('='))?);
                if a > b {
                    return Err(format!(
                        "seed range {part} is empty: expected A..B with A <= B"
                    ));
                }
                if b - a >= MAX_SEEDS {
                    return Err(format!(
                        "seed range {part} holds more than {MAX_SEEDS} seeds"
                    ));
                }
                seeds.extend(a..=b);
            }
            None => seeds.push(num(part)?),
        }
        if seeds.len() as u64 > MAX_SEEDS {
            return Err(format!("more than {MAX_SEEDS} seeds"));
        }
    }
    seeds.sort_unstable();
    if let Some(w) = seeds.windows(2).find(|w| w[0] == w[1]) {
        return Err(format!("seed {} is given twice", w[0]));
    }
    Ok(seeds)
}

/// A shard `k/n` of an ensemble: the seeds at positions `k−1, k−1+n, k−1+2n, …` of the sorted
/// seed list (1 ≤ k ≤ n), so that `n` shards together run every seed once.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Shard {
    /// This shard, from 1.
    pub k: usize,
    /// The number of shards.
    pub n: usize,
}

impl Shard {
    /// The seeds of `seeds` that this shard runs.
    pub fn select(self, seeds: &[u64]) -> Vec<u64> {
        seeds
            .iter()
            .copied()
            .skip(self.k - 1)
            .step_by(self.n)
            .collect()
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.k, self.n)
    }
}

/// Parses `--shard k/n` (1 ≤ k ≤ n).
pub(crate) fn parse_shard(s: &str) -> Result<Shard, String> {
    let bad = || format!("shard `{s}` is not k/n with integers 1 <= k <= n");
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let k: usize = k.trim().parse().map_err(|_| bad())?;
    let n: usize = n.trim().parse().map_err(|_| bad())?;
    if k == 0 || k > n {
        return Err(bad());
    }
    Ok(Shard { k, n })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn box_accepts_one_or_two_positive_sizes_and_nothing_else() {
        assert_eq!(parse_box("4").unwrap(), [4.0, 4.0]);
        assert_eq!(parse_box("6, 4.5").unwrap(), [6.0, 4.5]);
        for bad in ["0", "-1", "nan", "inf", "4,", "a,b", ""] {
            assert!(!parse_box(bad).unwrap_err().is_empty(), "{bad}");
        }
        assert!(parse_box("4,-2").unwrap_err().contains("LY = -2"));
        assert!(parse_box("2.5,2.5,2.5").unwrap_err().contains("3 values"));
    }

    #[test]
    fn seeds_take_ranges_lists_and_mixes() {
        assert_eq!(parse_seeds("1..4").unwrap(), vec![1, 2, 3, 4]);
        assert_eq!(parse_seeds("9,1,4").unwrap(), vec![1, 4, 9]);
        assert_eq!(parse_seeds("1..3, 7").unwrap(), vec![1, 2, 3, 7]);
        assert_eq!(parse_seeds("5..=6").unwrap(), vec![5, 6]);
        assert!(parse_seeds("1,1").unwrap_err().contains("twice"));
        assert!(parse_seeds("1..3,2").unwrap_err().contains("twice"));
        assert!(parse_seeds("4..1").unwrap_err().contains("empty"));
        assert!(parse_seeds("-1").unwrap_err().contains("integer"));
        assert!(parse_seeds("0..99999999")
            .unwrap_err()
            .contains("more than"));
        // The largest seed a scene.toml can hold, and one above it (u64::MAX).
        assert_eq!(
            parse_seeds("9223372036854775807").unwrap(),
            vec![i64::MAX as u64]
        );
        for bad in ["18446744073709551615", "1,9223372036854775808"] {
            let e = parse_seeds(bad).unwrap_err();
            assert!(e.contains("TOML integer"), "{bad}: {e}");
        }
        assert!(parse_seed("9223372036854775808")
            .unwrap_err()
            .contains("9223372036854775807"));
        assert_eq!(parse_seed(" 7 ").unwrap(), 7);
        assert_eq!(parse_threads("0").unwrap(), 0);
        assert_eq!(parse_threads("1024").unwrap(), 1024);
        for bad in ["1025", "100000", "-1", "two"] {
            assert!(
                parse_threads(bad).unwrap_err().contains("0..=1024"),
                "{bad}"
            );
        }
    }

    #[test]
    fn shards_partition_the_seeds() {
        let seeds: Vec<u64> = (1..=7).collect();
        let shards: Vec<Vec<u64>> = (1..=3).map(|k| Shard { k, n: 3 }.select(&seeds)).collect();
        assert_eq!(shards, vec![vec![1, 4, 7], vec![2, 5], vec![3, 6]]);
        assert_eq!(parse_shard("2/3").unwrap(), Shard { k: 2, n: 3 });
        for bad in ["0/3", "4/3", "1", "a/b", "1/0"] {
            assert!(parse_shard(bad).is_err(), "{bad}");
        }
    }
}
