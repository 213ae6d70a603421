//! `<emitter>`: point, directional, constant and envmap emitters, and area emitters inside
//! shapes.

use super::{Importer, Props};
use crate::lights::{Environment, EnvironmentMap, Light};
use crate::limits::{radiance, within_coord_bound, MAX_COORD, MAX_ENV_SCALE, MAX_RADIANCE};
use crate::scene::StageKind;
use glam::{DMat3, DMat4, DVec3};
use roxmltree::Node;
use std::sync::Arc;
use std::time::Instant;

impl<'a, 'i> Importer<'a, 'i, '_> {
    pub(super) fn area_emitter(&mut self, node: Node<'a, 'i>) -> Result<DVec3, String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        if kind != "area" {
            return Err(self.error(node, "an emitter inside a shape must be type=\"area\""));
        }
        let le = props
            .emission(self, "radiance")?
            .ok_or_else(|| self.error(node, "needs radiance"))?;
        // The shape places an area emitter; its own to_world has no effect, in Mitsuba too.
        props.transform("to_world");
        self.warn_sampling_weight(&props)?;
        self.finish(&props)?;
        radiance(le.to_array(), "radiance").map_err(|e| self.error(node, &e))
    }

    pub(super) fn emitter(&mut self, node: Node<'a, 'i>) -> Result<Light, String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        let rgb = |s: &mut Self, name: &str| -> Result<DVec3, String> {
            let v = props
                .emission(s, name)?
                .ok_or_else(|| s.error(node, &format!("needs {name}")))?;
            radiance(v.to_array(), name).map_err(|e| s.error(node, &e))
        };
        let light = match kind.as_str() {
            "point" => {
                let to_world = props.transform("to_world").unwrap_or(DMat4::IDENTITY);
                let position = props.vector("position").unwrap_or(DVec3::ZERO);
                let position = to_world.transform_point3(position);
                if !within_coord_bound(position) {
                    return Err(self.error(
                        node,
                        &format!("position {position} is outside ±{MAX_COORD:e}"),
                    ));
                }
                Light::Point {
                    position,
                    intensity: rgb(self, "intensity")?,
                }
            }
            "directional" => {
                let to_world = props.transform("to_world").unwrap_or(DMat4::IDENTITY);
                let d = props.vector("direction").unwrap_or(DVec3::Z);
                let d = to_world.transform_vector3(d).normalize_or_zero();
                if d == DVec3::ZERO {
                    return Err(self.error(node, "direction must be non-zero"));
                }
                Light::Directional {
                    direction: -d,
                    irradiance: rgb(self, "irradiance")?,
                    angular_radius: 0.0,
                }
            }
            "constant" => {
                // Rotating a constant environment changes nothing, in Mitsuba too.
                props.transform("to_world");
                Light::Environment(Arc::new(Environment::Constant {
                    radiance: rgb(self, "radiance")?,
                }))
            }
            "envmap" => {
                let file = props
                    .string(self, "filename")?
                    .ok_or_else(|| self.error(node, "needs <string name=\"filename\">"))?;
                let scale = props.float(self, "scale")?.unwrap_or(1.0);
                if !(0.0..=MAX_ENV_SCALE).contains(&scale) {
                    return Err(
                        self.error(node, &format!("scale must be in [0, {MAX_ENV_SCALE:e}]"))
                    );
                }
                self.warn_ignored(
                    &props,
                    &["mis_compensation"],
                    "it changes how the map is sampled, not what it converges to",
                )?;
                let m = props.transform("to_world").unwrap_or(DMat4::IDENTITY);
                let r = DMat3::from_mat4(m);
                if (r.transpose() * r - DMat3::IDENTITY)
                    .to_cols_array()
                    .iter()
                    .any(|v| v.abs() > 1e-6)
                    || r.determinant() < 0.0
                {
                    return Err(self.error(node, "to_world must be a rotation"));
                }
                self.setup.wait_for_image_library(&self.base.join(&file));
                let start = Instant::now();
                let (w, h, pixels) = crate::io::load_environment_map(&self.base.join(&file))
                    .map_err(|e| self.error(node, &e.to_string()))?;
                let what = format!("environment map {file} {w}×{h}");
                self.setup.push(
                    StageKind::Environment,
                    format!("{what} (read)"),
                    start.elapsed().as_secs_f64(),
                );
                let start = Instant::now();
                let pixels = pixels.into_iter().map(|p| p.as_dvec3()).collect();
                let map = EnvironmentMap::new(w, h, pixels, scale, r)
                    .map_err(|e| self.error(node, &e))?;
                self.setup.push(
                    StageKind::Environment,
                    format!("{what}: sampling distribution and peaks"),
                    start.elapsed().as_secs_f64(),
                );
                if map.max_radiance() > MAX_RADIANCE {
                    return Err(self.error(
                        node,
                        &format!("radiance times scale exceeds {MAX_RADIANCE:e}"),
                    ));
                }
                Light::Environment(Arc::new(Environment::Map(map)))
            }
            other => {
                return Err(self.error(
                    node,
                    &format!(
                        "emitter '{other}' is not supported (point, directional, constant, \
                         envmap; area inside a shape)"
                    ),
                ))
            }
        };
        self.warn_sampling_weight(&props)?;
        self.finish(&props)?;
        Ok(light)
    }

    /// An emitter's `sampling_weight`: a warning (it steers which light is sampled).
    fn warn_sampling_weight(&mut self, props: &Props) -> Result<(), String> {
        self.warn_ignored(
            props,
            &["sampling_weight"],
            "glints samples every light at each shading point; the converged image is the same",
        )
    }
}
