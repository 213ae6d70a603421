//! Frame sequences: the `[animation]` table of a scene file, linear keyframes for the camera
//! position and look-at point and for the positions of point and sphere lights.
//!
//! Each animated quantity (a *channel*: the camera position, the look-at point, one light's
//! position) is interpolated linearly, in frame number, between the keys that set it; before
//! its first key and after its last it holds that key's value; a channel no key sets keeps
//! the scene's value. A frame depends only on its number, never on the frames before it.

use super::SceneDesc;
use crate::lights::Light;
use crate::limits::{within_coord_bound, MAX_COORD, MAX_FRAMES, MAX_KEYS};
use glam::DVec3;

/// One keyframe: what it sets at `frame`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Key {
    pub frame: u32,
    pub camera_position: Option<DVec3>,
    pub camera_look_at: Option<DVec3>,
    /// A light (index into the scene's `[[lights]]`) and its position (a sphere's centre).
    pub light: Option<(usize, DVec3)>,
}

/// A checked animation: `frames` frames (numbered `0..frames`) and their keys.
#[derive(Clone, Debug, PartialEq)]
pub struct Animation {
    pub frames: u32,
    keys: Vec<Key>,
}

impl Animation {
    /// Checks `frames` and the keys against the scene's `lights` (every key frame below
    /// `frames`, coordinates within ±[`MAX_COORD`], animated lights point or sphere lights,
    /// no channel keyed twice at one frame). Errors name the key (`keys[i]`).
    pub fn new(frames: u32, keys: Vec<Key>, lights: &[Light]) -> Result<Animation, String> {
        if frames == 0 || frames > MAX_FRAMES {
            return Err(format!("frames must be in 1..={MAX_FRAMES}, got {frames}"));
        }
        if keys.len() > MAX_KEYS {
            return Err(format!("at most {MAX_KEYS} keys, got {}", keys.len()));
        }
        for (i, k) in keys.iter().enumerate() {
            let err = |m: String| Err(format!("keys[{i}]: {m}"));
            if k.frame >= frames {
                return err(format!("frame {} is not below frames = {frames}", k.frame));
            }
            let points = [k.camera_position, k.camera_look_at, k.light.map(|l| l.1)];
            if points.iter().flatten().any(|&p| !within_coord_bound(p)) {
                return err(format!("positions must be finite and within ±{MAX_COORD}"));
            }
            if let Some((light, _)) = k.light {
                match lights.get(light) {
                    Some(Light::Point { .. } | Light::Sphere { .. }) => {}
                    Some(_) => {
                        return err(format!(
                            "lights[{light}] is not a point or sphere light; only those move"
                        ))
                    }
                    None => return err(format!("light = {light}: there is no lights[{light}]")),
                }
            }
            let same_channel = |o: &Key| {
                (k.camera_position.is_some() && o.camera_position.is_some())
                    || (k.camera_look_at.is_some() && o.camera_look_at.is_some())
                    || matches!((k.light, o.light), (Some(a), Some(b)) if a.0 == b.0)
            };
            if let Some(j) = keys[..i]
                .iter()
                .position(|o| o.frame == k.frame && same_channel(o))
            {
                return err(format!(
                    "keys[{j}] already sets the same value at frame {}",
                    k.frame
                ));
            }
        }
        let mut keys = keys;
        keys.sort_by_key(|k| k.frame);
        Ok(Animation { frames, keys })
    }

    /// `desc` at frame `frame` (below [`Self::frames`]): the camera and light positions set.
    pub fn apply(&self, frame: u32, desc: &mut SceneDesc) -> Result<(), String> {
        if frame >= self.frames {
            return Err(format!(
                "frame {frame} is not in the animation's 0..{}",
                self.frames
            ));
        }
        if let Some(p) = channel(
            self.keys
                .iter()
                .filter_map(|k| Some((k.frame, k.camera_position?))),
            frame,
        ) {
            desc.camera.position = p;
        }
        if let Some(p) = channel(
            self.keys
                .iter()
                .filter_map(|k| Some((k.frame, k.camera_look_at?))),
            frame,
        ) {
            desc.camera.look_at = p;
        }
        for (i, light) in desc.lights.iter_mut().enumerate() {
            let keys = self
                .keys
                .iter()
                .filter_map(|k| k.light.filter(|l| l.0 == i).map(|l| (k.frame, l.1)));
            if let Some(p) = channel(keys, frame) {
                match light {
                    Light::Point { position, .. } => *position = p,
                    Light::Sphere { center, .. } => *center = p,
                    _ => unreachable!("checked by Animation::new"),
                }
            }
        }
        Ok(())
    }
}

/// The value at `frame` of a channel keyed at increasing frames: linear between the keys
/// around it, held before the first and after the last; `None` without keys.
fn channel(keys: impl Iterator<Item = (u32, DVec3)>, frame: u32) -> Option<DVec3> {
    let mut before: Option<(u32, DVec3)> = None;
    for (f, v) in keys {
        if f >= frame {
            return Some(match before {
                Some((f0, v0)) if f > frame => {
                    let t = f64::from(frame - f0) / f64::from(f - f0);
                    v0 + (v - v0) * t
                }
                _ => v,
            });
        }
        before = Some((f, v));
    }
    before.map(|(_, v)| v)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn channels_interpolate_linearly_and_hold_outside() {
        let keys = [(2, DVec3::ZERO), (6, DVec3::new(4.0, 8.0, -4.0))];
        let at = |f| channel(keys.iter().copied(), f).unwrap();
        assert_eq!(at(0), DVec3::ZERO);
        assert_eq!(at(2), DVec3::ZERO);
        assert_eq!(at(3), DVec3::new(1.0, 2.0, -1.0));
        assert_eq!(at(6), DVec3::new(4.0, 8.0, -4.0));
        assert_eq!(at(9), DVec3::new(4.0, 8.0, -4.0));
        assert_eq!(channel(std::iter::empty(), 3), None);
    }
}
