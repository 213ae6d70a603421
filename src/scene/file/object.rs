//! `[[objects]]`: meshes (built-in or OBJ/PLY files), their materials, transforms and
//! emission.

use super::material::Materials;
use super::source::{Depth, Source};
use super::values::Vec3OrScalar;
use crate::bsdf::Material;
use crate::lights::{Light, MeshEmitter};
use crate::limits::{
    radiance, within_coord_bound, MAX_COORD, MAX_SCENE_MESH_BYTES, MAX_SCENE_TRIANGLES,
    MAX_SEGMENTS,
};
use crate::scene::setup::bytes_text;
use crate::scene::{meshes, Object, SetupTimes, StageKind};
use crate::trace::TriangleMesh;
use glam::DVec3;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use toml::Spanned;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct ObjectFile {
    mesh: Spanned<String>,
    /// Optional only for an emitter (which is black diffuse without one) and for an OBJ
    /// whose every `usemtl` name `materials` maps.
    material: Option<Spanned<String>>,
    /// An OBJ's `usemtl` names → material keys (faces of other names take `material`).
    materials: Option<Spanned<BTreeMap<String, Spanned<String>>>>,
    emission: Option<Vec3OrScalar>,
    #[serde(default)]
    translate: [f64; 3],
    #[serde(default)]
    rotate: [f64; 3],
    #[serde(default = "default_scale")]
    scale: Vec3OrScalar,
    #[serde(default = "default_segments")]
    segments: u32,
}

fn default_scale() -> Vec3OrScalar {
    Vec3OrScalar::Scalar(1.0)
}
fn default_segments() -> u32 {
    96
}

/// Segments of the stand-in sphere [`Depth::Validate`] transforms: a multiple of 4, so its
/// vertices include the six axis points of the unit sphere, as every built sphere's do.
const VALIDATE_SPHERE_SEGMENTS: u32 = 8;

/// Builds every object of `specs` with its material from `materials` (an emitter without
/// one gets a black diffuse material, appended), after sizing the mesh files against
/// [`MAX_SCENE_MESH_BYTES`] and counting built-in meshes against [`MAX_SCENE_TRIANGLES`];
/// returns the objects and the mesh lights of the emitting ones. Each object's mesh (read or
/// built, transformed) and each emitter's distribution is a stage of `setup`.
pub(super) fn build_objects(
    specs: &[Spanned<ObjectFile>],
    materials: &mut Materials,
    src: &Source,
    setup: &mut SetupTimes,
) -> Result<(Vec<Object>, Vec<Light>), String> {
    let names = &materials.names;
    let materials = &mut materials.list;
    // OBJ files are sized, and built-in meshes counted, before any is read or built; OBJ
    // triangles are counted as they load.
    size_mesh_files(specs, src)?;
    let mut triangles = count_sphere_triangles(specs, src)?;
    let mut objects = Vec::new();
    let mut emitters = Vec::new();
    let mut black_material = None;
    for (i, o) in specs.iter().enumerate() {
        let start = std::time::Instant::now();
        let (span, o) = (o.span(), o.get_ref());
        let name = format!("objects[{i}] ({})", o.mesh.get_ref());
        let lookup = |mat: &Spanned<String>| {
            names
                .iter()
                .position(|n| n == mat.get_ref())
                .ok_or_else(|| {
                    src.at(
                        mat.span(),
                        format!(
                            "{name}: unknown material '{}' (defined: {})",
                            mat.get_ref(),
                            if names.is_empty() {
                                "none".to_string()
                            } else {
                                names.join(", ")
                            }
                        ),
                    )
                })
        };
        // usemtl name → material index.
        let mut by_usemtl: Vec<(&str, usize)> = Vec::new();
        if let Some(map) = &o.materials {
            let file = o.mesh.get_ref();
            if matches!(file.as_str(), "plane" | "sphere" | "cube")
                || meshes::is_ply(Path::new(file))
            {
                return Err(src.at(
                    map.span(),
                    format!(
                        "{name}: materials maps the usemtl names of an OBJ file; {file} has none"
                    ),
                ));
            }
            if o.emission.is_some() {
                return Err(src.at(
                    map.span(),
                    format!("{name}: an emitting object takes one material; not with materials"),
                ));
            }
            for (usemtl, mat) in map.get_ref() {
                by_usemtl.push((usemtl, lookup(mat)?));
            }
        }
        let material = match &o.material {
            Some(mat) => Some(lookup(mat)?),
            None if o.emission.is_some() => Some(*black_material.get_or_insert_with(|| {
                materials.push(Material::Diffuse(DVec3::ZERO));
                materials.len() - 1
            })),
            None if o.materials.is_some() => None,
            None => {
                return Err(src.at(
                    span.clone(),
                    format!("{name}: needs a material (only an emitter may omit it)"),
                ))
            }
        };
        let emission = o
            .emission
            .map(|e| radiance(e.vec().to_array(), "emission"))
            .transpose()
            .map_err(|e| src.at(span.clone(), format!("{name}: {e}")))?;
        // Checked above: without `materials` an object has a material.
        let one = |m: TriangleMesh| vec![(name.clone(), m, material.expect("a material"))];
        let parts: Vec<(String, TriangleMesh, usize)> = match (o.mesh.get_ref().as_str(), src.depth)
        {
            ("plane", _) => one(meshes::plane()),
            ("sphere", Depth::Build) => one(meshes::sphere(o.segments)),
            ("sphere", Depth::Validate) => one(meshes::sphere(VALIDATE_SPHERE_SEGMENTS)),
            ("cube", _) => one(meshes::cube()),
            (file, Depth::Build) => match &o.materials {
                Some(map) => {
                    let loaded = meshes::load_obj_parts(&src.base.join(file))
                        .map_err(|e| src.at(o.mesh.span(), e))?;
                    obj_parts(&name, loaded, &by_usemtl, material)
                        .map_err(|e| src.at(map.span(), e))?
                }
                None => one(meshes::load_mesh_file(&src.base.join(file))
                    .map_err(|e| src.at(o.mesh.span(), e))?),
            },
            // Sized above; its content is only known by reading it.
            (_, Depth::Validate) => continue,
        };
        if o.mesh.get_ref() != "sphere" {
            let n: usize = parts.iter().map(|p| p.1.indices.len()).sum();
            triangles = triangles.saturating_add(n);
        }
        if triangles > MAX_SCENE_TRIANGLES {
            return Err(src.at(
                span,
                format!("{name}: the objects exceed {MAX_SCENE_TRIANGLES} triangles together"),
            ));
        }
        let scale = o.scale.vec();
        if scale.abs().min_element() == 0.0 || !scale.is_finite() {
            return Err(src.at(span, format!("{name}: scale must be finite and non-zero")));
        }
        let translate = DVec3::from_array(o.translate);
        if !within_coord_bound(translate) {
            return Err(src.at(
                span,
                format!(
                    "{name}: translate must be finite and within ±{:e}",
                    MAX_COORD
                ),
            ));
        }
        if !DVec3::from_array(o.rotate).is_finite() {
            return Err(src.at(span, format!("{name}: rotate must be finite")));
        }
        let t = meshes::transform_matrix(
            DVec3::from_array(o.translate),
            DVec3::from_array(o.rotate),
            scale,
        );
        let triangles_here: usize = parts.iter().map(|p| p.1.indices.len()).sum();
        let mut emitter_stages = SetupTimes::default();
        for (name, mut m, material) in parts {
            if matches!(materials[material], Material::Glint(_)) && m.uvs.is_none() {
                return Err(src.at(
                    span.clone(),
                    format!("{name}: a glint material needs UVs, and the mesh has none"),
                ));
            }
            meshes::transform_mesh(&mut m, t);
            if let Some(p) = m
                .positions
                .iter()
                .find(|p| !within_coord_bound(p.as_dvec3()))
            {
                return Err(src.at(
                    span,
                    format!(
                        "{name}: vertex {p} (after scale, rotate, translate) is not finite or \
                         outside ±{:e} scene units",
                        MAX_COORD
                    ),
                ));
            }
            if let Some(radiance) = emission {
                let start = std::time::Instant::now();
                let triangles = m
                    .indices
                    .iter()
                    .map(|t| t.map(|v| m.positions[v as usize].as_dvec3()))
                    .collect();
                let emitter = MeshEmitter::new(objects.len(), triangles, radiance)
                    .map_err(|e| src.at(span.clone(), format!("{name}: emission: {e}")))?;
                emitters.push(Light::Mesh(Arc::new(emitter)));
                emitter_stages.push(
                    StageKind::Lights,
                    format!("{name}: emitting triangles' distribution"),
                    start.elapsed().as_secs_f64(),
                );
            }
            objects.push(Object {
                name,
                mesh: m,
                material,
            });
        }
        let seconds = start.elapsed().as_secs_f64() - emitter_stages.total();
        let file = o.mesh.get_ref();
        match file.as_str() {
            "plane" | "sphere" | "cube" => setup.push(
                StageKind::Mesh,
                format!("mesh {file} (built in, {triangles_here} triangles)"),
                seconds,
            ),
            _ => {
                let bytes = meshes::mesh_file_size(&src.base.join(file))
                    .map_err(|e| src.at(o.mesh.span(), e))?;
                setup.push_read(
                    StageKind::Mesh,
                    format!(
                        "mesh {file} ({}, {triangles_here} triangles)",
                        bytes_text(bytes)
                    ),
                    seconds,
                    bytes,
                );
            }
        }
        setup.0.append(&mut emitter_stages.0);
    }
    if specs.is_empty() {
        return Err(" the scene has no [[objects]]".into());
    }
    Ok((objects, emitters))
}

/// Sizes every mesh file the objects name (each a regular file), all of them together at
/// most [`MAX_SCENE_MESH_BYTES`], before any is read.
fn size_mesh_files(specs: &[Spanned<ObjectFile>], src: &Source) -> Result<(), String> {
    let mut obj_bytes = 0u64;
    for (i, o) in specs.iter().enumerate() {
        let file = o.get_ref().mesh.get_ref();
        if matches!(file.as_str(), "plane" | "sphere" | "cube") {
            continue;
        }
        let bytes = meshes::mesh_file_size(&src.base.join(file))
            .map_err(|e| src.at(o.get_ref().mesh.span(), e))?;
        obj_bytes = obj_bytes.saturating_add(bytes);
        if obj_bytes > MAX_SCENE_MESH_BYTES {
            return Err(src.at(
                o.span(),
                format!(
                    "objects[{i}] ({file}): the mesh files (OBJ, PLY) exceed \
                     {MAX_SCENE_MESH_BYTES} bytes together"
                ),
            ));
        }
    }
    Ok(())
}

/// Checks every object's `segments` and counts the spheres' triangles, at most
/// [`MAX_SCENE_TRIANGLES`], before any mesh is built.
fn count_sphere_triangles(specs: &[Spanned<ObjectFile>], src: &Source) -> Result<usize, String> {
    let mut triangles = 0usize;
    for (i, o) in specs.iter().enumerate() {
        let o_ref = o.get_ref();
        if o_ref.segments > MAX_SEGMENTS {
            return Err(src.at(
                o.span(),
                format!(
                    "objects[{i}] ({}): segments must be at most {MAX_SEGMENTS}, got {}",
                    o_ref.mesh.get_ref(),
                    o_ref.segments
                ),
            ));
        }
        if o_ref.mesh.get_ref() == "sphere" {
            triangles += meshes::sphere_triangles(o_ref.segments);
            if triangles > MAX_SCENE_TRIANGLES {
                return Err(src.at(
                    o.span(),
                    format!(
                        "objects[{i}] (sphere): the objects exceed {MAX_SCENE_TRIANGLES} \
                         triangles together"
                    ),
                ));
            }
        }
    }
    Ok(triangles)
}

/// An OBJ's parts ([`meshes::load_obj_parts`]) with their materials: a part's `usemtl` name
/// mapped by `by_usemtl` (an object's `materials`), else the object's `material`. Errors
/// name a `usemtl` name that neither gives a material, and a mapped name the file does not
/// use (a typo would otherwise go unnoticed).
fn obj_parts(
    name: &str,
    parts: Vec<meshes::ObjPart>,
    by_usemtl: &[(&str, usize)],
    material: Option<usize>,
) -> Result<Vec<(String, TriangleMesh, usize)>, String> {
    let used: Vec<&str> = parts.iter().filter_map(|p| p.usemtl.as_deref()).collect();
    if let Some((unused, _)) = by_usemtl.iter().find(|(u, _)| !used.contains(u)) {
        return Err(format!(
            "{name}: materials maps usemtl '{unused}', which the OBJ file does not use (it \
             uses: {})",
            if used.is_empty() {
                "no usemtl".to_string()
            } else {
                used.join(", ")
            }
        ));
    }
    parts
        .into_iter()
        .map(|p| {
            let mapped = p
                .usemtl
                .as_deref()
                .and_then(|u| by_usemtl.iter().find(|(n, _)| *n == u))
                .map(|&(_, m)| m);
            let label = match &p.usemtl {
                Some(u) => format!("{name} usemtl '{u}'"),
                None => format!("{name} faces before any usemtl"),
            };
            match mapped.or(material) {
                Some(m) => Ok((label, p.mesh, m)),
                None => Err(format!(
                    "{label}: materials does not map it and the object has no material for \
                     the faces it leaves out"
                )),
            }
        })
        .collect()
}
