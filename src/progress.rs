//! A progress bar for loops that may run long: drawn on standard error when it is a
//! terminal, and only once the loop has run for a second, so that quick runs and pipes see
//! nothing.

use std::cell::Cell;
use std::io::IsTerminal;
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};

/// How long a loop runs before its bar appears.
const DELAY: Duration = Duration::from_secs(1);

pub struct Bar {
    bar: Option<ProgressBar>,
    started: Instant,
    shown: Cell<bool>,
}

impl Bar {
    /// A bar of `total` steps.
    pub fn new(total: u64) -> Bar {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::hidden());
            if let Ok(style) =
                ProgressStyle::with_template("{bar:30} {pos}/{len} {elapsed} (ETA {eta}) {msg}")
            {
                bar.set_style(style);
            }
            bar
        });
        Bar {
            bar,
            started: Instant::now(),
            shown: Cell::new(false),
        }
    }

    /// One step done; `message` says what is being done now.
    pub fn advance(&self, message: &str) {
        let Some(bar) = &self.bar else {
            return;
        };
        bar.inc(1);
        bar.set_message(message.to_string());
        if !self.shown.get() && self.started.elapsed() >= DELAY {
            self.shown.set(true);
            bar.set_draw_target(ProgressDrawTarget::stderr());
        }
    }

    /// Removes the bar before the results are printed.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}
