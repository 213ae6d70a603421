//! The renderer: pixels, tiles and film around an integrator ([`crate::integrators`]).

pub mod film;
pub mod integrator;

pub use film::{Film, PixelWindow};
pub use integrator::{
    render, render_window, render_with_progress, Mode, RenderError, RenderSettings, RenderSummary,
};
