//! The ceiling examples' command line: an image, then numbers (or words) with defaults.

/// `[IMAGE] [NUMBER...]`, read in order.
pub struct Args(std::iter::Skip<std::env::Args>);

impl Args {
    /// The process's arguments.
    pub fn new() -> Self {
        Self(std::env::args().skip(1))
    }

    /// The phantom image (default: the shipped serpentine).
    pub fn image(&mut self) -> String {
        self.0
            .next()
            .unwrap_or_else(|| "phantoms/serpentine.png".into())
    }

    /// The next word, or `default` when there are no more arguments.
    #[allow(dead_code)] // only some of the examples that share this file take a word
    pub fn word(&mut self, default: &str) -> String {
        self.0.next().unwrap_or_else(|| default.into())
    }

    /// The next number, or `default` when there are no more arguments.
    #[allow(dead_code)] // only some of the examples that share this file take one
    pub fn number(&mut self, default: f64) -> f64 {
        self.0
            .next()
            .map_or(default, |s| s.parse().expect("a number"))
    }

    /// The remaining arguments as numbers, or `default` when there are none.
    #[allow(dead_code)] // only some of the examples that share this file take a list
    pub fn numbers(&mut self, default: &[f64]) -> Vec<f64> {
        let given: Vec<f64> = self
            .0
            .by_ref()
            .map(|s| s.parse().expect("a number"))
            .collect();
        if given.is_empty() {
            default.to_vec()
        } else {
            given
        }
    }
}
