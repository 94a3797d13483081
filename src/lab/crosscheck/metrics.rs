//! The observables of one impact, the same function for either code's traces.

use super::{CrossSetup, Traces};
use glam::DVec3;
use serde::Serialize;
use std::collections::HashSet;

/// The observables of one impact from one code's traces (definitions in the module docs).
#[derive(Clone, Debug, Serialize)]
pub struct ImpactMetrics {
    pub first_contact_time: Option<f64>,
    pub rebound_time: Option<f64>,
    pub e_r: Option<f64>,
    /// Bed grains seen above z_th in at least one sample.
    pub n_ejected: usize,
    /// (time (s), total kinetic energy (J)) at every probe.
    pub ke: Vec<(f64, f64)>,
}

/// Computes [`ImpactMetrics`] from traces; the same function for both codes.
pub fn metrics(setup: &CrossSetup, t: &Traces) -> ImpactMetrics {
    let dt = setup.dt();
    let g = setup.params.gravity;
    let z_th = setup.z_th;
    let mut first_contact = None;
    let mut rebound = None;
    for w in t.incident.windows(2) {
        let ((s0, a), (s1, b)) = (w[0], w[1]);
        if s1 != s0 + 1 {
            continue;
        }
        let dv = DVec3::new(b[3] - a[3], b[4] - a[4], b[5] - a[5] + g * dt);
        if first_contact.is_none() && dv.length() > 1e-9 {
            first_contact = Some(s1);
        }
        if first_contact.is_some() && a[2] < z_th && b[2] >= z_th {
            // Free flight from the step's start: z0 + vz t - g t^2 / 2 = z_th.
            let (c, bb, aa) = (a[2] - z_th, a[5], -0.5 * g);
            let disc = (bb * bb - 4.0 * aa * c).max(0.0);
            let q = -0.5 * (bb + bb.signum() * disc.sqrt());
            let tc = [q / aa, c / q]
                .into_iter()
                .filter(|x| x.is_finite() && *x >= 0.0 && *x <= dt * (1.0 + 1e-9))
                .fold(f64::INFINITY, f64::min);
            let tc = if tc.is_finite() { tc } else { dt };
            let v = DVec3::new(a[3], a[4], a[5] - g * tc);
            rebound = Some(((s0 as f64) * dt + tc, v.length() / setup.speed));
            break;
        }
    }
    let ejected: HashSet<u64> = t
        .above
        .iter()
        .flat_map(|(_, ids)| ids.iter().copied())
        .collect();
    ImpactMetrics {
        first_contact_time: first_contact.map(|s| s as f64 * dt),
        rebound_time: rebound.map(|r| r.0),
        e_r: rebound.map(|r| r.1),
        n_ejected: ejected.len(),
        ke: t
            .probes
            .iter()
            .map(|&(s, ke, _)| (s as f64 * dt, ke))
            .collect(),
    }
}
