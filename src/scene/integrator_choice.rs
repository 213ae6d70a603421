//! Which integrator a scene asks for (implemented in [`crate::integrators`]).

use crate::limits::MAX_DEPTH;
use std::fmt;
use std::str::FromStr;

/// The path integrator's default `max_depth`.
pub const DEFAULT_MAX_DEPTH: u32 = 8;

/// How light is gathered along camera rays.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// Direct lighting: paths of two segments (camera → surface → light).
    Direct,
    /// Path tracing with paths of at most `max_depth` segments (1 = emitters only,
    /// 2 = direct lighting), `1 ≤ max_depth ≤` [`MAX_DEPTH`].
    Path { max_depth: u32 },
}

impl Integrator {
    /// The name used on the command line and in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Integrator::Direct => "direct",
            Integrator::Path { .. } => "path",
        }
    }

    /// Paths' longest length, in segments.
    pub fn max_depth(self) -> u32 {
        match self {
            Integrator::Direct => 2,
            Integrator::Path { max_depth } => max_depth,
        }
    }

    /// The integrator named `name` (`direct` or `path`), with `max_depth` for `path`
    /// (default [`DEFAULT_MAX_DEPTH`]); errors name what was wrong.
    pub fn from_name(name: &str, max_depth: Option<u32>) -> Result<Integrator, String> {
        let integrator = match name {
            "direct" => Integrator::Direct,
            "path" => Integrator::Path {
                max_depth: max_depth.unwrap_or(DEFAULT_MAX_DEPTH),
            },
            other => {
                return Err(format!(
                    "unknown integrator \"{other}\" (expected \"direct\" or \"path\")"
                ))
            }
        };
        if let Some(d) = max_depth {
            if integrator == Integrator::Direct {
                return Err("max_depth applies to the path integrator only".into());
            }
            if !(1..=MAX_DEPTH).contains(&d) {
                return Err(format!(
                    "max_depth must be in [1, {MAX_DEPTH}] segments, got {d}"
                ));
            }
        }
        Ok(integrator)
    }
}

impl fmt::Display for Integrator {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Integrator {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Integrator::from_name(s, None)
    }
}
