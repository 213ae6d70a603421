//! The renderer: pixels, tiles and film around an integrator ([`crate::integrators`]).

pub mod film;
pub mod integrator;

pub use film::Film;
pub use integrator::{
    render, render_with_progress, Mode, RenderError, RenderSettings, RenderSummary,
};
