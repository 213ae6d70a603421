//! P-NDF methods by name: the one registry the renderer, the C API and the benchmarks use.

use super::evaluator::PndfEvaluator;
use crate::ndf::auto::{AutoEvaluator, InvalidTolerance, DEFAULT_TOLERANCE};
use crate::ndf::exact::ExactEvaluator;
use crate::ndf::kernel::PndfConfig;
use crate::ndf::lod::{LodEvaluator, DEFAULT_LOD_THRESHOLD};
use crate::ndf::normal_map::NormalMap;
use crate::ndf::prefiltered::PrefilteredEvaluator;
use crate::ndf::reference::ReferenceEvaluator;
use crate::ndf::smooth::SmoothEvaluator;
use crate::ndf::wu25::{Wu25Evaluator, DEFAULT_LOD_THRESHOLD as WU25_LOD_THRESHOLD};
use crate::ndf::yan14::Yan14Evaluator;
use crate::ndf::yan16::{Yan16Evaluator, DEFAULT_RATE};
use std::fmt;
use std::str::FromStr;
use std::sync::Arc;

/// A P-NDF method (docs/design.md §6).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Method {
    /// Monte Carlo over the footprint: the ground truth, slow.
    Reference,
    /// Triangles + Owen's T + pruning: the accurate one.
    Exact,
    /// The exact method's structure with Yan 2014's piecewise-quadratic `erf`: the
    /// published baseline.
    Yan14,
    /// One anisotropic Gaussian lobe from the footprint's normal moments: the cheapest.
    Smooth,
    /// Per query, `smooth` where its error bound is under the tolerance, else `exact` within
    /// the tolerance.
    Auto,
    /// `exact` with least-squares linear patches for nodes whose residual, weighted by their
    /// share of the footprint, is under a threshold (level of detail).
    Lod,
    /// Yan et al. 2016's position-normal Gaussian elements (a peer's method, for comparison).
    Yan16,
    /// Wu et al. 2025's position-normal manifold without intrinsic roughness (a peer's
    /// method, for comparison).
    Wu25,
    /// Position × normal Gaussian lobes of a pyramid over the map, at the level matching
    /// the footprint (footprints whose minor deviation is under 16 texels: `exact` within the
    /// tolerance). Accurate where the lobes are narrow against `σr`; `auto` answers from it
    /// with the prefilter on ([`MethodOptions::prefilter`]).
    Prefiltered,
}

impl Method {
    /// Every method, in the order tables list them.
    pub const ALL: [Method; 9] = [
        Method::Reference,
        Method::Exact,
        Method::Yan14,
        Method::Smooth,
        Method::Auto,
        Method::Lod,
        Method::Yan16,
        Method::Wu25,
        Method::Prefiltered,
    ];

    /// The name used on the command line and in scene files.
    pub fn name(self) -> &'static str {
        match self {
            Method::Reference => "reference",
            Method::Exact => "exact",
            Method::Yan14 => "yan14",
            Method::Smooth => "smooth",
            Method::Auto => "auto",
            Method::Lod => "lod",
            Method::Yan16 => "yan16",
            Method::Wu25 => "wu25",
            Method::Prefiltered => "prefiltered",
        }
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Method::ALL.iter().map(|m| m.name()).collect();
                format!(
                    "unknown P-NDF method '{s}' (available: {})",
                    names.join(", ")
                )
            })
    }
}

/// Everything a method may need besides the map.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MethodOptions {
    /// Mesh subdivision and pruning cut-offs (triangle methods and the reference's mesh).
    pub config: PndfConfig,
    /// Footprint samples per query of the reference.
    pub reference_samples: usize,
    /// Seed of the reference.
    pub seed: u64,
    /// Error tolerance of `auto` and `prefiltered`, relative to the footprint's peak `D`.
    pub tolerance: f64,
    /// Threshold `θ` of `lod` (see [`crate::ndf::lod`]).
    pub lod_threshold: f64,
    /// Elements per texel side of `yan16` (see [`crate::ndf::yan16`]); default 4.
    pub yan16_rate: u32,
    /// Whether `wu25` convolves its manifold density with `G_r` (see [`crate::ndf::wu25`]);
    /// default false (the paper's `σr → 0`).
    pub wu25_roughness: bool,
    /// Cluster threshold `θ` of `wu25` (see [`crate::ndf::wu25`]); 0 = no level of detail.
    pub wu25_lod_threshold: f64,
    /// Whether `auto` also answers footprints of at least 16 texels from the prefiltered
    /// pyramid, where its estimate allows ([`PrefilteredEvaluator::for_auto`]); default
    /// false: building the pyramid costs more than a few queries over a region save.
    pub prefilter: bool,
}

impl Default for MethodOptions {
    fn default() -> Self {
        MethodOptions {
            config: PndfConfig::default(),
            reference_samples: 1_000_000,
            seed: 1,
            tolerance: DEFAULT_TOLERANCE,
            lod_threshold: DEFAULT_LOD_THRESHOLD,
            yan16_rate: DEFAULT_RATE,
            wu25_roughness: false,
            wu25_lod_threshold: WU25_LOD_THRESHOLD,
            prefilter: false,
        }
    }
}

/// Builds `method`'s evaluator over `map` (precomputation included).
pub fn build(
    method: Method,
    map: Arc<NormalMap>,
    options: &MethodOptions,
) -> Result<Arc<dyn PndfEvaluator>, String> {
    let subdiv_error = |e: crate::ndf::mesh::SubdivisionError| e.to_string();
    Ok(match method {
        Method::Reference => Arc::new(
            ReferenceEvaluator::new(
                map,
                options.config.subdiv,
                options.reference_samples,
                options.seed,
            )
            .map_err(subdiv_error)?,
        ),
        Method::Exact => Arc::new(ExactEvaluator::new(map, options.config).map_err(subdiv_error)?),
        Method::Yan14 => Arc::new(Yan14Evaluator::new(map, options.config).map_err(subdiv_error)?),
        Method::Smooth => Arc::new(SmoothEvaluator::new(map)),
        Method::Auto => Arc::new(
            AutoEvaluator::standard(map, options.config, options.tolerance, options.prefilter)
                .map_err(|e| e.to_string())?,
        ),
        Method::Prefiltered => {
            if !(options.tolerance > 0.0 && options.tolerance < 1.0) {
                return Err(InvalidTolerance(options.tolerance).to_string());
            }
            Arc::new(
                PrefilteredEvaluator::new(map, options.config, options.tolerance)
                    .map_err(subdiv_error)?,
            )
        }
        Method::Lod => Arc::new(
            LodEvaluator::new(map, options.config, options.lod_threshold)
                .map_err(|e| e.to_string())?,
        ),
        Method::Yan16 => {
            Arc::new(Yan16Evaluator::new(map, options.yan16_rate).map_err(|e| e.to_string())?)
        }
        Method::Wu25 => Arc::new(
            Wu25Evaluator::new(map, options.config, options.wu25_roughness)
                .map_err(subdiv_error)?
                .with_lod(options.wu25_lod_threshold)
                .map_err(|e| e.to_string())?,
        ),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ndf::{Footprint, PndfQuery};
    use glam::DVec2;

    #[test]
    fn names_round_trip_and_unknown_names_are_listed() {
        for m in Method::ALL {
            assert_eq!(m.name().parse::<Method>(), Ok(m));
        }
        let err = "exakt".parse::<Method>().unwrap_err();
        assert!(
            err.contains("exakt")
                && err.contains("exact, yan14, smooth, auto, lod, yan16, wu25, prefiltered"),
            "{err}"
        );
    }

    #[test]
    fn every_method_builds_and_agrees_on_a_constant_map() {
        let map =
            Arc::new(NormalMap::from_fn(4, 4, Default::default(), |_, _| [0.0, 0.0, 1.0]).unwrap());
        let q = PndfQuery {
            footprint: Footprint::isotropic(DVec2::new(1.0, 2.0), 1.5).unwrap(),
            sigma_r: 0.1,
            s: DVec2::new(0.05, 0.0),
        };
        let want = (-0.125f64).exp() / (std::f64::consts::TAU * 0.01);
        for m in Method::ALL {
            let ev = build(m, map.clone(), &MethodOptions::default()).unwrap();
            assert_eq!(ev.name(), m.name());
            let got = ev.eval(&q);
            if m == Method::Wu25 {
                // No roughness: the constant map's P-NDF is a delta, which wu25 drops
                // (its documented failure, tests/ndf_peers.rs).
                assert_eq!(got, 0.0);
                continue;
            }
            // yan14's approximate erf is good to about 1e-2 (docs/design.md §6.4: the baseline).
            // yan16's ±3σ footprint box drops up to 1 − erf(3/√2)² = 0.54 % of the mass.
            // prefiltered answers this small footprint by exact within its tolerance, whose
            // κ = 3.48 region drops up to 4 Q(3.48) = 1e-3 of the mass.
            let tol = match m {
                Method::Yan14 => 2e-2,
                Method::Yan16 => 5.4e-3,
                Method::Prefiltered => 1e-3,
                _ => 1e-6,
            };
            assert!((got / want - 1.0).abs() < tol, "{m}: {got} vs {want}");
        }
    }
}
