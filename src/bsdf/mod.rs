//! BRDFs: conductor Fresnel, analytic microfacet terms, and the glint, smooth and diffuse
//! materials the renderer shades with, and their sampling.

pub mod fresnel;
pub mod material;
pub mod microfacet;
pub mod sample;

pub use fresnel::{fresnel_conductor, ComplexIor, Metal};
pub use material::{
    equivalent_alpha, roughness_gaussian, GlintConductor, LightSpread, Material, NdfLookup,
    SmoothConductor,
};
pub use microfacet::{erf_inv, Distribution, Microfacet};
pub use sample::{
    BsdfSample, HostUniforms, Lobe, UniformSource, ALBEDO_POINTS, BRDF_SAMPLE_DIMENSIONS,
    MIN_LOBE_PROBABILITY,
};
