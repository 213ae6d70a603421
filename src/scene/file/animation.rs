//! `[animation]`: frames and keys, checked against the scene's lights.

use super::source::Source;
use crate::lights::Light;
use crate::limits::MAX_KEYS;
use crate::scene::animation::{Animation, Key};
use glam::DVec3;
use serde::Deserialize;
use toml::Spanned;

/// `[animation]`: see [`crate::scene::animation`].
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct AnimationFile {
    frames: u32,
    #[serde(default)]
    keys: Vec<Spanned<KeyFile>>,
}

/// `[[animation.keys]]`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct KeyFile {
    frame: u32,
    camera_position: Option<[f64; 3]>,
    camera_look_at: Option<[f64; 3]>,
    light: Option<usize>,
    light_position: Option<[f64; 3]>,
}

/// `[animation]` checked against the scene's `[[lights]]`; errors carry the key's line.
pub(super) fn parse_animation(
    a: &Spanned<AnimationFile>,
    lights: &[Light],
    src: &Source,
) -> Result<Animation, String> {
    let mut keys = Vec::with_capacity(a.get_ref().keys.len().min(MAX_KEYS));
    for (i, k) in a.get_ref().keys.iter().enumerate() {
        let key = k.get_ref();
        let light = match (key.light, key.light_position) {
            (Some(l), Some(p)) => Some((l, DVec3::from_array(p))),
            (None, None) => None,
            _ => {
                return Err(src.at(
                    k.span(),
                    format!("animation.keys[{i}]: light and light_position go together"),
                ))
            }
        };
        keys.push(Key {
            frame: key.frame,
            camera_position: key.camera_position.map(DVec3::from_array),
            camera_look_at: key.camera_look_at.map(DVec3::from_array),
            light,
        });
        if keys.len() > MAX_KEYS {
            break;
        }
    }
    Animation::new(a.get_ref().frames, keys, lights).map_err(|e| {
        // Point at the key the message names, else at the table.
        let span = e
            .strip_prefix("keys[")
            .and_then(|r| r.split(']').next()?.parse::<usize>().ok())
            .and_then(|i| a.get_ref().keys.get(i))
            .map_or(a.span(), |k| k.span());
        src.at(span, format!("animation: {e}"))
    })
}
