//! Which instruction set the passes run in (`chunks` dispatches), chosen once per world: x86-64-v3
//! (AVX2, FMA, BMI) where the CPU has it, else the portable baseline. The two
//! compilations do the same arithmetic in the same order (Rust never contracts
//! a * b + c into a fused multiply-add, and vector code keeps each lane's IEEE
//! operations), so a run gives the same bits on every x86-64 CPU; the wider
//! instructions only make the passes cheaper (`world::tests` checks the bits).

/// The compilation of the force passes a world runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Isa {
    /// The target's baseline (x86-64: SSE2).
    Baseline,
    /// x86-64-v3, the passes' `_v3` functions.
    V3,
}

impl Isa {
    /// The best compilation this CPU can run.
    pub(super) fn detect() -> Isa {
        if has_v3() {
            Isa::V3
        } else {
            Isa::Baseline
        }
    }
}

/// Whether the CPU has every feature of x86-64-v3 that `chunks::run_v3` enables.
fn has_v3() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
            && std::arch::is_x86_feature_detected!("bmi1")
            && std::arch::is_x86_feature_detected!("bmi2")
            && std::arch::is_x86_feature_detected!("lzcnt")
            && std::arch::is_x86_feature_detected!("popcnt")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}
