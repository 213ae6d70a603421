//! `[materials.NAME]`: glint, smooth and diffuse materials, their metals and normal maps.

use super::source::{Depth, Source};
use super::values::{Vec2OrScalar, Vec3OrScalar};
use crate::bsdf::{
    ComplexIor, Distribution, GlintConductor, Material, Metal, Microfacet, SmoothConductor,
    UvTransform,
};
use crate::io::{image_size, load_normal_map, Encoding, NormalMapOptions};
use crate::limits::{
    check_procedural_size, reflectance, rgb_in, uv_transform_rows, MAX_IOR, MAX_ROUGHNESS,
    MAX_SCENE_TEXELS, MAX_SUBDIV, MAX_TILING, MAX_TOLERANCE, MIN_ROUGHNESS, MIN_SIGMA_R,
    MIN_TOLERANCE,
};
use crate::ndf::procedural::{self, SurfaceKind};
use crate::ndf::{Addressing, Method, MethodOptions, NormalMap, PndfConfig, Precision};
use crate::scene::{reference_render, SetupTimes, StageKind};
use crate::text::{num, nums};
use glam::DVec2;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "lowercase", deny_unknown_fields)]
pub(super) enum MaterialFile {
    Glint {
        #[serde(flatten)]
        metal: MetalFile,
        normal_map: Option<String>,
        procedural: Option<ProceduralFile>,
        #[serde(default = "default_encoding")]
        encoding: Box<str>,
        #[serde(default)]
        flip_y: bool,
        /// `"exact"` (the default, lossless) or `"compact"`: how the map stores its texels.
        precision: Option<Box<str>>,
        #[serde(default = "default_tiling")]
        tiling: Vec2OrScalar,
        /// Rows `[a, b, c]`, `[d, e, f]` of the affine map of `(u, 1 − v)`, before `tiling`.
        uv_transform: Option<Box<[[f64; 3]; 2]>>,
        #[serde(default = "default_sigma_r")]
        sigma_r: f64,
        #[serde(default = "default_method")]
        method: String,
        tolerance: Option<f64>,
        lod_threshold: Option<f64>,
        wu25_lod_threshold: Option<f64>,
        #[serde(default)]
        prefilter: bool,
        /// `"turning"` (the default) or `"constant"`: how a pixel's half vector is taken
        /// across its footprint.
        half_vector: Option<Box<str>>,
        #[serde(default = "default_subdivision")]
        subdivision: u32,
        #[serde(default = "default_true")]
        shadowing: bool,
        #[serde(default)]
        base: [f64; 3],
    },
    Smooth {
        #[serde(flatten)]
        metal: MetalFile,
        roughness: f64,
        #[serde(default = "default_distribution")]
        distribution: String,
        #[serde(default)]
        base: [f64; 3],
    },
    Diffuse {
        albedo: Vec3OrScalar,
    },
}

/// `metal = "gold"` or `eta = [..], k = [..]`.
#[derive(Deserialize)]
pub(super) struct MetalFile {
    metal: Option<String>,
    eta: Option<[f64; 3]>,
    k: Option<[f64; 3]>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ProceduralFile {
    kind: String,
    #[serde(default = "default_map_size")]
    size: usize,
    #[serde(default)]
    seed: u64,
}

fn default_encoding() -> Box<str> {
    "auto".into()
}
fn default_tiling() -> Vec2OrScalar {
    Vec2OrScalar::Scalar(1.0)
}
fn default_sigma_r() -> f64 {
    0.01
}
fn default_method() -> String {
    GlintConductor::DEFAULT_METHOD.to_string()
}
fn default_subdivision() -> u32 {
    4
}
fn default_true() -> bool {
    true
}
fn default_distribution() -> String {
    "beckmann".into()
}
fn default_map_size() -> usize {
    512
}

/// The scene's materials, in name order, with their names.
pub(super) struct Materials {
    pub names: Vec<String>,
    pub list: Vec<Material>,
    /// Per map made and per glint material's evaluators: what and the seconds it took.
    pub setup: SetupTimes,
}

/// Builds every material of `specs` (glint ones with `method` instead of their own when
/// given), after counting their maps against [`MAX_SCENE_TEXELS`]; refuses a mix of the
/// reference method with others.
pub(super) fn build_materials(
    specs: &BTreeMap<String, Spanned<MaterialFile>>,
    src: &Source,
    method: Option<Method>,
) -> Result<Materials, String> {
    let mut setup = SetupTimes::default();
    count_texels(specs, src, &mut setup)?;
    let mut names = Vec::new();
    let mut materials = Vec::new();
    let mut maps = MapCache::default();
    for (name, m) in specs {
        let start = std::time::Instant::now();
        let made = maps.times.0.len();
        let material = build_material(m.get_ref(), src, method, &mut maps)
            .map_err(|e| src.at(m.span(), format!("material '{name}': {e}")))?;
        // The map this material made (if any) first, then the rest of its time.
        let mut own = start.elapsed().as_secs_f64();
        for stage in &maps.times.0[made..] {
            own -= stage.seconds;
            setup.0.push(stage.clone());
        }
        if let Material::Glint(g) = &material {
            setup.push(
                StageKind::Material,
                format!("material '{name}' ({})", g.method),
                own.max(0.0),
            );
        }
        names.push(name.clone());
        materials.push(material);
    }
    let glint_methods: Vec<(String, Method)> = names
        .iter()
        .zip(&materials)
        .filter_map(|(n, m)| match m {
            Material::Glint(g) => Some((format!("'{n}'"), g.method)),
            _ => None,
        })
        .collect();
    reference_render(&glint_methods).map_err(|e| format!(" {e}"))?;
    Ok(Materials {
        names,
        list: materials,
        setup,
    })
}

/// Counts every map before any is generated or loaded, against [`MAX_SCENE_TEXELS`] (the
/// wait for the image library before the first header read is a stage of `setup`).
fn count_texels(
    materials: &BTreeMap<String, Spanned<MaterialFile>>,
    src: &Source,
    setup: &mut SetupTimes,
) -> Result<(), String> {
    // Every map is counted before any is generated or loaded: procedural ones by their size,
    // files by their image header; a source several materials share (as the map cache keys
    // it: kind, size, seed and precision; file, encoding, flip and precision) counts once.
    let mut texels = 0usize;
    let mut generated = std::collections::HashSet::new();
    let mut loaded = std::collections::HashSet::new();
    for (name, m) in materials {
        let map_texels = match m.get_ref() {
            MaterialFile::Glint {
                procedural: Some(p),
                normal_map: None,
                precision,
                ..
            } if generated.insert((&p.kind, p.size, p.seed, precision_key(precision))) => {
                p.size.saturating_mul(p.size)
            }
            MaterialFile::Glint {
                normal_map: Some(file),
                procedural: None,
                encoding,
                flip_y,
                precision,
                ..
            } if loaded.insert((
                src.base.join(file),
                encoding,
                *flip_y,
                precision_key(precision),
            )) =>
            {
                setup.wait_for_image_library(&src.base.join(file));
                let (w, h, _) = image_size(&src.base.join(file))
                    .map_err(|e| src.at(m.span(), format!("material '{name}': normal_map: {e}")))?;
                w.saturating_mul(h)
            }
            _ => 0,
        };
        texels = texels.saturating_add(map_texels);
        if texels > MAX_SCENE_TEXELS {
            return Err(src.at(
                m.span(),
                format!(
                    "material '{name}': the normal maps exceed {MAX_SCENE_TEXELS} texels together"
                ),
            ));
        }
    }
    Ok(())
}

/// A material's `precision` as the map cache keys it (absent is `"exact"`).
fn precision_key(precision: &Option<Box<str>>) -> &str {
    precision.as_deref().unwrap_or("exact")
}

/// The normal maps a scene's materials have loaded or generated, by source: materials on
/// the same source share one map (and so what their methods derive from it).
#[derive(Default)]
struct MapCache {
    maps: Vec<(MapSource, Arc<NormalMap>)>,
    /// Per map made: what it is and the seconds it took.
    times: SetupTimes,
}

/// Where a material's normal map comes from.
#[derive(Clone, Debug, PartialEq)]
enum MapSource {
    File(std::path::PathBuf, Encoding, bool, Precision),
    Procedural(SurfaceKind, usize, u64, Precision),
}

impl MapCache {
    fn get(
        &mut self,
        source: MapSource,
        make: impl FnOnce() -> Result<NormalMap, String>,
    ) -> Result<Arc<NormalMap>, String> {
        if let Some((_, m)) = self.maps.iter().find(|(s, _)| *s == source) {
            return Ok(m.clone());
        }
        let start = std::time::Instant::now();
        let map = Arc::new(make()?);
        let what = match &source {
            MapSource::File(path, ..) => format!("map {} (loaded)", path.display()),
            MapSource::Procedural(kind, size, ..) => {
                format!("map {kind} {size}² (generated)")
            }
        };
        self.times
            .push(StageKind::Map, what, start.elapsed().as_secs_f64());
        self.maps.push((source, map.clone()));
        Ok(map)
    }
}

/// Builds one material; `method_override` replaces a glint material's own method; maps come
/// from (and go to) `maps`.
fn build_material(
    m: &MaterialFile,
    src: &Source,
    method_override: Option<Method>,
    maps: &mut MapCache,
) -> Result<Material, String> {
    match m {
        MaterialFile::Diffuse { albedo } => Ok(Material::Diffuse(reflectance(
            albedo.vec().to_array(),
            "albedo",
        )?)),
        MaterialFile::Smooth {
            metal,
            roughness,
            distribution,
            base: albedo,
        } => {
            if !(MIN_ROUGHNESS..=MAX_ROUGHNESS).contains(roughness) {
                return Err(format!(
                    "roughness must be in [{MIN_ROUGHNESS:e}, {MAX_ROUGHNESS}], got {}",
                    num(*roughness)
                ));
            }
            Ok(Material::Smooth(SmoothConductor {
                ior: build_ior(metal)?,
                microfacet: Microfacet {
                    distribution: distribution.parse::<Distribution>()?,
                    alpha: *roughness,
                },
                base: reflectance(*albedo, "base")?,
            }))
        }
        MaterialFile::Glint {
            metal,
            normal_map,
            procedural,
            encoding,
            flip_y,
            precision,
            tiling,
            uv_transform,
            sigma_r,
            method,
            tolerance,
            lod_threshold,
            wu25_lod_threshold,
            prefilter,
            half_vector,
            subdivision,
            shadowing,
            base: albedo,
        } => {
            if !(MIN_SIGMA_R..1.0).contains(sigma_r) {
                return Err(format!(
                    "sigma_r must be in [{MIN_SIGMA_R}, 1), got {}",
                    num(*sigma_r)
                ));
            }
            let precision: Precision = match precision {
                Some(p) => p.parse()?,
                None => Precision::Exact,
            };
            let map = match (normal_map, procedural) {
                (Some(p), None) => {
                    let encoding = parse_encoding(encoding)?;
                    let path = src.base.join(p);
                    let source = MapSource::File(path.clone(), encoding, *flip_y, precision);
                    match src.depth {
                        Depth::Build => maps.get(source, || {
                            load_map_file(&path, encoding, *flip_y, precision)
                        })?,
                        Depth::Validate => Arc::new(stand_in_map()),
                    }
                }
                (None, Some(p)) => {
                    let kind: SurfaceKind = p.kind.parse()?;
                    check_procedural_size(p.size)?;
                    match src.depth {
                        Depth::Build => maps.get(
                            MapSource::Procedural(kind, p.size, p.seed, precision),
                            || {
                                Ok(procedural::generate_with_precision(
                                    kind, p.size, p.size, p.seed, precision,
                                ))
                            },
                        )?,
                        Depth::Validate => Arc::new(stand_in_map()),
                    }
                }
                _ => {
                    return Err(
                        "needs exactly one of normal_map = \"file\" or procedural = {..}".into(),
                    )
                }
            };
            let tiling = match *tiling {
                Vec2OrScalar::Scalar(s) => DVec2::splat(s),
                Vec2OrScalar::Vec(v) => DVec2::from_array(v),
            };
            if !(tiling.is_finite()
                && tiling.min_element() > 0.0
                && tiling.max_element() <= MAX_TILING)
            {
                return Err(format!(
                    "tiling must be in (0, {MAX_TILING:e}], got {}",
                    nums(&tiling.to_array())
                ));
            }
            if *subdivision == 0 || *subdivision as usize > MAX_SUBDIV {
                return Err(format!(
                    "subdivision must be in 1..={MAX_SUBDIV}, got {subdivision}"
                ));
            }
            // The file's own method is checked even when overridden.
            let own: Method = method.parse()?;
            let method = method_override.unwrap_or(own);
            if let Some(t) = tolerance {
                if !(*t > MIN_TOLERANCE && *t < MAX_TOLERANCE) {
                    return Err(format!("tolerance must be in (0.001, 1), got {}", num(*t)));
                }
            }
            if let Some(t) = lod_threshold {
                if !(t.is_finite() && *t >= 0.0) {
                    return Err(format!(
                        "lod threshold must be finite and >= 0, got {}",
                        num(*t)
                    ));
                }
            }
            if let Some(t) = wu25_lod_threshold {
                if !(t.is_finite() && *t >= 0.0) {
                    return Err(format!(
                        "wu25_lod_threshold must be finite and >= 0, got {t}"
                    ));
                }
            }
            let defaults = MethodOptions::default();
            let options = MethodOptions {
                config: PndfConfig {
                    subdiv: *subdivision,
                    ..PndfConfig::default()
                },
                tolerance: tolerance.unwrap_or(defaults.tolerance),
                lod_threshold: lod_threshold.unwrap_or(defaults.lod_threshold),
                wu25_lod_threshold: wu25_lod_threshold.unwrap_or(defaults.wu25_lod_threshold),
                prefilter: *prefilter,
                ..defaults
            };
            let ior = build_ior(metal)?;
            let base = reflectance(*albedo, "base")?;
            let transform = match uv_transform.as_deref() {
                Some(rows) => uv_transform_rows(rows).map_err(|e| format!("uv_transform: {e}"))?,
                None => UvTransform::IDENTITY,
            };
            let mut g = GlintConductor::new(ior, map, *sigma_r, method, &options)?;
            g.half_vector_turns = match half_vector.as_deref() {
                None | Some("turning") => true,
                Some("constant") => false,
                Some(other) => {
                    return Err(format!("unknown half_vector '{other}' (turning, constant)"))
                }
            };
            g.uv_transform = transform.then(&UvTransform::tiling(tiling));
            g.base = base;
            if !shadowing {
                g.shadowing = None;
            }
            Ok(Material::Glint(g))
        }
    }
}

/// The 1×1 flat map glint materials are checked over by [`super::validate`].
fn stand_in_map() -> NormalMap {
    NormalMap::from_normals(1, 1, &[[0.0, 0.0, 1.0]], Addressing::Wrap)
        .expect("a 1×1 flat map is valid")
}

/// The `encoding` key's value.
fn parse_encoding(encoding: &str) -> Result<Encoding, String> {
    match encoding {
        "auto" => Ok(Encoding::Auto),
        "unorm" => Ok(Encoding::Unorm),
        "signed" => Ok(Encoding::Signed),
        _ => Err(format!(
            "unknown encoding '{encoding}' (auto, unorm, signed)"
        )),
    }
}

/// Loads a normal-map image file with the scene's `encoding`, `flip_y` and `precision`.
fn load_map_file(
    path: &Path,
    encoding: Encoding,
    flip_y: bool,
    precision: Precision,
) -> Result<NormalMap, String> {
    let options = NormalMapOptions {
        encoding,
        flip_y,
        addressing: Addressing::Wrap,
        precision,
    };
    load_normal_map(path, &options).map_err(|e| format!("normal_map: {e}"))
}

fn build_ior(m: &MetalFile) -> Result<ComplexIor, String> {
    match (&m.metal, m.eta, m.k) {
        (Some(name), None, None) => Ok(name.parse::<Metal>()?.ior()),
        (None, Some(eta), Some(k)) => Ok(ComplexIor {
            eta: rgb_in(eta, MAX_IOR, "eta")?,
            k: rgb_in(k, MAX_IOR, "k")?,
        }),
        (None, None, None) => Err("needs metal = \"<preset>\" or eta = [..] and k = [..]".into()),
        _ => Err("give either metal = \"<preset>\" or both eta and k, not a mix".into()),
    }
}
