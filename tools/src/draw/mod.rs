//! Figures, as PNG and SVG, from the observables and the logged trajectories.
//!
//! | module | owns |
//! |---|---|
//! | [`plot`] | the declarative plotting layer over plotters (panels of series, PNG and SVG alike) |
//! | [`figures`] | Figs. 2-11 and the picture of one splash |
//! | [`picture`] | `splash-tools picture` and the report's typical splash of each ensemble |
//! | [`paper`] | the paper's values the figures mark (held to `tools/claims.toml`) |

pub mod figures;
pub mod paper;
pub mod picture;
pub mod plot;
