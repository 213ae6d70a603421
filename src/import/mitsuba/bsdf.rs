//! `<bsdf>`: diffuse, (rough) conductor, (rough) plastic, and the twosided and normalmap
//! wrappers (a normal-mapped conductor is a glint material).

use super::{Importer, Props, Value, MIRROR_ALPHA};
use crate::bsdf::{
    Bitangent, CoatingTables, ComplexIor, Distribution, GlintConductor, Material, Metal,
    Microfacet, Plastic, SmoothConductor, UvTransform,
};
use crate::io::{image_size, load_normal_map, Encoding, NormalMapOptions};
use crate::limits::{
    check_uv_transform, reflectance, rgb_in, MAX_IOR, MAX_PLUGIN_DEPTH, MAX_ROUGHNESS,
    MAX_SCENE_TEXELS, MIN_ROUGHNESS,
};
use crate::ndf::{Addressing, Method, MethodOptions};
use crate::scene::StageKind;
use glam::{DMat2, DVec2, DVec3};
use roxmltree::Node;
use std::sync::Arc;

impl<'a, 'i> Importer<'a, 'i, '_> {
    /// The material index of BSDF `node` (built once per element).
    pub(super) fn material(&mut self, node: Node<'a, 'i>, depth: usize) -> Result<usize, String> {
        if let Some(&k) = self.material_of.get(&node.id()) {
            return Ok(k);
        }
        let m = self.bsdf(node, depth)?;
        self.materials.push(m);
        let k = self.materials.len() - 1;
        self.material_of.insert(node.id(), k);
        Ok(k)
    }

    /// The single nested BSDF of a wrapper (`twosided`, `normalmap`).
    fn inner_bsdf(&self, props: &Props<'a, 'i>) -> Result<Node<'a, 'i>, String> {
        let mut found = None;
        for (c, used) in &props.children {
            let c2 = self.resolve(*c)?;
            if c2.has_tag_name("bsdf") {
                if found.is_some() {
                    return Err(self.error(*c, "one nested BSDF is supported"));
                }
                used.set(true);
                found = Some(c2);
            }
        }
        found.ok_or_else(|| self.error(props.node, "needs a nested <bsdf>"))
    }

    fn bsdf(&mut self, node: Node<'a, 'i>, depth: usize) -> Result<Material, String> {
        if depth > MAX_PLUGIN_DEPTH {
            return Err(self.error(node, &format!("BSDFs nest deeper than {MAX_PLUGIN_DEPTH}")));
        }
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        let material = match kind.as_str() {
            "twosided" => {
                // Only transmissive BSDFs (not in the subset) see allow_transmission.
                props.bool(self, "allow_transmission")?;
                let inner = self.inner_bsdf(&props)?;
                self.bsdf(inner, depth + 1)?
            }
            "diffuse" => {
                let rho = props
                    .color(self, "reflectance")?
                    .unwrap_or(DVec3::splat(0.5));
                Material::Diffuse(
                    reflectance(rho.to_array(), "reflectance").map_err(|e| self.error(node, &e))?,
                )
            }
            "conductor" | "roughconductor" => {
                let (ior, microfacet) = self.conductor(node, &props, &kind)?;
                Material::Smooth(SmoothConductor {
                    ior,
                    microfacet,
                    base: DVec3::ZERO,
                })
            }
            "plastic" | "roughplastic" => self.plastic(node, &props, &kind)?,
            "normalmap" => self.normal_mapped(node, &props, depth)?,
            "glints" => self.glints_plugin(node, &props)?,
            other => {
                return Err(self.error(
                    node,
                    &format!(
                        "BSDF '{other}' is not supported (diffuse, conductor, roughconductor, \
                         plastic, roughplastic, twosided, normalmap, glints)"
                    ),
                ))
            }
        };
        self.finish(&props)?;
        Ok(material)
    }

    /// `conductor`/`roughconductor`: the complex IOR and the microfacet lobe.
    fn conductor(
        &mut self,
        node: Node,
        props: &Props,
        kind: &str,
    ) -> Result<(ComplexIor, Microfacet), String> {
        let ior = self.conductor_ior(node, props)?;
        if let Some(s) = props.color(self, "specular_reflectance")? {
            if s != DVec3::ONE {
                return Err(self.error(node, "specular_reflectance other than 1 is not supported"));
            }
        }
        let microfacet = if kind == "roughconductor" {
            self.roughness(node, props)?
        } else {
            Microfacet {
                distribution: Distribution::Beckmann,
                alpha: MIRROR_ALPHA,
            }
        };
        Ok((ior, microfacet))
    }

    /// A conductor's `material` preset or `eta` and `k` (default `none`, a perfect mirror).
    fn conductor_ior(&mut self, node: Node, props: &Props) -> Result<ComplexIor, String> {
        let preset = props.string(self, "material")?;
        let eta = props.color(self, "eta")?;
        let k = props.color(self, "k")?;
        let ior = match (preset, eta, k) {
            (None, None, None) => metal_preset("none").unwrap(),
            (Some(p), None, None) => metal_preset(&p).ok_or_else(|| {
                self.error(
                    node,
                    &format!(
                        "material '{p}' has no preset here (Ag, Al, Au, Cr, Cu, none); give \
                         eta and k"
                    ),
                )
            })?,
            (None, Some(eta), Some(k)) => ComplexIor {
                eta: rgb_in(eta.to_array(), MAX_IOR, "eta").map_err(|e| self.error(node, &e))?,
                k: rgb_in(k.to_array(), MAX_IOR, "k").map_err(|e| self.error(node, &e))?,
            },
            _ => return Err(self.error(node, "give either material or both eta and k")),
        };
        Ok(ior)
    }

    /// A rough BSDF's `distribution` and `alpha` (or equal `alpha_u`, `alpha_v`).
    fn roughness(&mut self, node: Node, props: &Props) -> Result<Microfacet, String> {
        let distribution = match props.string(self, "distribution")?.as_deref() {
            None | Some("beckmann") => Distribution::Beckmann,
            Some("ggx") => Distribution::Ggx,
            Some(d) => return Err(self.error(node, &format!("distribution '{d}' (beckmann, ggx)"))),
        };
        let alpha = match (
            props.float(self, "alpha")?,
            props.float(self, "alpha_u")?,
            props.float(self, "alpha_v")?,
        ) {
            (Some(a), None, None) => a,
            (None, None, None) => 0.1,
            (None, Some(u), Some(v)) if u == v => u,
            _ => {
                return Err(self.error(
                    node,
                    "anisotropic roughness is not supported (give alpha, or equal alpha_u and \
                     alpha_v)",
                ))
            }
        };
        if !(MIN_ROUGHNESS..=MAX_ROUGHNESS).contains(&alpha) {
            return Err(self.error(
                node,
                &format!("alpha must be in [{MIN_ROUGHNESS:e}, {MAX_ROUGHNESS}], got {alpha}"),
            ));
        }
        self.warn_unless(
            props,
            "sample_visible",
            true,
            "visible normals are always sampled (only the noise differs)",
        )?;
        Ok(Microfacet {
            distribution,
            alpha,
        })
    }

    /// `plastic`/`roughplastic`: a Lambert base under a smooth or rough dielectric coating,
    /// as Mitsuba computes it ([`Plastic`]); plastic's mirror lobe is α = [`MIRROR_ALPHA`].
    fn plastic(&mut self, node: Node, props: &Props, kind: &str) -> Result<Material, String> {
        let ior = |s: &mut Self, name: &str, default: f64| -> Result<f64, String> {
            match props.entry(name) {
                None => Ok(default),
                Some(e) => {
                    e.used.set(true);
                    match &e.value {
                        Value::Float(v) => Ok(*v),
                        Value::Str(s2) => dielectric_ior(s2).ok_or_else(|| {
                            s.error(
                                e.node,
                                &format!("IOR '{s2}' has no preset here; give a number"),
                            )
                        }),
                        _ => Err(s.error(e.node, "an IOR is a float or a material name")),
                    }
                }
            }
        };
        let int_ior = ior(self, "int_ior", 1.49)?;
        let ext_ior = ior(self, "ext_ior", 1.000277)?;
        let eta = int_ior / ext_ior;
        if !(eta > 0.0 && eta <= MAX_IOR && eta != 1.0) {
            return Err(self.error(
                node,
                &format!("int_ior / ext_ior must be in (0, {MAX_IOR}] and not 1"),
            ));
        }
        let rho = props
            .color(self, "diffuse_reflectance")?
            .unwrap_or(DVec3::splat(0.5));
        let rho =
            reflectance(rho.to_array(), "diffuse_reflectance").map_err(|e| self.error(node, &e))?;
        if let Some(s) = props.color(self, "specular_reflectance")? {
            if s != DVec3::ONE {
                return Err(self.error(node, "specular_reflectance other than 1 is not supported"));
            }
        }
        let nonlinear = props.bool(self, "nonlinear")?.unwrap_or(false);
        let plastic = if kind == "roughplastic" {
            let microfacet = self.roughness(node, props)?;
            let start = std::time::Instant::now();
            let how = if CoatingTables::cached(eta, &microfacet) {
                "shared"
            } else {
                "computed"
            };
            let plastic = Plastic::rough(eta, microfacet, rho, nonlinear);
            self.setup.push(
                StageKind::Material,
                format!("material {} (coating tables {how})", self.label(node)),
                start.elapsed().as_secs_f64(),
            );
            plastic
        } else {
            let mirror = Microfacet {
                distribution: Distribution::Beckmann,
                alpha: MIRROR_ALPHA,
            };
            Plastic::smooth(eta, mirror, rho, nonlinear)
        };
        Ok(Material::Plastic(
            plastic.map_err(|e| self.error(node, &e))?,
        ))
    }

    /// `normalmap` around a (rough) conductor: a glint conductor over the bitmap, with
    /// `σr = α/√2` (docs/mitsuba-import.md).
    fn normal_mapped(
        &mut self,
        node: Node<'a, 'i>,
        props: &Props<'a, 'i>,
        depth: usize,
    ) -> Result<Material, String> {
        let inner = self.inner_bsdf(props)?;
        let inner = self.unwrap_twosided(inner, depth + 1)?;
        let inner_props = self.props(inner)?;
        let inner_kind = self.required(inner, "type")?;
        if inner_kind != "conductor" && inner_kind != "roughconductor" {
            return Err(self.error(
                inner,
                "a normalmap is supported around a conductor or roughconductor only",
            ));
        }
        let (ior, microfacet) = self.conductor(inner, &inner_props, &inner_kind)?;
        self.finish(&inner_props)?;
        let texture = props.object("normalmap").ok_or_else(|| {
            self.error(node, "needs <texture type=\"bitmap\" name=\"normalmap\">")
        })?;
        let texture = self.resolve(texture)?;
        let tex = self.props(texture)?;
        if self.required(texture, "type")? != "bitmap" {
            return Err(self.error(texture, "the normal map must be a bitmap texture"));
        }
        let file = tex
            .string(self, "filename")?
            .ok_or_else(|| self.error(texture, "needs <string name=\"filename\">"))?;
        if !tex.bool(self, "raw")?.unwrap_or(false) {
            self.warn(
                texture,
                "raw = false is ignored: the map is read raw, n = 2·rgb − 1 (Mitsuba would \
                 sRGB-decode an 8-bit map first, which bends its normals; give \
                 <boolean name=\"raw\" value=\"true\"/>)",
            )?;
        }
        if let Some(w) = tex.string(self, "wrap_mode")? {
            if w != "repeat" {
                return Err(self.error(
                    texture,
                    &format!("wrap_mode '{w}' is not supported (repeat)"),
                ));
            }
        }
        self.warn_ignored(
            &tex,
            &["filter_type", "format", "accel"],
            "the P-NDF filters the map itself, in double precision",
        )?;
        // The bitmap's to_uv (Mitsuba keeps its 2-D part: the x, y rows and translation),
        // then a glint plugin's `tiles`.
        let mut uv_transform = UvTransform::IDENTITY;
        if let Some(m) = tex.transform("to_uv") {
            uv_transform = UvTransform {
                linear: DMat2::from_cols(
                    m.x_axis.truncate().truncate(),
                    m.y_axis.truncate().truncate(),
                ),
                offset: m.w_axis.truncate().truncate(),
            };
        }
        if let Some(t) = props.float(self, "tiles")? {
            uv_transform = uv_transform.then(&UvTransform::tiling(DVec2::splat(t)));
        }
        check_uv_transform(&uv_transform)
            .map_err(|e| self.error(texture, &format!("to_uv (with tiles): {e}")))?;
        self.warn_unless(
            props,
            "use_shadowing_function",
            false,
            "glints has no shadow-terminator term (its P-NDF is shadowed by the map's slope \
             statistics instead); on gentle maps it moves Mitsuba's mean by under 0.1 %",
        )?;
        self.warn_unless(
            props,
            "flip_invalid_normals",
            false,
            "glints does not flip normals facing away from the viewer; on gentle maps it \
             moves Mitsuba's mean by under 0.1 %",
        )?;
        self.finish(&tex)?;
        let sigma_r = (microfacet.alpha / 2f64.sqrt()).max(MIN_ROUGHNESS);
        let method = self
            .options
            .method
            .unwrap_or(GlintConductor::DEFAULT_METHOD);
        let g = self.glint_conductor(node, texture, &file, ior, sigma_r, method, uv_transform)?;
        Ok(Material::Glint(g))
    }

    /// `<bsdf type="glints">` (the Mitsuba plugin of python/glints/mitsuba.py): a glint
    /// conductor over the `normalmap` file, `sigma_r` (or `alpha`/√2), `material` or `eta`
    /// and `k`, `tiling` and `method` as the plugin reads them, the half vector held constant
    /// over the footprint as the plugin's batch queries do (docs/mitsuba-plugin.md).
    fn glints_plugin(
        &mut self,
        node: Node<'a, 'i>,
        props: &Props<'a, 'i>,
    ) -> Result<Material, String> {
        let file = props
            .string(self, "normalmap")?
            .ok_or_else(|| self.error(node, "needs <string name=\"normalmap\">"))?;
        let sigma_r = match (props.float(self, "alpha")?, props.float(self, "sigma_r")?) {
            (Some(_), Some(_)) => return Err(self.error(node, "give either alpha or sigma_r")),
            (Some(a), None) if !(a > 0.0 && a <= MAX_ROUGHNESS) => {
                return Err(self.error(
                    node,
                    &format!("alpha must be in (0, {MAX_ROUGHNESS}], got {a}"),
                ))
            }
            (Some(a), None) => a / 2f64.sqrt(),
            (None, Some(s)) => s,
            (None, None) => GLINTS_PLUGIN_SIGMA_R,
        };
        let ior = self.conductor_ior(node, props)?;
        let tiling = props.float(self, "tiling")?.unwrap_or(1.0);
        let uv_transform = UvTransform::tiling(DVec2::splat(tiling));
        check_uv_transform(&uv_transform).map_err(|e| self.error(node, &format!("tiling: {e}")))?;
        let method = match props.string(self, "method")? {
            Some(m) => m.parse().map_err(|e: String| self.error(node, &e))?,
            None => GlintConductor::DEFAULT_METHOD,
        };
        let method = self.options.method.unwrap_or(method);
        let mut g = self.glint_conductor(node, node, &file, ior, sigma_r, method, uv_transform)?;
        g.half_vector_turns = false;
        Ok(Material::Glint(g))
    }

    /// A glint conductor over the map `file` (read as Mitsuba does: `n = 2·rgb − 1`, `+t` =
    /// `n × ∂p/∂u`), loaded once per path; errors about the file point at `texture`.
    #[allow(clippy::too_many_arguments)]
    fn glint_conductor(
        &mut self,
        node: Node,
        texture: Node,
        file: &str,
        ior: ComplexIor,
        sigma_r: f64,
        method: Method,
        uv_transform: UvTransform,
    ) -> Result<GlintConductor, String> {
        let path = self.base.join(file);
        self.setup.wait_for_image_library(&path);
        let (w, h, _) = image_size(&path).map_err(|e| self.error(texture, &e.to_string()))?;
        if !self.maps.contains_key(&path) {
            // A file shared by several BSDFs is loaded (and counted) once.
            self.texels = self.texels.saturating_add(w.saturating_mul(h));
        }
        if self.texels > MAX_SCENE_TEXELS {
            return Err(self.error(
                texture,
                &format!("the normal maps exceed {MAX_SCENE_TEXELS} texels together"),
            ));
        }
        // Mitsuba decodes n = 2·rgb − 1 whatever the pixel type, in its shading frame
        // (∂p/∂u, n × ∂p/∂u, n): the material's Bitangent::NormalCrossTangent.
        let options = NormalMapOptions {
            encoding: Encoding::Unorm,
            flip_y: false,
            addressing: Addressing::Wrap,
            precision: Default::default(),
        };
        let map = match self.maps.get(&path) {
            Some(map) => map.clone(),
            None => {
                let start = std::time::Instant::now();
                let map = Arc::new(
                    load_normal_map(&path, &options)
                        .map_err(|e| self.error(texture, &e.to_string()))?,
                );
                self.setup.push(
                    StageKind::Map,
                    format!("map {} (loaded)", path.display()),
                    start.elapsed().as_secs_f64(),
                );
                self.maps.insert(path.clone(), map.clone());
                map
            }
        };
        let start = std::time::Instant::now();
        let mut g = GlintConductor::new(ior, map, sigma_r, method, &MethodOptions::default())
            .map_err(|e| self.error(node, &e))?;
        self.setup.push(
            StageKind::Material,
            format!("material {} ({method})", self.label(node)),
            start.elapsed().as_secs_f64(),
        );
        g.uv_transform = uv_transform;
        g.bitangent = Bitangent::NormalCrossTangent;
        Ok(g)
    }

    /// A `twosided` wrapper's BSDF, or `node` itself.
    fn unwrap_twosided(
        &mut self,
        node: Node<'a, 'i>,
        depth: usize,
    ) -> Result<Node<'a, 'i>, String> {
        if depth > MAX_PLUGIN_DEPTH {
            return Err(self.error(node, &format!("BSDFs nest deeper than {MAX_PLUGIN_DEPTH}")));
        }
        if node.attribute("type") != Some("twosided") {
            return Ok(node);
        }
        let props = self.props(node)?;
        props.bool(self, "allow_transmission")?;
        let inner = self.inner_bsdf(&props)?;
        self.finish(&props)?;
        self.unwrap_twosided(inner, depth + 1)
    }
}

/// The `glints` plugin's intrinsic roughness without `alpha` or `sigma_r` (the C API's
/// default).
const GLINTS_PLUGIN_SIGMA_R: f64 = 0.01;

/// Mitsuba's conductor `material` names we have IORs for; `none` is Mitsuba's default, a
/// perfect mirror (`η = 0, k = 1`: `F = 1` at every angle).
fn metal_preset(name: &str) -> Option<ComplexIor> {
    Some(match name {
        "Ag" => Metal::Silver.ior(),
        "Al" => Metal::Aluminium.ior(),
        "Au" => Metal::Gold.ior(),
        "Cr" => Metal::Chromium.ior(),
        "Cu" => Metal::Copper.ior(),
        "none" => ComplexIor {
            eta: DVec3::ZERO,
            k: DVec3::ONE,
        },
        _ => return None,
    })
}

/// A few of Mitsuba's named dielectric IORs.
fn dielectric_ior(name: &str) -> Option<f64> {
    Some(match name {
        "vacuum" => 1.0,
        "air" => 1.000277,
        "water" => 1.333,
        "bk7" => 1.5046,
        "polypropylene" => 1.49,
        "acrylic glass" => 1.49,
        _ => return None,
    })
}
