//! Progress bars on the terminal (indicatif) for the sources that know their length: the
//! command line's implementation of the engine's [`Progress`].

use sonarflow_runtime::{Progress, ProgressItem};

/// One bar per source, stacked, drawn on stderr.
pub struct Bars {
    multi: indicatif::MultiProgress,
}

impl Bars {
    pub fn new() -> Self {
        Bars {
            multi: indicatif::MultiProgress::new(),
        }
    }
}

impl Progress for Bars {
    fn start(&self, node: &str, len: u64) -> Box<dyn ProgressItem> {
        let bar = self.multi.add(indicatif::ProgressBar::new(len));
        if let Ok(style) = indicatif::ProgressStyle::with_template(
            "{prefix:>12} [{bar:30}] {pos}/{len} {per_sec} eta {eta}",
        ) {
            bar.set_style(style.progress_chars("=> "));
        }
        bar.set_prefix(node.to_string());
        Box::new(Bar(bar))
    }
}

struct Bar(indicatif::ProgressBar);

impl ProgressItem for Bar {
    fn set_length(&self, len: u64) {
        self.0.set_length(len);
    }
    fn advance(&self, n: u64) {
        self.0.inc(n);
    }
    fn finish(&self) {
        self.0.finish_and_clear();
    }
}
