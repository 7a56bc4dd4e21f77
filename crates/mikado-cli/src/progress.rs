//! Where `mikado run` reports its progress: a progress bar when stderr is a terminal, else one
//! line per step, or nothing with `--quiet`.
//!
//! The bar (indicatif) shows the steps done of the total, Γ, the iterations of the last step and
//! an estimate of the time left; in an ensemble it counts the steps of every seed together.
//! Notes (the set-up line, snapshots) go above the bar, or as lines; warnings and errors are
//! printed whatever the mode, `--quiet` included.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::{IsTerminal, Write};

/// How progress is shown. Cheap to clone (the bar is shared).
#[derive(Clone, Debug)]
pub(crate) enum Log {
    /// `--quiet`: no progress lines, no notes.
    Quiet,
    /// One line per step on stderr, each prefixed (`seed 3: ` in an ensemble).
    Lines {
        /// Put before every line.
        prefix: String,
    },
    /// A bar on stderr (a terminal), with the prefix in its message.
    Bar {
        /// The shared bar.
        bar: ProgressBar,
        /// Put before the message (`seed 3: `).
        prefix: String,
    },
}

impl Log {
    /// The mode of a run: quiet, else a bar when stderr is a terminal, else lines. The bar's
    /// total grows with [`Log::add_steps`] as each simulation is set up.
    pub fn new(quiet: bool) -> Log {
        if quiet {
            Log::Quiet
        } else if std::io::stderr().is_terminal() {
            let bar = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
            bar.set_style(
                ProgressStyle::with_template("{bar:20} {pos}/{len} steps, ETA {eta}  {wide_msg}")
                    .expect("a valid template"),
            );
            Log::Bar {
                bar,
                prefix: String::new(),
            }
        } else {
            Log::Lines {
                prefix: String::new(),
            }
        }
    }

    /// The same sink, with `prefix` before each of its lines.
    pub fn with_prefix(&self, prefix: String) -> Log {
        match self {
            Log::Quiet => Log::Quiet,
            Log::Lines { .. } => Log::Lines { prefix },
            Log::Bar { bar, .. } => Log::Bar {
                bar: bar.clone(),
                prefix,
            },
        }
    }

    /// An informational line (shown above the bar, or as a line; nothing when quiet).
    pub fn note(&self, text: &str) {
        match self {
            Log::Quiet => {}
            Log::Lines { prefix } => line(prefix, text),
            Log::Bar { bar, prefix } => bar.suspend(|| line(prefix, text)),
        }
    }

    /// A warning: printed in every mode.
    pub fn warn(&self, text: &str) {
        match self {
            Log::Bar { bar, prefix } => bar.suspend(|| line(prefix, text)),
            Log::Lines { prefix } => line(prefix, text),
            Log::Quiet => line("", text),
        }
    }

    /// A completed step: `text` is today's per-step line, `short` the bar's message.
    pub fn step(&self, text: &str, short: &str) {
        match self {
            Log::Quiet => {}
            Log::Lines { prefix } => line(prefix, text),
            Log::Bar { bar, prefix } => {
                bar.inc(1);
                bar.set_message(format!("{prefix}{short}"));
            }
        }
    }

    /// A heartbeat during a long step: a line, or the bar's message.
    pub fn heartbeat(&self, text: &str) {
        match self {
            Log::Quiet => {}
            Log::Lines { prefix } => line(prefix, text.trim_start()),
            Log::Bar { bar, prefix } => bar.set_message(format!("{prefix}{}", text.trim_start())),
        }
    }

    /// `n` more steps to come (a simulation set up).
    pub fn add_steps(&self, n: u64) {
        if let Log::Bar { bar, .. } = self {
            bar.inc_length(n);
        }
    }

    /// Steps that will not be taken (a failed seed): the bar's total shrinks by `n`.
    pub fn skip(&self, n: u64) {
        if let Log::Bar { bar, .. } = self {
            bar.set_length(bar.length().unwrap_or(0).saturating_sub(n));
        }
    }

    /// Removes the bar at the end.
    pub fn finish(&self) {
        if let Log::Bar { bar, .. } = self {
            bar.finish_and_clear();
        }
    }
}

fn line(prefix: &str, text: &str) {
    let _ = writeln!(std::io::stderr().lock(), "{prefix}{text}");
}
