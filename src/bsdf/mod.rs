//! BRDFs: conductor and dielectric Fresnel, analytic microfacet terms, and the glint,
//! smooth, plastic and diffuse materials the renderer shades with, and their sampling.

pub mod fresnel;
pub mod material;
pub mod microfacet;
pub mod plastic;
pub mod sample;
pub mod table_cache;
pub mod turning;

pub use fresnel::{
    fresnel_conductor, fresnel_dielectric, fresnel_diffuse_reflectance, ComplexIor, Metal,
};
pub use material::{
    equivalent_alpha, roughness_gaussian, Bitangent, GlintConductor, Material, NdfLookup,
    ReflectedLobe, SmoothConductor, UvTransform,
};
pub use microfacet::{Distribution, LightSpread, Microfacet};
pub use plastic::{Coating, CoatingTables, Plastic};
pub use sample::{
    BsdfSample, FilmProjection, HostUniforms, Lobe, LobeSample, UniformSource, ALBEDO_POINTS,
    BRDF_SAMPLE_DIMENSIONS, MIN_LOBE_PROBABILITY,
};
pub use turning::PixelMotion;
