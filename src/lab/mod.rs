//! The lab: experiment harnesses that measure the engine but are not part of a sweep.
//! [`speed_vs_error`] pairs accelerated settings with the reference impact by impact,
//! [`crosscheck`] runs the same impact as LAMMPS, [`mod@bench`] times the kernel and
//! [`memory`] reads the process's peak resident memory.

pub mod bench;
pub mod crosscheck;
pub mod memory;
pub mod speed_vs_error;
