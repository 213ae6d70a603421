//! `<shape>`: OBJ and PLY files and Mitsuba's built-in shapes, with their BSDF and area
//! emitter.

use super::{Importer, DISK_SEGMENTS, SPHERE_SEGMENTS};
use crate::bsdf::Material;
use crate::limits::{within_coord_bound, MAX_COORD, MAX_SCENE_MESH_BYTES, MAX_SCENE_TRIANGLES};
use crate::scene::meshes;
use crate::scene::setup::{bytes_text, StageKind};
use crate::trace::TriangleMesh;
use glam::{DMat4, DVec3, Vec2, Vec3};
use roxmltree::Node;
use std::f64::consts::PI;

/// What a built shape gives the scene.
pub(super) struct Shape {
    pub mesh: TriangleMesh,
    pub material: usize,
    pub emission: Option<DVec3>,
}

impl<'a, 'i> Importer<'a, 'i, '_> {
    /// Sizes every OBJ and PLY file the scene's shapes name before any is read: each a
    /// regular file, all of them together at most [`MAX_SCENE_MESH_BYTES`].
    pub(super) fn size_meshes(&self, root: Node<'a, 'i>) -> Result<(), String> {
        let mut total = 0u64;
        for node in root.children().filter(|n| n.has_tag_name("shape")) {
            if !matches!(self.attr(node, "type")?.as_deref(), Some("obj" | "ply")) {
                continue;
            }
            let filename = node
                .children()
                .find(|c| c.has_tag_name("string") && c.attribute("name") == Some("filename"));
            // A shape without a file name is reported when it is built.
            let Some(file) = filename
                .map(|f| self.attr(f, "value"))
                .transpose()?
                .flatten()
            else {
                continue;
            };
            let bytes =
                meshes::mesh_file_size(&self.base.join(&file)).map_err(|e| self.error(node, &e))?;
            total = total.saturating_add(bytes);
            if total > MAX_SCENE_MESH_BYTES {
                return Err(self.error(
                    node,
                    &format!("the mesh files exceed {MAX_SCENE_MESH_BYTES} bytes together"),
                ));
            }
        }
        Ok(())
    }

    pub(super) fn shape(&mut self, node: Node<'a, 'i>) -> Result<Shape, String> {
        let start = std::time::Instant::now();
        let props = self.props(node)?;
        // The file read, with its size, for the setup stage.
        let mut file_read = None;
        let kind = self.required(node, "type")?;
        let to_world = props.transform("to_world").unwrap_or(DMat4::IDENTITY);
        let flip_normals = props.bool(self, "flip_normals")?.unwrap_or(false);
        let mut flip_v = true;
        let mut m = match kind.as_str() {
            "obj" | "ply" => {
                let file = props
                    .string(self, "filename")?
                    .ok_or_else(|| self.error(node, "needs <string name=\"filename\">"))?;
                let path = self.base.join(&file);
                if meshes::is_ply(&path) != (kind == "ply") {
                    return Err(self.error(node, &format!("'{file}' is not a .{kind} file")));
                }
                // Mitsuba flips v when flip_tex_coords is set: by default for an OBJ, not
                // for a PLY. Its flipped v is ours as stored.
                flip_v = !props
                    .bool(self, "flip_tex_coords")?
                    .unwrap_or(kind == "obj");
                let mut m = meshes::load_mesh_file(&path).map_err(|e| self.error(node, &e))?;
                let bytes = meshes::mesh_file_size(&path).map_err(|e| self.error(node, &e))?;
                file_read = Some((file, bytes));
                if props.bool(self, "face_normals")?.unwrap_or(false) {
                    m.normals = None;
                }
                m
            }
            "rectangle" => {
                // Flat: face normals are the vertex normals, in Mitsuba too.
                props.bool(self, "face_normals")?;
                rectangle()
            }
            "disk" => disk(DISK_SEGMENTS),
            "cube" => {
                props.bool(self, "face_normals")?;
                flip_v = false;
                meshes::cube()
            }
            "sphere" => {
                let center = props.vector("center").unwrap_or(DVec3::ZERO);
                let radius = props.float(self, "radius")?.unwrap_or(1.0);
                if !(radius > 0.0 && radius <= MAX_COORD) {
                    return Err(
                        self.error(node, &format!("radius must be in (0, 1e7], got {radius}"))
                    );
                }
                let mut m = meshes::sphere(SPHERE_SEGMENTS);
                // Our sphere's pole is +y, Mitsuba's +z (u = φ/2π about z, v = θ/π): a
                // quarter turn about x maps one on the other, UVs included.
                let local = DMat4::from_translation(center)
                    * DMat4::from_scale(DVec3::splat(radius))
                    * DMat4::from_rotation_x(PI / 2.0);
                meshes::transform_mesh(&mut m, local);
                flip_v = false;
                m
            }
            other => {
                return Err(self.error(
                    node,
                    &format!(
                        "shape '{other}' is not supported (obj, ply, rectangle, disk, cube, \
                         sphere)"
                    ),
                ))
            }
        };
        if flip_v {
            if let Some(uvs) = m.uvs.as_mut() {
                for uv in uvs {
                    uv.y = 1.0 - uv.y;
                }
            }
        }
        self.triangles = self.triangles.saturating_add(m.indices.len());
        if self.triangles > MAX_SCENE_TRIANGLES {
            return Err(self.error(
                node,
                &format!("the shapes exceed {MAX_SCENE_TRIANGLES} triangles together"),
            ));
        }
        meshes::transform_mesh(&mut m, to_world);
        if to_world.determinant() < 0.0 {
            // A mirroring transform turns the winding; Mitsuba's normals follow the matrix.
            reverse_winding(&mut m);
        }
        if flip_normals {
            reverse_winding(&mut m);
            if let Some(ns) = m.normals.as_mut() {
                ns.iter_mut().for_each(|n| *n = -*n);
            }
        }
        if let Some(p) = m
            .positions
            .iter()
            .find(|p| !within_coord_bound(p.as_dvec3()))
        {
            return Err(self.error(
                node,
                &format!("vertex {p} (after to_world) is not finite or outside ±{MAX_COORD:e}"),
            ));
        }
        self.warn_ignored(
            &props,
            &["silhouette_sampling_weight"],
            "it steers differentiable rendering only",
        )?;
        let seconds = start.elapsed().as_secs_f64();
        let triangles = m.indices.len();
        match file_read {
            Some((file, bytes)) => self.setup.push_read(
                StageKind::Mesh,
                format!("mesh {file} ({}, {triangles} triangles)", bytes_text(bytes)),
                seconds,
                bytes,
            ),
            None => self.setup.push(
                StageKind::Mesh,
                format!("mesh {kind} (built in, {triangles} triangles)"),
                seconds,
            ),
        }
        let mut material = None;
        let mut emission = None;
        for (c, used) in &props.children {
            let c = self.resolve(*c)?;
            match c.tag_name().name() {
                "bsdf" => material = Some(self.material(c, 0)?),
                "emitter" => emission = Some(self.area_emitter(c)?),
                "medium" => return Err(self.error(c, "participating media are not supported")),
                _ => continue,
            }
            used.set(true);
        }
        self.finish(&props)?;
        // Mitsuba's default BSDF: diffuse, reflectance 0.5.
        let material = match material {
            Some(m) => m,
            None => {
                self.materials.push(Material::Diffuse(DVec3::splat(0.5)));
                self.materials.len() - 1
            }
        };
        if matches!(self.materials[material], Material::Glint(_)) && m.uvs.is_none() {
            return Err(self.error(
                node,
                "a normal-mapped (glint) BSDF needs UVs, the mesh has none",
            ));
        }
        Ok(Shape {
            mesh: m,
            material,
            emission,
        })
    }
}

/// Mitsuba's `rectangle`: `[−1, 1]²` in `xy`, normal `+z`, `(u, v) = ((x + 1)/2, (y + 1)/2)`
/// (Mitsuba's `v`; flipped by the caller).
fn rectangle() -> TriangleMesh {
    let corners = [(-1.0, -1.0), (1.0, -1.0), (1.0, 1.0), (-1.0, 1.0)];
    TriangleMesh {
        positions: corners.iter().map(|&(x, y)| Vec3::new(x, y, 0.0)).collect(),
        indices: vec![[0, 1, 2], [0, 2, 3]],
        uvs: Some(
            corners
                .iter()
                .map(|&(x, y)| Vec2::new((x + 1.0) / 2.0, (y + 1.0) / 2.0))
                .collect(),
        ),
        normals: Some(vec![Vec3::Z; 4]),
    }
}

/// Mitsuba's `disk`: the unit disk in `xy`, normal `+z`, as `segments` triangles around the
/// centre; `(u, v) = (r, φ/2π)` (Mitsuba's `v`), the centre repeated per triangle.
fn disk(segments: u32) -> TriangleMesh {
    let mut mesh = TriangleMesh {
        positions: Vec::new(),
        indices: Vec::new(),
        uvs: Some(Vec::new()),
        normals: Some(Vec::new()),
    };
    let uvs = mesh.uvs.as_mut().unwrap();
    for i in 0..segments {
        let (f0, f1) = (i as f64 / segments as f64, (i + 1) as f64 / segments as f64);
        let base = mesh.positions.len() as u32;
        mesh.positions.push(Vec3::ZERO);
        uvs.push(Vec2::new(0.0, ((f0 + f1) / 2.0) as f32));
        for f in [f0, f1] {
            let (s, c) = (2.0 * PI * f).sin_cos();
            mesh.positions.push(DVec3::new(c, s, 0.0).as_vec3());
            uvs.push(Vec2::new(1.0, f as f32));
        }
        mesh.indices.push([base, base + 1, base + 2]);
    }
    mesh.normals = Some(vec![Vec3::Z; mesh.positions.len()]);
    mesh
}

/// Reverses every triangle's winding (its geometric normal).
fn reverse_winding(m: &mut TriangleMesh) {
    for t in &mut m.indices {
        t.swap(1, 2);
    }
}
