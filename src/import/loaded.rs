//! What loading a scene file takes ([`LoadOptions`]) and gives ([`Loaded`]).

use crate::ndf::Method;
use crate::scene::animation::Animation;
use crate::scene::SceneDesc;

/// How a scene file is read by [`super::load_any`].
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// Every glint material built with this method instead of its own.
    pub method: Option<Method>,
    /// `name=value` parameters for `$name` in Mitsuba XML (`-D`; override `<default>`s).
    pub defines: Vec<String>,
    /// Mitsuba XML: every warning (a parameter that changes how the image is computed or
    /// stored, not what it converges to) is an error instead.
    pub strict: bool,
}

/// A loaded scene and the warnings its import gave (Mitsuba imports only).
pub struct Loaded {
    pub scene: SceneDesc,
    /// A TOML scene's `[animation]` (Mitsuba scenes have none).
    pub animation: Option<Animation>,
    pub warnings: Vec<String>,
}
