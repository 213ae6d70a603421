//! Scenes in other renderers' formats: Mitsuba 2/3 XML ([`mitsuba`]), and
//! [`load_any`], which picks the TOML or the XML loader by the file's extension.

pub mod mitsuba;

use crate::ndf::Method;
use crate::scene::animation::Animation;
use crate::scene::{file, SceneDesc};
use std::path::Path;

/// How a scene file is read by [`load_any`].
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

/// Loads a scene file: Mitsuba XML ([`mitsuba::load`]) for an `.xml` extension (any case),
/// else the TOML scene format ([`file::load_animated`]), which takes no `defines` and
/// no `strict`.
pub fn load_any(path: &Path, options: &LoadOptions) -> Result<Loaded, String> {
    let xml = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"));
    if xml {
        return mitsuba::load(path, options);
    }
    if !options.defines.is_empty() {
        return Err(format!(
            "{}: -D parameters apply to Mitsuba XML scenes (.xml) only",
            path.display()
        ));
    }
    if options.strict {
        return Err(format!(
            "{}: --strict applies to Mitsuba XML scenes (.xml) only",
            path.display()
        ));
    }
    let (scene, animation) = file::load_animated(path, options.method)?;
    Ok(Loaded {
        scene,
        animation,
        warnings: Vec::new(),
    })
}
