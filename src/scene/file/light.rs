//! `[[lights]]`: point, directional, sphere, environment (constant, map, sky) and
//! rectangle lights.

use super::source::Source;
use super::values::{default_one, Vec3OrScalar};
use crate::lights::{Environment, EnvironmentMap, Light, Rectangle, Sky};
use crate::limits::{
    radiance, within_coord_bound, MAX_ANGULAR_RADIUS_DEG, MAX_COORD, MAX_ENV_ROTATION_DEG,
    MAX_ENV_SCALE, MAX_RADIANCE, SUN_RADIUS_DEG,
};
use crate::scene::{SetupTimes, StageKind};
use crate::text::{num, nums};
use glam::{DMat3, DVec3};
use serde::Deserialize;
use std::path::Path;
use std::sync::Arc;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub(super) enum LightFile {
    Point {
        position: [f64; 3],
        intensity: Vec3OrScalar,
    },
    Directional {
        direction: [f64; 3],
        irradiance: Vec3OrScalar,
        #[serde(default)]
        angular_radius: f64,
    },
    Sphere {
        center: [f64; 3],
        radius: f64,
        intensity: Vec3OrScalar,
    },
    Constant {
        radiance: Vec3OrScalar,
    },
    Envmap {
        file: String,
        #[serde(default = "default_one")]
        scale: f64,
        #[serde(default = "default_rotation")]
        rotation: Vec3OrScalar,
    },
    Sky {
        #[serde(default = "default_zenith")]
        zenith: Vec3OrScalar,
        #[serde(default = "default_horizon")]
        horizon: Vec3OrScalar,
        #[serde(default = "default_ground")]
        ground: Vec3OrScalar,
        #[serde(default = "default_sun_direction")]
        sun_direction: [f64; 3],
        #[serde(default = "default_sun_radius")]
        sun_radius: f64,
        #[serde(default = "default_sun_radiance")]
        sun_radiance: Vec3OrScalar,
    },
    Rectangle {
        center: [f64; 3],
        edge_u: [f64; 3],
        edge_v: [f64; 3],
        radiance: Vec3OrScalar,
        #[serde(default)]
        two_sided: bool,
    },
}

fn default_rotation() -> Vec3OrScalar {
    Vec3OrScalar::Scalar(0.0)
}
fn default_zenith() -> Vec3OrScalar {
    Vec3OrScalar::Vec([0.15, 0.3, 0.8])
}
fn default_horizon() -> Vec3OrScalar {
    Vec3OrScalar::Vec([0.8, 0.85, 0.9])
}
fn default_ground() -> Vec3OrScalar {
    Vec3OrScalar::Vec([0.2, 0.18, 0.15])
}
fn default_sun_direction() -> [f64; 3] {
    [0.5, 0.6, 0.3]
}
fn default_sun_radius() -> f64 {
    1.0
}
fn default_sun_radiance() -> Vec3OrScalar {
    Vec3OrScalar::Scalar(0.0)
}

/// Builds every light of `specs`, then appends `emitters` (the emitting objects' mesh
/// lights); refuses a second environment light, an environment light beside a
/// `[film] background` (`film_background`), and a scene with no light at all. An
/// environment map's reading and its sampling structures are stages of `setup`.
pub(super) fn build_lights(
    specs: &[Spanned<LightFile>],
    film_background: bool,
    emitters: Vec<Light>,
    src: &Source,
    setup: &mut SetupTimes,
) -> Result<Vec<Light>, String> {
    let mut lights = Vec::new();
    let mut environment = None;
    for (i, l) in specs.iter().enumerate() {
        let light = build_light(l.get_ref(), src.base, setup)
            .map_err(|e| src.at(l.span(), format!("lights[{i}]: {e}")))?;
        if let Light::Environment(_) = light {
            if let Some(first) = environment.replace(i) {
                return Err(src.at(
                    l.span(),
                    format!(
                        "lights[{i}]: a scene has at most one environment light \
                         (lights[{first}] is one)"
                    ),
                ));
            }
            if film_background {
                return Err(src.at(
                    l.span(),
                    format!(
                        "lights[{i}]: [film] background and an environment light both say \
                         what rays that miss see; give one of them"
                    ),
                ));
            }
        }
        lights.push(light);
    }
    lights.extend(emitters);
    if lights.is_empty() {
        return Err(" the scene has no [[lights]] and no emitting object".into());
    }
    Ok(lights)
}

fn build_light(l: &LightFile, base: &Path, setup: &mut SetupTimes) -> Result<Light, String> {
    let pos = |v: [f64; 3], what: &str| {
        let v = DVec3::from_array(v);
        if within_coord_bound(v) {
            Ok(v)
        } else {
            Err(format!(
                "{what} must be finite and within ±{:e} scene units, got {}",
                MAX_COORD,
                nums(&v.to_array())
            ))
        }
    };
    Ok(match l {
        LightFile::Point {
            position,
            intensity,
        } => Light::Point {
            position: pos(*position, "position")?,
            intensity: radiance(intensity.vec().to_array(), "intensity")?,
        },
        LightFile::Directional {
            direction,
            irradiance,
            angular_radius,
        } => {
            let d = DVec3::from_array(*direction).normalize_or_zero();
            if d == DVec3::ZERO || !d.is_finite() {
                return Err("direction must be a non-zero vector".into());
            }
            if !(*angular_radius >= 0.0 && *angular_radius < MAX_ANGULAR_RADIUS_DEG) {
                return Err(format!(
                    "angular_radius must be in [0, 90) degrees, got {}",
                    num(*angular_radius)
                ));
            }
            Light::Directional {
                direction: d,
                irradiance: radiance(irradiance.vec().to_array(), "irradiance")?,
                angular_radius: angular_radius.to_radians(),
            }
        }
        LightFile::Sphere {
            center,
            radius,
            intensity,
        } => {
            if !(*radius > 0.0 && *radius <= MAX_COORD) {
                return Err(format!(
                    "radius must be in (0, {:e}], got {}",
                    MAX_COORD,
                    num(*radius)
                ));
            }
            Light::Sphere {
                center: pos(*center, "center")?,
                radius: *radius,
                intensity: radiance(intensity.vec().to_array(), "intensity")?,
            }
        }
        LightFile::Constant { radiance: l } => {
            Light::Environment(Arc::new(Environment::Constant {
                radiance: radiance(l.vec().to_array(), "radiance")?,
            }))
        }
        LightFile::Envmap {
            file,
            scale,
            rotation,
        } => {
            if !(*scale >= 0.0 && *scale <= MAX_ENV_SCALE) {
                return Err(format!(
                    "scale must be in [0, {MAX_ENV_SCALE:e}], got {}",
                    num(*scale)
                ));
            }
            let rotation = match *rotation {
                Vec3OrScalar::Scalar(y) => DVec3::new(0.0, y, 0.0),
                Vec3OrScalar::Vec(v) => DVec3::from_array(v),
            };
            if !(rotation.is_finite() && rotation.abs().max_element() <= MAX_ENV_ROTATION_DEG) {
                return Err(format!(
                    "rotation must be degrees in [-360, 360], got {}",
                    nums(&rotation.to_array())
                ));
            }
            let to_world = DMat3::from_rotation_z(rotation.z.to_radians())
                * DMat3::from_rotation_y(rotation.y.to_radians())
                * DMat3::from_rotation_x(rotation.x.to_radians());
            setup.wait_for_image_library(&base.join(file));
            let start = std::time::Instant::now();
            let (w, h, pixels) = crate::io::load_environment_map(&base.join(file))
                .map_err(|e| format!("file: {e}"))?;
            let what = format!("environment map {file} {w}×{h}");
            let seconds = start.elapsed().as_secs_f64();
            setup.push(StageKind::Environment, format!("{what} (read)"), seconds);
            let map = setup.time(
                StageKind::Environment,
                format!("{what}: sampling distribution and peaks"),
                || {
                    let pixels = pixels.into_iter().map(|p| p.as_dvec3()).collect();
                    EnvironmentMap::new(w, h, pixels, *scale, to_world)
                },
            );
            let map = map.map_err(|e| format!("file '{file}': {e}"))?;
            if map.max_radiance() > MAX_RADIANCE {
                return Err(format!(
                    "file '{file}': radiance times scale exceeds {MAX_RADIANCE:e}"
                ));
            }
            Light::Environment(Arc::new(Environment::Map(map)))
        }
        LightFile::Sky {
            zenith,
            horizon,
            ground,
            sun_direction,
            sun_radius,
            sun_radiance,
        } => {
            let d = DVec3::from_array(*sun_direction).normalize_or_zero();
            if d == DVec3::ZERO || !d.is_finite() {
                return Err("sun_direction must be a non-zero vector".into());
            }
            if !SUN_RADIUS_DEG.contains(sun_radius) {
                return Err(format!(
                    "sun_radius must be in [{}, {}] degrees, got {}",
                    num(*sun_radius),
                    SUN_RADIUS_DEG.start(),
                    SUN_RADIUS_DEG.end()
                ));
            }
            let sky = Sky {
                zenith: radiance(zenith.vec().to_array(), "zenith")?,
                horizon: radiance(horizon.vec().to_array(), "horizon")?,
                ground: radiance(ground.vec().to_array(), "ground")?,
                sun_direction: d,
                sun_radius: sun_radius.to_radians(),
                sun_radiance: radiance(sun_radiance.vec().to_array(), "sun_radiance")?,
            };
            let map = setup.time(
                StageKind::Environment,
                "sky: tabulated, sampling distribution and peaks",
                || EnvironmentMap::sky(&sky),
            )?;
            Light::Environment(Arc::new(Environment::Map(map)))
        }
        LightFile::Rectangle {
            center,
            edge_u,
            edge_v,
            radiance: l,
            two_sided,
        } => {
            let (eu, ev) = (pos(*edge_u, "edge_u")?, pos(*edge_v, "edge_v")?);
            let rect = Rectangle {
                center: pos(*center, "center")?,
                edge_u: eu,
                edge_v: ev,
                radiance: radiance(l.vec().to_array(), "radiance")?,
                two_sided: *two_sided,
            };
            // Degenerate: the edges parallel (or one of them zero) to f64 precision.
            if rect.area() <= 1e-12 * eu.length() * ev.length() {
                return Err(format!(
                    "edge_u {eu} and edge_v {ev} must span a non-degenerate rectangle"
                ));
            }
            for c in rect.corners() {
                pos(c.to_array(), "corner (center ± edges / 2)")?;
            }
            Light::Rectangle(rect)
        }
    })
}
