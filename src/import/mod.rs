//! Scenes in other renderers' formats: Mitsuba 2/3 XML ([`mitsuba`]), and
//! [`load_any`], which picks the TOML or the XML loader by the file's extension.

mod loaded;
pub mod mitsuba;

pub use loaded::{LoadOptions, Loaded};

use crate::scene::file;
use std::path::Path;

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
