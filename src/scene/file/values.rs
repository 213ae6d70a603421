//! The value forms several sections share: a number or a triple, a number or a pair.

use glam::DVec3;
use serde::Deserialize;

/// A number or an `[x, y, z]` triple.
#[derive(Deserialize, Clone, Copy)]
#[serde(untagged)]
pub(super) enum Vec3OrScalar {
    Scalar(f64),
    Vec([f64; 3]),
}

impl Vec3OrScalar {
    pub fn vec(self) -> DVec3 {
        match self {
            Vec3OrScalar::Scalar(s) => DVec3::splat(s),
            Vec3OrScalar::Vec(v) => DVec3::from_array(v),
        }
    }
}

/// A number or a `[u, v]` pair.
#[derive(Deserialize, Clone, Copy)]
#[serde(untagged)]
pub(super) enum Vec2OrScalar {
    Scalar(f64),
    Vec([f64; 2]),
}

pub(super) fn default_one() -> f64 {
    1.0
}
