//! The errors of one impact: a launch outside its box, and a saved state that does not
//! belong to the impact asked for or is damaged.

/// Why an impact cannot start or cannot continue from a saved state.
#[derive(Debug, thiserror::Error)]
pub enum ImpactError {
    /// The start position can fall outside the box (see
    /// [`check_launch_fits`](super::check_launch_fits)).
    #[error(
        "V_I = {speed} m/s at theta_I = {angle_deg} deg starts up to {reach_cm:.1} cm from the \
         box centre, outside a {box_cm:.1} cm box (room {room_cm:.1} cm): use a larger box or \
         a steeper angle"
    )]
    LaunchOutsideBox {
        speed: f64,
        angle_deg: f64,
        reach_cm: f64,
        box_cm: f64,
        room_cm: f64,
    },
    /// The options at the head of a saved state are not JSON.
    #[error("saved options: {0}")]
    SavedOptions(#[from] serde_json::Error),
    #[error("saved options carry no impact_index")]
    NoImpactIndex,
    #[error("the saved impact has other options ({saved}), this one has {ours}")]
    OtherOptions { saved: String, ours: String },
    #[error("the saved impact's world has other parameters than its bed")]
    OtherParams,
    #[error("the saved impact has {saved} grains, bed and incident grain {expected}")]
    OtherGrainCount { saved: usize, expected: usize },
    #[error("observer arrays of lengths {lengths:?}, expected {expected}")]
    ArrayLengths {
        lengths: Vec<usize>,
        expected: usize,
    },
    #[error("a saved frame's arrays differ in length")]
    FrameLengths,
    /// The state file's payload does not decode.
    #[error(transparent)]
    Payload(#[from] crate::store::CodecError),
    /// The world in the state does not decode.
    #[error(transparent)]
    World(#[from] crate::world::SnapshotError),
}

/// Refuses per-grain arrays of a saved state whose lengths are not the impact's grain
/// count.
pub(crate) fn check_lengths(lengths: &[usize], expected: usize) -> Result<(), ImpactError> {
    if lengths.iter().any(|&l| l != expected) {
        return Err(ImpactError::ArrayLengths {
            lengths: lengths.to_vec(),
            expected,
        });
    }
    Ok(())
}
