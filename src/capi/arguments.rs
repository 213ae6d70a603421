//! Reading and checking what C callers pass, shared by every object: directions, positions
//! and RGB values, the argument or field a failure's message names, and batches checked
//! whole before any is answered.

use super::error::{nums, Failure};
use super::handle::borrow;
use crate::limits::{within_coord_bound, MAX_COORD, MAX_RADIANCE};
use glam::DVec3;

/// Prefixes a failure's message with the argument it is about.
pub(super) fn within(argument: &str) -> impl Fn(Failure) -> Failure + '_ {
    move |f| Failure::new(f.code, format!("{argument}: {}", f.message))
}

/// Prefixes a failure's message (about a field) with the struct it is in, e.g. `desc->`.
pub(super) fn member(prefix: &str) -> impl Fn(Failure) -> Failure + '_ {
    move |f| Failure::new(f.code, format!("{prefix}{}", f.message))
}

/// Answers a batch all or nothing: `check`s every query (the first failure is returned and
/// no output written), then checks each again and `answer`s it into its output, in order.
/// Checking twice keeps a batch allocation-free.
pub(super) fn answer_batch<Q, C, O>(
    queries: &[Q],
    outputs: impl IntoIterator<Item = O>,
    check: impl Fn(usize, &Q) -> Result<C, Failure>,
    mut answer: impl FnMut(C, O),
) -> Result<(), Failure> {
    for (i, q) in queries.iter().enumerate() {
        check(i, q)?;
    }
    for (i, (q, o)) in queries.iter().zip(outputs).enumerate() {
        answer(check(i, q)?, o);
    }
    Ok(())
}

/// The direction `v` normalised; it must be finite and nonzero.
pub(super) fn unit(v: &[f64; 3]) -> Result<DVec3, Failure> {
    unit_vector(DVec3::from_array(*v))
        .ok_or_else(|| Failure::invalid(format!("{} must be finite and nonzero", nums(v))))
}

/// `d` scaled to length 1, for any finite nonzero length (even 1e-300 or 1e300, whose
/// squared length under- or overflows): divided by its largest component first.
pub(super) fn unit_vector(d: DVec3) -> Option<DVec3> {
    let m = d.abs().max_element();
    if !(d.is_finite() && m > 0.0) {
        return None;
    }
    Some((d / m).normalize())
}

/// `v` (named `name`) if every entry is finite, ≥ 0 and ≤ [`GLINTS_MAX_RADIANCE`].
pub(super) fn radiance(v: [f64; 3], name: &str) -> Result<DVec3, Failure> {
    if v.iter()
        .all(|x| x.is_finite() && (0.0..=MAX_RADIANCE).contains(x))
    {
        Ok(DVec3::from_array(v))
    } else {
        Err(Failure::invalid(format!(
            "{name} = {} must be finite, ≥ 0 and ≤ {MAX_RADIANCE:e}",
            nums(&v)
        )))
    }
}

/// The RGB triple `v` if every entry is finite, ≥ 0 and ≤ `GLINTS_MAX_RADIANCE` (so
/// products with light values stay representable). Messages name the field.
pub(super) fn albedo(v: [f64; 3], name: &str) -> Result<DVec3, Failure> {
    radiance(v, name)
}

/// The 3 doubles at `v` (named `argument`), all finite.
///
/// # Safety
/// `v` is null or readable for 3 doubles.
pub(super) unsafe fn vec3(v: *const f64, argument: &str) -> Result<DVec3, Failure> {
    // SAFETY: the caller's contract.
    let a = *unsafe { borrow(v.cast::<[f64; 3]>(), argument) }?;
    if a.iter().all(|x| x.is_finite()) {
        Ok(DVec3::from_array(a))
    } else {
        Err(Failure::invalid(format!(
            "`{argument}` = {a:?} is not finite"
        )))
    }
}

/// The 3 doubles at `v` (named `argument`), a position: finite and within
/// ±[`GLINTS_MAX_COORD`].
///
/// # Safety
/// As for [`vec3`].
pub(super) unsafe fn point(v: *const f64, argument: &str) -> Result<DVec3, Failure> {
    // SAFETY: the caller's contract.
    let p = unsafe { vec3(v, argument) }?;
    if within_coord_bound(p) {
        Ok(p)
    } else {
        Err(Failure::invalid(format!(
            "`{argument}` = {} is outside ±{MAX_COORD:e}",
            nums(&p.to_array())
        )))
    }
}

/// The 3 doubles at `v`, finite, ≥ 0 and ≤ [`GLINTS_MAX_RADIANCE`] (a light's power).
///
/// # Safety
/// As for [`vec3`].
pub(super) unsafe fn power(v: *const f64, argument: &str) -> Result<DVec3, Failure> {
    // SAFETY: the caller's contract.
    let p = *unsafe { borrow(v.cast::<[f64; 3]>(), argument) }?;
    radiance(p, &format!("`{argument}`"))
}
