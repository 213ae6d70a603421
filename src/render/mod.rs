//! The renderer: pixels, tiles and film around an integrator ([`crate::integrators`]).

pub mod film;
pub mod renderer;

pub use film::{Film, PixelWindow};
pub use renderer::{
    render, render_window, render_with_progress, Mode, RenderError, RenderSettings, RenderSummary,
};
