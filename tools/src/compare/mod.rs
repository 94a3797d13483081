//! `splash-tools compare`: impacts with the same seeds under two models or settings,
//! pair by pair.
//!
//! | module | owns |
//! |---|---|
//! | [`paired`] | `splash-tools compare A B`: two runs of the same impacts, pair by pair, with paired standard errors |
//! | [`settings`] | `splash-tools compare RUN --baseline NAME`: speed against error, the settings of one run paired with one of them |

pub mod paired;
pub mod settings;
