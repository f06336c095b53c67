//! Which of the rig's sources a plan or a database sweep may use (`--strategy`).

use serde::{Deserialize, Serialize};

/// The sources a plan may place, or a sweep may vary: `em`, `pm1`, `pm2`, `hybrid`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Strategy {
    /// The electromagnet alone.
    Em,
    /// One permanent magnet (whichever arm serves best).
    Pm1,
    /// Two permanent magnets.
    Pm2,
    /// Two permanent magnets and the electromagnet (everything).
    Hybrid,
}

impl Strategy {
    /// All four, in the order of `--strategy`'s help.
    pub const ALL: [Strategy; 4] = [Strategy::Hybrid, Strategy::Pm2, Strategy::Pm1, Strategy::Em];

    /// How many permanent magnets it places at most.
    pub fn magnets(self) -> usize {
        match self {
            Strategy::Em => 0,
            Strategy::Pm1 => 1,
            Strategy::Pm2 | Strategy::Hybrid => 2,
        }
    }

    /// Whether it may use the electromagnet.
    pub fn uses_em(self) -> bool {
        matches!(self, Strategy::Em | Strategy::Hybrid)
    }

    /// The name used in files and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            Strategy::Em => "em",
            Strategy::Pm1 => "pm1",
            Strategy::Pm2 => "pm2",
            Strategy::Hybrid => "hybrid",
        }
    }
}

/// Parses a strategy name; `all` is accepted for `hybrid`.
///
/// ```
/// use magplan::rig::Strategy;
/// assert_eq!(" pm2".parse::<Strategy>(), Ok(Strategy::Pm2));
/// assert_eq!("all".parse::<Strategy>(), Ok(Strategy::Hybrid));
/// assert!("pm3".parse::<Strategy>().is_err());
/// ```
impl std::str::FromStr for Strategy {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s.trim() {
            "all" => Ok(Strategy::Hybrid),
            name => Strategy::ALL
                .into_iter()
                .find(|x| x.name() == name)
                .ok_or_else(|| format!("unknown strategy `{name}`; use hybrid, pm2, pm1 or em")),
        }
    }
}

impl std::fmt::Display for Strategy {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}
