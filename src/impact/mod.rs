//! One impact: launch, ejection and rebound detection, trajectory recording, stop rule.

pub mod record;
