//! Which instruction set the force passes run in, chosen once per world: x86-64-v3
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

/// Defines `$v3`, the method `$plain` compiled for x86-64-v3: the one list of the
/// features [`Isa::V3`] stands for besides `has_v3`'s check, which must name the same.
macro_rules! compiled_for_v3 {
    ($(#[$m:meta])* unsafe fn $v3:ident(&self, $($a:ident: $t:ty),*) -> $r:ty = $plain:ident) => {
        $(#[$m])*
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx,avx2,fma,bmi1,bmi2,lzcnt,popcnt")]
        unsafe fn $v3(&self, $($a: $t),*) -> $r {
            self.$plain($($a),*)
        }
    };
}
pub(super) use compiled_for_v3;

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
