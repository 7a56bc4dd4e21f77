//! What every measurement report of the workspace's examples records about its run: the commit
//! measured, the date, the machine and its load. Included by `#[path]` (the examples are
//! single-file binaries of the root package), so each example uses only part of it.

/// `git` run in the workspace root, or `None` when git is missing or fails.
pub fn git(args: &[&str]) -> Option<String> {
    let out = std::process::Command::new("git")
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .ok()?;
    out.status
        .success()
        .then(|| String::from_utf8_lossy(&out.stdout).trim().to_string())
}

/// The short hash of HEAD, with " with uncommitted changes" when a tracked file differs;
/// `excluded` are git pathspecs that do not count (the report's own outputs, e.g.
/// `":!docs/hardcases.md"`: a report does not change the code it measured).
pub fn commit(excluded: &[&str]) -> String {
    let Some(hash) = git(&["rev-parse", "--short=12", "HEAD"]) else {
        return "unknown (git not available)".into();
    };
    let mut args = vec!["status", "--porcelain", "--untracked-files=no", "--", "."];
    args.extend_from_slice(excluded);
    let dirty = git(&args).is_some_and(|s| !s.is_empty());
    if dirty {
        format!("{hash} with uncommitted changes")
    } else {
        hash
    }
}

/// UTC date and time `YYYY-MM-DD HH:MM UTC` from the system clock (days to civil date after
/// H. Hinnant's algorithm).
pub fn utc_now() -> String {
    let secs = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_secs()) as i64;
    let (days, rem) = (secs.div_euclid(86_400), secs.rem_euclid(86_400));
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z - era * 146_097;
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let d = doy - (153 * mp + 2) / 5 + 1;
    let m = if mp < 10 { mp + 3 } else { mp - 9 };
    let y = yoe + era * 400 + i64::from(m <= 2);
    format!(
        "{y:04}-{m:02}-{d:02} {:02}:{:02} UTC",
        rem / 3600,
        (rem % 3600) / 60
    )
}

/// The 1, 5 and 15 minute load averages from `/proc/loadavg`, or `?`.
pub fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .map(|s| s.split_whitespace().take(3).collect::<Vec<_>>().join(" "))
        .unwrap_or_else(|_| "?".into())
}

/// The CPU model from `/proc/cpuinfo`, or "unknown CPU".
pub fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|m| m.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into())
}

/// Process CPU time (user + system) in seconds from `/proc/self/stat` (100 ticks/s assumed), or
/// NaN when `/proc` is unavailable.
pub fn cpu_seconds() -> f64 {
    let Ok(s) = std::fs::read_to_string("/proc/self/stat") else {
        return f64::NAN;
    };
    // Fields after the `(comm)`: state is field 3; utime and stime are fields 14 and 15.
    let Some(rest) = s.rfind(')').map(|i| &s[i + 2..]) else {
        return f64::NAN;
    };
    let f: Vec<&str> = rest.split_whitespace().collect();
    let tick = |i: usize| {
        f.get(i)
            .and_then(|v| v.parse::<f64>().ok())
            .unwrap_or(f64::NAN)
    };
    (tick(11) + tick(12)) / 100.0
}

/// Creates the folder of the report file `out` and returns a writer of the whole report, which
/// the example calls after every case so that an interrupted run leaves what it measured. Either
/// failure is printed as `PROGRAM: cannot create/write PATH: reason` and exits with status 1.
pub fn report_writer<'a>(program: &'static str, out: &'a std::path::Path) -> impl Fn(&str) + 'a {
    if let Some(dir) = out.parent().filter(|d| !d.as_os_str().is_empty()) {
        if let Err(e) = std::fs::create_dir_all(dir) {
            eprintln!("{program}: cannot create {}: {e}", dir.display());
            std::process::exit(1);
        }
    }
    move |text: &str| {
        if let Err(e) = std::fs::write(out, text) {
            eprintln!("{program}: cannot write {}: {e}", out.display());
            std::process::exit(1);
        }
    }
}
