//! The footprint's UV derivatives against finite differences of neighbouring pixels' hit
//! UVs, traced with Embree on a tilted, non-uniformly scaled plane.

use glam::{DMat2, DVec2, DVec3};
use glints::integrators::footprint::{surface_differentials, texel_jacobian, triangle_uv_tangents};
use glints::scene::camera::Camera;
use glints::scene::meshes as mesh;
use glints::trace::{Device, Ray};

#[test]
fn uv_derivatives_match_finite_differences() {
    let mut plane = mesh::plane();
    mesh::transform_mesh(
        &mut plane,
        mesh::transform_matrix(
            DVec3::new(0.2, -0.3, 0.0),
            DVec3::new(20.0, 25.0, 5.0),
            DVec3::new(2.0, 1.0, 1.3),
        ),
    );
    let device = Device::new().unwrap();
    let mut builder = device.scene_builder();
    builder.add_mesh(plane).unwrap();
    let scene = builder.build().unwrap();
    let (w, h) = (64, 48);
    let cam = Camera::new(DVec3::new(0.0, 1.5, 3.0), DVec3::ZERO, DVec3::Y, 40.0, w, h).unwrap();
    let texels = DVec2::new(512.0, 256.0);
    let uv_at = |x: f64, y: f64| -> Option<DVec2> {
        let r = cam.generate_ray(x, y, [0.0; 2]);
        let hit = scene.intersect(&Ray {
            origin: r.origin.as_vec3(),
            dir: r.dir.as_vec3(),
            tnear: 0.0,
            tfar: f32::INFINITY,
        })?;
        hit.uv.map(|uv| uv.as_dvec2())
    };
    let mut checked = 0;
    for py in (4..h - 4).step_by(5) {
        for px in (4..w - 4).step_by(5) {
            let (x, y) = (px as f64 + 0.5, py as f64 + 0.5);
            let ray = cam.generate_ray(x, y, [0.0; 2]);
            let Some(hit) = scene.intersect(&Ray {
                origin: ray.origin.as_vec3(),
                dir: ray.dir.as_vec3(),
                tnear: 0.0,
                tfar: f32::INFINITY,
            }) else {
                continue;
            };
            // Central differences over ±1 pixel (second-order accurate).
            let (Some(xp), Some(xm), Some(yp), Some(ym)) = (
                uv_at(x + 1.0, y),
                uv_at(x - 1.0, y),
                uv_at(x, y + 1.0),
                uv_at(x, y - 1.0),
            ) else {
                continue;
            };
            let mesh = scene.mesh(hit.geom_id).unwrap();
            let tri = mesh.indices[hit.prim_id as usize];
            let pos = tri.map(|i| mesh.positions[i as usize].as_dvec3());
            let uv = tri.map(|i| mesh.uvs.as_ref().unwrap()[i as usize].as_dvec2());
            let tangents = triangle_uv_tangents(pos, uv);
            assert!(tangents.is_some());
            let diff = surface_differentials(
                hit.position.as_dvec3(),
                hit.ng.as_dvec3().normalize(),
                &ray,
                tangents,
            );
            let fd_x = (xp - xm) * 0.5;
            let fd_y = (yp - ym) * 0.5;
            let scale = fd_x.length().max(fd_y.length());
            // f32 hit UVs: about 1e-7 absolute noise over a difference of ~1e-2.
            assert!(
                (diff.duv_dx - fd_x).length() < 0.02 * scale + 1e-5,
                "pixel ({px},{py}): du/dx {} vs {fd_x}",
                diff.duv_dx
            );
            assert!(
                (diff.duv_dy - fd_y).length() < 0.02 * scale + 1e-5,
                "pixel ({px},{py}): du/dy {} vs {fd_y}",
                diff.duv_dy
            );
            // Juv: texels per pixel, texel y counted downwards from v = 1.
            let j = texel_jacobian(&diff, DMat2::from_diagonal(texels * DVec2::new(1.0, -1.0)));
            assert!((j.x_axis.x - fd_x.x * texels.x).abs() < 0.02 * scale * texels.x + 1e-2);
            assert!((j.y_axis.y + fd_y.y * texels.y).abs() < 0.02 * scale * texels.y + 1e-2);
            checked += 1;
        }
    }
    assert!(checked > 40, "only {checked} pixels hit the plane");
}

/// The differentials are derivatives at the ray itself, also where the surface-per-pixel rate
/// changes fast: a plane seen at 55°–80° from its normal (the rows of
/// `tests/render_integrators.rs`'s glint plane). The auxiliary rays used to be a whole pixel
/// away, which measured `∂p/∂y` half a pixel towards the near side: 14 % short in the top
/// row here (29 % in the footprint's variance).
#[test]
fn differentials_are_derivatives_at_grazing_views() {
    let cam = Camera::new(DVec3::new(0.0, 1.2, 2.0), DVec3::ZERO, DVec3::Y, 30.0, 8, 8).unwrap();
    // The plane y = 0, hit in f64 (no f32 tracing noise in the reference).
    let on_plane = |x: f64, y: f64| {
        let r = cam.generate_ray(x, y, [0.0; 2]);
        r.origin + r.dir * (-r.origin.y / r.dir.y)
    };
    for py in 0..8 {
        let (x, y) = (2.5, py as f64 + 0.5);
        let ray = cam.generate_ray(x, y, [0.0; 2]);
        let tangents = Some((DVec3::X, DVec3::NEG_Z));
        let d = surface_differentials(on_plane(x, y), DVec3::Y, &ray, tangents);
        let e = 1e-4;
        let dpdx = (on_plane(x + e, y) - on_plane(x - e, y)) / (2.0 * e);
        let dpdy = (on_plane(x, y + e) - on_plane(x, y - e)) / (2.0 * e);
        for (got, want, what) in [(d.dpdx, dpdx, "∂p/∂x"), (d.dpdy, dpdy, "∂p/∂y")] {
            let err = (got - want).length() / want.length();
            assert!(err < 2e-3, "row {py}: {what} {got} vs {want} ({err:.1e})");
        }
        // u along +x, v along −z: the UV derivatives are the same vectors' components.
        assert!((d.duv_dy - DVec2::new(dpdy.x, -dpdy.z)).length() < 2e-3 * dpdy.length());
    }
}

/// A UV transform moves the footprint with the texels: the material's UV-to-texel Jacobian
/// is the derivative of its texel position (finite differences, for a flip, a 30° rotation
/// and an offset on a non-square map), and the footprint of an anisotropic pixel turns
/// with it: `Σ' = L Σ Lᵀ` has its long axis along `L` times the UV-space long axis.
#[test]
fn uv_transform_rotates_and_mirrors_the_footprint() {
    use glints::bsdf::{GlintConductor, Metal, UvTransform};
    use glints::integrators::footprint::{texel_footprint, SurfaceDifferentials};
    use glints::ndf::procedural::{generate, SurfaceKind};
    use glints::ndf::{Method, MethodOptions};
    let map = std::sync::Arc::new(generate(SurfaceKind::Bumps, 32, 16, 1));
    let mut g = GlintConductor::new(
        Metal::Silver.ior(),
        map,
        0.02,
        Method::Smooth,
        &MethodOptions::default(),
    )
    .unwrap();
    let (s, c) = 30f64.to_radians().sin_cos();
    let flip_rotate = DMat2::from_cols(DVec2::new(c, s), DVec2::new(-s, c))
        * DMat2::from_diagonal(DVec2::new(3.0, -3.0));
    g.uv_transform = UvTransform {
        linear: flip_rotate,
        offset: DVec2::new(0.25, 3.0),
    };
    let uv = DVec2::new(0.3, 0.6);
    let h = 1e-6;
    let j = g.uv_to_texel();
    for (k, step) in [DVec2::X, DVec2::Y].into_iter().enumerate() {
        let fd = (g.texel_position(uv + step * h) - g.texel_position(uv - step * h)) / (2.0 * h);
        assert!(
            (fd - j.col(k)).length() < 1e-6 * fd.length(),
            "{k}: {fd} vs {}",
            j.col(k)
        );
    }
    // A pixel 10× longer along v than along u.
    let diff = SurfaceDifferentials {
        dpdx: DVec3::X,
        dpdy: DVec3::Y,
        duv_dx: DVec2::new(0.001, 0.0),
        duv_dy: DVec2::new(0.0, 0.01),
    };
    let fp = texel_footprint(g.texel_position(uv), texel_jacobian(&diff, j), 0.5);
    assert_eq!(fp.center(), g.texel_position(uv));
    let cov = fp.cov();
    let expected = j * DMat2::from_diagonal(DVec2::new(1e-6, 1e-4) * 0.25) * j.transpose();
    assert!(
        (cov - expected)
            .to_cols_array()
            .iter()
            .all(|d| d.abs() < 1e-7),
        "{cov}"
    );
    // The long axis: L (0, 1) (the v direction), i.e. 30° + 90° turned and mirrored (the
    // non-square map stretches it: 77 : 1 here, 100 : 1 in UV).
    let axis = (j * DVec2::Y).normalize();
    let along = axis.dot(cov * axis);
    let across = axis.perp().dot(cov * axis.perp());
    assert!(along > 50.0 * across, "along {along}, across {across}");
    // Negative control: the untransformed material's long axis is texel y (25 : 1), which
    // the transformed one is not.
    g.uv_transform = UvTransform::IDENTITY;
    let plain = texel_footprint(DVec2::ZERO, texel_jacobian(&diff, g.uv_to_texel()), 0.5).cov();
    assert!(plain.y_axis.y > 20.0 * plain.x_axis.x && axis.dot(DVec2::Y).abs() < 0.9);
}

/// `film_projection` puts a film offset exactly where the camera ray through it meets the
/// hit's plane, and sees it along that ray: on the plane y = 0 (UV `(x/4 + ½, z/4 + ½)`,
/// 512² texels, rows from `v = 1`; its horizon at row 17.4) seen at grazing angles by a pinhole and a thin lens,
/// offsets up to 3σ (σ = 1 pixel) land within 1e-7 texels (plus 1e-10 of their distance
/// from the centre: near the horizon they land 10⁴ texels away) of the traced point, their
/// view directions within 1e-9 rad, and those whose ray passes above the horizon are the ones
/// it says miss the plane. Negative control: the footprint's first-order image
/// `c + Juv σ z` misses by more than 0.05 texel somewhere.
#[test]
fn film_offsets_land_where_their_rays_meet_the_plane() {
    use glints::integrators::footprint::film_projection;
    let (w, h) = (64, 48);
    let pinhole = Camera::new(
        DVec3::new(0.3, 0.6, 3.0),
        DVec3::new(0.0, 0.0, -3.0),
        DVec3::Y,
        40.0,
        w,
        h,
    )
    .unwrap();
    let lens = pinhole.with_thin_lens(0.05, 4.0).unwrap();
    let uv_of = |q: DVec3| DVec2::new(q.x / 4.0 + 0.5, q.z / 4.0 + 0.5);
    let uv_to_texel = DMat2::from_diagonal(DVec2::new(512.0, -512.0));
    let texel_of = |uv: DVec2| DVec2::new(512.0 * uv.x, 512.0 * (1.0 - uv.y));
    let on_plane = |o: DVec3, d: DVec3| o - d * (o.y / d.y);
    let tangents = Some((DVec3::new(4.0, 0.0, 0.0), DVec3::new(0.0, 0.0, 4.0)));
    let sigma = 1.0;
    let (mut checked, mut missed, mut first_order_miss) = (0, 0, 0.0f64);
    for cam in [pinhole, lens] {
        let lens_point = [0.3, 0.7];
        for (px, py) in [
            (5.5, 19.5),
            (32.5, 18.5),
            (60.5, 22.5),
            (20.5, 30.5),
            (40.5, 45.5),
        ] {
            let ray = cam.generate_ray(px, py, lens_point);
            let p = on_plane(ray.origin, ray.dir);
            let diff = surface_differentials(p, DVec3::Y, &ray, tangents);
            let juv = texel_jacobian(&diff, uv_to_texel);
            let film =
                film_projection(DVec3::Y, &ray, juv, [diff.dpdx, diff.dpdy], sigma, |v| v).unwrap();
            let c = texel_of(uv_of(p));
            for i in -3..=3 {
                for j in -3..=3 {
                    let z = DVec2::new(i as f64, j as f64);
                    let exact = cam.generate_ray(px + sigma * z.x, py + sigma * z.y, lens_point);
                    let depth = 1.0 + film.perspective.dot(z);
                    if exact.dir.y >= 0.0 {
                        assert!(
                            depth <= 0.0,
                            "({px}, {py}) {z}: the offset misses the plane, depth {depth}"
                        );
                        missed += 1;
                        continue;
                    }
                    let want = texel_of(uv_of(on_plane(exact.origin, exact.dir)));
                    let got = c + film.texels * z / depth;
                    assert!(
                        (got - want).length() < 1e-7 + 1e-10 * (want - c).length(),
                        "({px}, {py}) {z}: {got} vs {want}"
                    );
                    let view = film.view[0] + film.view[1] * z.x + film.view[2] * z.y;
                    // The sine (acos near 1 resolves only ~2e-8 rad).
                    let angle = view.normalize().cross(exact.dir).length();
                    assert!(angle < 1e-9, "({px}, {py}) {z}: view off by {angle}");
                    first_order_miss = first_order_miss.max((c + film.texels * z - want).length());
                    checked += 1;
                }
            }
        }
    }
    assert!(
        checked > 400 && missed > 0,
        "{checked} landed, {missed} missed"
    );
    assert!(first_order_miss > 0.05, "control: {first_order_miss}");
}
