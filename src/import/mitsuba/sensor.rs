//! `<sensor>` (perspective, thin lens) with its `<film>`, `<rfilter>` and `<sampler>`.

use super::{Importer, Value};
use crate::limits::{check_film, MAX_FILTER_SIGMA, MAX_FOV_DEG};
use crate::scene::{CameraSpec, FilmSpec};
use glam::{DMat4, DVec3};
use roxmltree::Node;

/// Mitsuba's `far_clip` when not given, also its thin lens's focus distance.
const DEFAULT_FAR_CLIP: f64 = 1e4;

/// Mitsuba 3's `hdrfilm` size and `independent` sample count when not given.
const DEFAULT_FILM: (usize, usize) = (768, 576);
/// Mitsuba's default reconstruction filter: a Gaussian of standard deviation 0.5 px.
const DEFAULT_FILTER_SIGMA: f64 = 0.5;
const DEFAULT_SPP: u32 = 4;

impl<'a, 'i> Importer<'a, 'i, '_> {
    pub(super) fn sensor(&mut self, node: Node<'a, 'i>) -> Result<(CameraSpec, FilmSpec), String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        if kind != "perspective" && kind != "thinlens" {
            return Err(self.error(
                node,
                &format!("sensor '{kind}' is not supported (perspective, thinlens)"),
            ));
        }
        let (fov, fov_axis) = match (props.float(self, "fov")?, props.take("focal_length")) {
            (Some(_), Some(_)) => {
                return Err(self.error(node, "give either fov or focal_length, not both"))
            }
            (Some(fov), None) => (fov, props.string(self, "fov_axis")?.unwrap_or("x".into())),
            // Mitsuba's default lens is 50 mm; a focal length sets the diagonal field of
            // view of a 36 × 24 mm film, whatever fov_axis says.
            (None, focal_length) => {
                let mm = match focal_length.map(|e| (&e.value, e.node)) {
                    None => 50.0,
                    Some((Value::Str(f), n)) => f
                        .trim()
                        .strip_suffix("mm")
                        .and_then(|v| v.trim().parse::<f64>().ok())
                        .filter(|v| v.is_finite() && *v > 0.0)
                        .ok_or_else(|| {
                            self.error(n, &format!("focal_length '{f}' is not of the form <x>mm"))
                        })?,
                    Some((Value::Float(v), _)) if *v > 0.0 => *v,
                    Some((_, n)) => {
                        return Err(self.error(n, "focal_length must be a string like \"50mm\""))
                    }
                };
                let diagonal = (36f64.hypot(24.0) / (2.0 * mm)).atan().to_degrees() * 2.0;
                (diagonal, "diagonal".to_string())
            }
        };
        let to_world = props.transform("to_world").unwrap_or(DMat4::IDENTITY);
        let far_clip = props.float(self, "far_clip")?;
        let (aperture_radius, focus_distance) = if kind == "thinlens" {
            (
                props.float(self, "aperture_radius")?.unwrap_or(0.0),
                // Mitsuba's thin lens focuses at far_clip (1e4) unless told otherwise.
                props
                    .float(self, "focus_distance")?
                    .unwrap_or(far_clip.unwrap_or(DEFAULT_FAR_CLIP)),
            )
        } else {
            // No effect on a pinhole, in Mitsuba either.
            props.float(self, "focus_distance")?;
            (0.0, 1.0)
        };
        for n in ["near_clip", "far_clip"] {
            if let Some(e) = props.take(n) {
                self.warn(
                    e.node,
                    &format!(
                        "{n} is ignored: rays are not clipped (only geometry nearer than \
                         near_clip or farther than far_clip would show differently)"
                    ),
                )?;
            }
        }
        // No effect without moving geometry, in Mitsuba either.
        props.float(self, "shutter_open")?;
        props.float(self, "shutter_close")?;
        // A lens shift (perspective only; Mitsuba's thin lens has none).
        let shifts: &[&str] = if kind == "perspective" {
            &["principal_point_offset_x", "principal_point_offset_y"]
        } else {
            &[]
        };
        for &n in shifts {
            if let Some(v) = props.float(self, n)? {
                if v != 0.0 {
                    let e = props.node_of(n);
                    return Err(self.error(
                        e,
                        &format!("{n} is not supported: it shifts the image (only 0 is)"),
                    ));
                }
            }
        }
        if let Some(e) = props.take("srf") {
            return Err(self.error(
                e.node,
                "sensor response functions (srf) are not supported: they change the colours",
            ));
        }
        let mut width_height = DEFAULT_FILM;
        let mut filter_sigma = DEFAULT_FILTER_SIGMA;
        let mut spp = DEFAULT_SPP;
        for (c, used) in &props.children {
            let c = self.resolve(*c)?;
            match c.tag_name().name() {
                "film" => (width_height, filter_sigma) = self.film(c)?,
                "sampler" => spp = self.sampler(c)?,
                _ => continue,
            }
            used.set(true);
        }
        self.finish(&props)?;
        let (width, height) = width_height;
        let aspect = width as f64 / height as f64;
        if !(fov > 0.0 && fov < MAX_FOV_DEG) {
            return Err(self.error(node, &format!("fov must be in (0, 180) degrees, got {fov}")));
        }
        let tan_half = (fov.to_radians() / 2.0).tan();
        let vertical = match fov_axis.as_str() {
            "x" => tan_half / aspect,
            "y" => tan_half,
            "diagonal" => tan_half / (aspect * aspect + 1.0).sqrt(),
            "smaller" if aspect < 1.0 => tan_half / aspect,
            "larger" if aspect > 1.0 => tan_half / aspect,
            "smaller" | "larger" => tan_half,
            other => {
                return Err(self.error(
                    node,
                    &format!("fov_axis '{other}' is not one of x, y, diagonal, smaller, larger"),
                ))
            }
        };
        let position = to_world.transform_point3(DVec3::ZERO);
        let dir = to_world.transform_vector3(DVec3::Z).normalize_or_zero();
        let up = to_world.transform_vector3(DVec3::Y);
        let left = to_world.transform_vector3(DVec3::X);
        if up.cross(dir).dot(left) <= 0.0 {
            return Err(self.error(
                node,
                "to_world mirrors or flattens the camera frame; only rotations, translations \
                 and uniform scales are supported",
            ));
        }
        let camera = CameraSpec {
            position,
            look_at: position + dir,
            up,
            fov_deg: 2.0 * vertical.atan().to_degrees(),
            aperture_radius,
            focus_distance,
        };
        check_film(width, height, spp).map_err(|e| self.error(node, &e))?;
        camera
            .camera(width, height)
            .map_err(|e| self.error(node, &e))?;
        let film = FilmSpec {
            width,
            height,
            filter_sigma,
            spp,
            background: DVec3::ZERO,
        };
        Ok((camera, film))
    }

    fn film(&mut self, node: Node<'a, 'i>) -> Result<((usize, usize), f64), String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        if kind != "hdrfilm" {
            return Err(self.error(node, &format!("film '{kind}' is not supported (hdrfilm)")));
        }
        let side = |v: Option<i64>, default: usize| -> Result<usize, String> {
            match v {
                None => Ok(default),
                Some(v) if v > 0 => Ok(v as usize),
                Some(v) => Err(self.error(node, &format!("film sides must be positive, got {v}"))),
            }
        };
        let width = side(props.int(self, "width")?, DEFAULT_FILM.0)?;
        let height = side(props.int(self, "height")?, DEFAULT_FILM.1)?;
        // A crop window covering the whole film is no crop.
        for (n, whole) in [
            ("crop_offset_x", 0),
            ("crop_offset_y", 0),
            ("crop_width", width as i64),
            ("crop_height", height as i64),
        ] {
            if let Some(v) = props.int(self, n)? {
                if v != whole {
                    let e = props.node_of(n);
                    return Err(self.error(
                        e,
                        "crop windows are not supported: they change the image's extent \
                         (render the whole film, or use --crop X0,Y0,X1,Y1)",
                    ));
                }
            }
        }
        self.warn_ignored(
            &props,
            &[
                "pixel_format",
                "component_format",
                "file_format",
                "banner",
                "compensate",
            ],
            "the output is a linear RGB EXR (-o) and an sRGB PNG (--png)",
        )?;
        self.warn_unless(
            &props,
            "sample_border",
            true,
            "glints filters every pixel over the whole Gaussian, as Mitsuba's sample_border = \
             true does (border pixels differ slightly)",
        )?;
        let mut sigma = DEFAULT_FILTER_SIGMA;
        for (c, used) in &props.children {
            let c = self.resolve(*c)?;
            if c.has_tag_name("rfilter") {
                sigma = self.rfilter(c)?;
                used.set(true);
            }
        }
        self.finish(&props)?;
        Ok(((width, height), sigma))
    }

    /// The standard deviation (pixels) of our Gaussian pixel filter for a Mitsuba `rfilter`:
    /// `gaussian`'s own; for `box`, `tent` and `mitchell` the Gaussian of the same variance
    /// (a warning: the image differs only in how sharp its edges are); `catmullrom` and
    /// `lanczos` have no such Gaussian (their variance is 0) and are refused.
    fn rfilter(&mut self, node: Node<'a, 'i>) -> Result<f64, String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        let sigma = match kind.as_str() {
            "gaussian" => props.float(self, "stddev")?.unwrap_or(DEFAULT_FILTER_SIGMA),
            "box" => filter_variance(|_| 1.0, 0.5).sqrt(),
            "tent" => {
                let radius = props.float(self, "radius")?.unwrap_or(1.0);
                if !(radius > 0.0 && radius <= MAX_FILTER_SIGMA) {
                    return Err(
                        self.error(node, &format!("radius must be in (0, 1e3], got {radius}"))
                    );
                }
                filter_variance(|x| 1.0 - x / radius, radius).sqrt()
            }
            "mitchell" => {
                let b = props.float(self, "B")?.unwrap_or(1.0 / 3.0);
                let c = props.float(self, "C")?.unwrap_or(1.0 / 3.0);
                let variance = filter_variance(|x| mitchell_netravali(x, b, c), 2.0);
                if !(variance.is_finite() && variance > 1e-4) {
                    return Err(self.error(
                        node,
                        &format!("Mitchell–Netravali B = {b}, C = {c} has no Gaussian stand-in (variance {variance})"),
                    ));
                }
                variance.sqrt()
            }
            "catmullrom" | "lanczos" => {
                return Err(self.error(
                    node,
                    &format!(
                        "rfilter '{kind}' is not supported: it sharpens (variance 0), which no \
                         Gaussian pixel filter reproduces (gaussian, box, tent, mitchell are)"
                    ),
                ))
            }
            other => {
                return Err(self.error(
                    node,
                    &format!("rfilter '{other}' is not supported (gaussian, box, tent, mitchell)"),
                ))
            }
        };
        if !(sigma > 0.0 && sigma <= MAX_FILTER_SIGMA) {
            return Err(self.error(node, &format!("stddev must be in (0, 1e3], got {sigma}")));
        }
        if kind != "gaussian" {
            // Given once the integrator is known: glints_path replaces the filter.
            self.filter_warning = Some(self.error(
                node,
                &format!(
                    "rfilter '{kind}' is approximated by a Gaussian of the same variance, σ = \
                     {sigma:.4} px (edges differ slightly)"
                ),
            ));
        }
        self.finish(&props)?;
        Ok(sigma)
    }

    fn sampler(&mut self, node: Node<'a, 'i>) -> Result<u32, String> {
        let props = self.props(node)?;
        let kind = self.required(node, "type")?;
        match kind.as_str() {
            "independent" => {}
            "stratified" | "multijitter" | "orthogonal" | "ldsampler" => self.warn(
                node,
                &format!(
                    "sampler '{kind}' is replaced by independent samples of the same count \
                     (only the noise differs; Mitsuba may round the count)"
                ),
            )?,
            other => {
                return Err(self.error(
                    node,
                    &format!(
                        "sampler '{other}' is not supported (independent, stratified, \
                         multijitter, orthogonal, ldsampler)"
                    ),
                ))
            }
        }
        let spp = props
            .int(self, "sample_count")?
            .unwrap_or(DEFAULT_SPP as i64);
        self.warn_ignored(
            &props,
            &["seed", "jitter", "strength"],
            "they change the noise, not the converged image",
        )?;
        self.finish(&props)?;
        u32::try_from(spp)
            .map_err(|_| self.error(node, &format!("sample_count {spp} out of range")))
    }
}

/// The variance `∫ x² f / ∫ f` (pixels²) of a symmetric 1-D filter profile `f` on
/// `[−radius, radius]` (given for `x ≥ 0`), by Simpson's rule on 2000 intervals.
fn filter_variance(f: impl Fn(f64) -> f64, radius: f64) -> f64 {
    const N: usize = 2000;
    let h = radius / N as f64;
    let (mut mass, mut second) = (0.0, 0.0);
    for i in 0..=N {
        let weight = match i {
            0 | N => 1.0,
            _ if i % 2 == 1 => 4.0,
            _ => 2.0,
        };
        let x = i as f64 * h;
        mass += weight * f(x);
        second += weight * x * x * f(x);
    }
    second / mass
}

/// Mitchell and Netravali's cubic filter of parameters `b`, `c` at `x ≥ 0` (radius 2), as
/// Mitsuba evaluates it.
fn mitchell_netravali(x: f64, b: f64, c: f64) -> f64 {
    let (x2, x3) = (x * x, x * x * x);
    if x < 1.0 {
        ((12.0 - 9.0 * b - 6.0 * c) * x3 + (-18.0 + 12.0 * b + 6.0 * c) * x2 + (6.0 - 2.0 * b))
            / 6.0
    } else if x < 2.0 {
        ((-b - 6.0 * c) * x3
            + (6.0 * b + 30.0 * c) * x2
            + (-12.0 * b - 48.0 * c) * x
            + (8.0 * b + 24.0 * c))
            / 6.0
    } else {
        0.0
    }
}
