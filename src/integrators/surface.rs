//! The shading point of a ray hit: position, normals, tangent frame, material and its NDF
//! lookup, and the radiance the surface emits back along the ray.

use super::footprint::{
    film_projection, surface_differentials, texel_footprint, texel_jacobian, triangle_uv_tangents,
};
use crate::bsdf::{Bitangent, FilmProjection, Material, NdfLookup, ReflectedLobe};
use crate::scene::camera::RayDifferential;
use crate::scene::RenderScene;
use crate::trace::Hit;
use glam::{DVec2, DVec3};

/// How a glint material finds its NDF at a hit.
#[derive(Clone, Copy, Debug)]
pub enum LookupKind<'a> {
    /// A camera ray with differentials: the P-NDF over the footprint of a pixel filter of
    /// standard deviation `filter_sigma` (pixels).
    Footprint {
        ray: &'a RayDifferential,
        filter_sigma: f64,
    },
    /// A camera ray of the brute-force reference: `G_r` around the one interpolated normal
    /// the ray hits.
    PointNormal,
    /// A ray after a bounce: no differentials, so glint materials shade with their smooth
    /// baseline ([`RenderScene::secondary_material`]).
    Secondary,
}

/// A hit, ready to shade. Directions in `wo`, and those given to [`Self::to_local`], use the
/// tangent frame `(tx, ty, ns)`.
pub struct SurfacePoint<'a> {
    /// Hit position, world space.
    pub p: DVec3,
    /// Unit geometric normal, on the side of the incoming ray.
    pub ng: DVec3,
    /// Unit shading normal, on the same side as `ng`.
    pub ns: DVec3,
    tx: DVec3,
    ty: DVec3,
    /// Unit direction towards where the ray came from, local frame.
    pub wo: DVec3,
    pub material: &'a Material,
    /// The glint material's NDF lookup (`None` for the other materials).
    pub lookup: Option<NdfLookup>,
    /// The widths of a glint material's reflected lobe where `lookup` is a P-NDF footprint
    /// (`None` elsewhere): the P-NDF lobe whose estimator is chosen per light.
    pub pndf_lobe: Option<ReflectedLobe>,
    /// Where the footprint's film offsets land, for BSDF samples drawn without `D` (with a
    /// P-NDF footprint only).
    pub film: Option<FilmProjection>,
    /// Radiance the surface emits towards the ray's origin (zero unless it is an emitter).
    pub emitted: DVec3,
    /// The surface is an emitter that reflects nothing (black diffuse).
    pub black: bool,
    /// Origin for rays leaving the surface: `p` pushed off along `ng`.
    pub origin: DVec3,
}

impl<'a> SurfacePoint<'a> {
    /// The shading point of `hit`, reached along unit `dir`; `None` for a hit that cannot be
    /// shaded (an unknown geometry id, a degenerate triangle).
    pub fn new(
        scene: &'a RenderScene,
        hit: &Hit,
        dir: DVec3,
        kind: LookupKind,
    ) -> Option<SurfacePoint<'a>> {
        let mesh = scene.trace.mesh(hit.geom_id)?;
        let tri = *mesh.indices.get(hit.prim_id as usize)?;
        let id = hit.geom_id as usize;
        let wo_world = -dir;
        let emitted = emitter_at(scene, hit)
            .map_or(DVec3::ZERO, |(k, n)| scene.lights[k].emitted(n, wo_world));
        let index = *scene.geometry_material.get(id)?;
        let material = match kind {
            LookupKind::Secondary => scene.secondary_material(index),
            _ => &scene.materials[index],
        };
        let black = matches!(material, Material::Diffuse(a) if *a == DVec3::ZERO);
        let p = hit.position.as_dvec3();
        // Geometric and shading normals, both facing the ray's origin (two-sided surfaces).
        let mut ng = hit.ng.as_dvec3().normalize_or_zero();
        if ng == DVec3::ZERO {
            return None;
        }
        if ng.dot(wo_world) < 0.0 {
            ng = -ng;
        }
        let mut ns = hit.normal.map_or(ng, |n| n.as_dvec3().normalize_or_zero());
        if ns == DVec3::ZERO {
            ns = ng;
        }
        if ns.dot(ng) < 0.0 {
            ns = -ns;
        }
        let tangents = mesh.uvs.as_ref().and_then(|uvs| {
            let pos = tri.map(|i| mesh.positions[i as usize].as_dvec3());
            let uv = tri.map(|i| uvs[i as usize].as_dvec2());
            triangle_uv_tangents(pos, uv)
        });
        // Shading frame: x along ∂p/∂u projected on the tangent plane, y towards ∂p/∂v
        // (or n × x for a glint material whose map is read in Mitsuba's frame).
        let (tx, mut ty) = frame(ns, tangents);
        if matches!(material, Material::Glint(g) if g.bitangent == Bitangent::NormalCrossTangent) {
            ty = ns.cross(tx);
        }
        let mut film = None;
        let lookup = match (material, kind) {
            (Material::Glint(g), LookupKind::Footprint { ray, filter_sigma }) => {
                let uv = hit.uv.map_or(DVec2::ZERO, |uv| uv.as_dvec2());
                let diff = surface_differentials(p, ng, ray, tangents);
                let juv = texel_jacobian(&diff, g.uv_to_texel());
                let local = |v: DVec3| DVec3::new(v.dot(tx), v.dot(ty), v.dot(ns));
                film = film_projection(ng, ray, juv, [diff.dpdx, diff.dpdy], filter_sigma, local);
                let footprint = texel_footprint(g.texel_position(uv), juv, filter_sigma);
                // The half vector turns across the footprint as its rays move (unless the
                // material holds it constant, Yan et al. 2014's model).
                Some(match film {
                    Some(f) if g.half_vector_turns => NdfLookup::PixelPndf(footprint, f.motion()),
                    _ => NdfLookup::Pndf(footprint),
                })
            }
            (Material::Glint(g), LookupKind::PointNormal) => {
                let uv = hit.uv.map_or(DVec2::ZERO, |uv| uv.as_dvec2());
                Some(NdfLookup::PointNormal(
                    g.interpolant.normal_at(g.texel_position(uv)),
                ))
            }
            _ => None,
        };
        let pndf_lobe = match lookup {
            Some(NdfLookup::Pndf(_) | NdfLookup::PixelPndf(..)) => {
                scene.reflected_lobes.get(index).copied().flatten()
            }
            _ => None,
        };
        let eps = 1e-4 * p.abs().max_element().max(1.0);
        let mut sp = SurfacePoint {
            p,
            ng,
            ns,
            tx,
            ty,
            wo: DVec3::ZERO,
            material,
            lookup,
            pndf_lobe,
            film,
            emitted,
            black,
            origin: p + ng * eps,
        };
        sp.wo = sp.to_local(wo_world);
        Some(sp)
    }

    /// A world direction in the local frame.
    #[inline]
    pub fn to_local(&self, v: DVec3) -> DVec3 {
        DVec3::new(v.dot(self.tx), v.dot(self.ty), v.dot(self.ns))
    }

    /// A local direction in world space.
    #[inline]
    pub fn to_world(&self, v: DVec3) -> DVec3 {
        self.tx * v.x + self.ty * v.y + self.ns * v.z
    }
}

/// The light whose emitting geometry `hit` lies on, and the hit triangle's unit winding
/// normal there (the normal [`crate::lights::Light::emitted`] and
/// [`crate::lights::Light::pdf`] take); `None` off emitters.
pub fn emitter_at(scene: &RenderScene, hit: &Hit) -> Option<(usize, DVec3)> {
    let k = (*scene.geometry_light.get(hit.geom_id as usize)?)?;
    let mesh = scene.trace.mesh(hit.geom_id)?;
    let tri = mesh.indices.get(hit.prim_id as usize)?;
    let [a, b, c] = tri.map(|i| mesh.positions[i as usize].as_dvec3());
    Some((k, (b - a).cross(c - a).normalize_or_zero()))
}

/// An orthonormal tangent frame `(x, y)` around `n`: `x` along `∂p/∂u` projected on the
/// tangent plane, `y = ±n × x` pointing to the same side as `∂p/∂v`.
fn frame(n: DVec3, tangents: Option<(DVec3, DVec3)>) -> (DVec3, DVec3) {
    if let Some((dpdu, dpdv)) = tangents {
        let x = (dpdu - n * n.dot(dpdu)).normalize_or_zero();
        if x != DVec3::ZERO {
            let y = n.cross(x);
            return (x, if y.dot(dpdv) < 0.0 { -y } else { y });
        }
    }
    let helper = if n.x.abs() < 0.9 { DVec3::X } else { DVec3::Y };
    let x = n.cross(helper).normalize();
    (x, n.cross(x))
}
