//! The trait of every part of an impact in progress that keeps state between steps: a
//! leaf below the parts and the state file (`state`) that orders them.

use super::ImpactError;
use crate::store::{Decoder, Encoder};

/// A part of an impact in progress that keeps state between steps, in the state file.
pub(crate) trait Saved {
    /// Appends the part's state.
    fn save(&self, e: &mut Encoder);
    /// Reads back what [`Saved::save`] wrote, for an impact of `grains` grains.
    fn restore(&mut self, d: &mut Decoder, grains: usize) -> Result<(), ImpactError>;
}
