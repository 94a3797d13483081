//! What a grain is doing: a leaf type below every part that keeps or reads it.

/// What a grain is doing.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Status {
    /// Integrated every step.
    Active = 0,
    /// Held fixed at rest; a fixed obstacle to its neighbours.
    Asleep = 1,
    /// Left the scene; takes part in nothing.
    Gone = 2,
}

impl Status {
    /// The status a snapshot byte names (see [`Status`]'s discriminants).
    pub(super) fn from_byte(b: u8) -> Option<Status> {
        match b {
            0 => Some(Status::Active),
            1 => Some(Status::Asleep),
            2 => Some(Status::Gone),
            _ => None,
        }
    }
}
