//! One impact as the tools see it: its ejecta, timing groups and energies, computed from
//! a logged [`ImpactRecord`] alone.
//!
//! Groups come from [`splash_format::record::timing_groups`] (thirds of the ejection period from
//! the first contact to the last ejection, paper Sect. 3.3), the same function the
//! runner's end table uses. Energies are given two ways (`docs/model.md`):
//! - **paper**: E_E = m n mean(|V_E|)^2 / 2, the mean speed squared (paper, Sect. 3.5,
//!   the definition under Fig. 10);
//! - **exact**: the sum of m |V_E|^2 / 2 over the grains.

use glam::DVec3;
use serde::Serialize;
use splash_format::record::{Crossing, ImpactRecord, StopRule, TrajectoryFrame};

use crate::read::job::Physics;

/// Ejection angle theta_E = arccos(|V_xy| / |V|) (paper, Eq. 6), in degrees.
pub fn ejection_angle_deg(v: [f64; 3]) -> f64 {
    let v = DVec3::from(v);
    let len = v.length();
    if len == 0.0 {
        return 0.0;
    }
    (v.truncate().length() / len).min(1.0).acos().to_degrees()
}

/// Ejecta that cross z_th farther than this from the collision point (horizontally, m)
/// are counted apart ([`ImpactAnalysis::ejected_far`]). A splash's own ejecta cross
/// within it: on the 32k RP bed at most 0.2 % cross beyond, in every ensemble of the
/// paper's sweep, while on the FCC bed the impact's wave lifts grains at the box's edges
/// (the collision is within 3 d of the centre of the 35 cm box, so 12.5 cm from it is
/// 2 to 8 cm from the nearest wall).
pub const FAR_FROM_COLLISION_M: f64 = 0.125;

/// One ejected grain.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ejecta {
    pub grain: u32,
    /// Crossing time, s since launch.
    pub time_s: f64,
    pub position_m: [f64; 3],
    /// Horizontal distance of the crossing from the collision point (m).
    pub from_collision_m: f64,
    pub velocity_m_s: [f64; 3],
    pub speed_m_s: f64,
    pub theta_e_deg: f64,
    /// 1, 2 or 3 (G1, G2, G3).
    pub group: u8,
}

/// The ejecta of one timing group of one impact.
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct GroupSummary {
    pub count: usize,
    pub theta_e_mean_deg: Option<f64>,
    /// Means of the velocity components (signed) and of their magnitudes (m/s).
    pub v_mean_m_s: Option<[f64; 3]>,
    pub v_abs_mean_m_s: Option<[f64; 3]>,
    pub speed_mean_m_s: Option<f64>,
    /// m n mean(|V_E|)^2 / 2 (J): the paper's definition.
    pub energy_paper_j: f64,
    /// sum m |V_E|^2 / 2 (J).
    pub energy_exact_j: f64,
    /// energy_paper_j over the sum of the three groups' energy_paper_j (E_R^alpha).
    pub energy_share: Option<f64>,
    /// Same with the exact sums.
    pub energy_share_exact: Option<f64>,
}

/// Everything the tools compute from one impact's record.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct ImpactAnalysis {
    pub bed: String,
    pub speed_m_s: f64,
    pub angle_deg: f64,
    pub impact_index: u32,
    pub seed: u64,
    /// Mean surface height around the contact point (m) and the ejection height used.
    pub surface_m: f64,
    pub z_th_m: f64,
    pub impact_time_s: Option<f64>,
    /// |V_R| / V_I; `None` when the incident grain stayed trapped.
    pub e_r: Option<f64>,
    pub rebound: Option<Crossing>,
    pub ejecta: Vec<Ejecta>,
    /// From the first contact to the last ejection (s); `None` without ejecta.
    pub ejection_period_s: Option<[f64; 2]>,
    pub groups: [GroupSummary; 3],
    /// Ejecta that crossed z_th more than [`FAR_FROM_COLLISION_M`] from the collision.
    pub ejected_far: usize,
    /// The timing groups of the other ejecta alone, their period ending at the last of
    /// them: the groups as they would be without the box's edges.
    #[serde(skip)]
    pub groups_near: [GroupSummary; 3],
    /// Sums over all ejecta (J).
    pub energy_paper_j: f64,
    pub energy_exact_j: f64,
    /// The ejecta's rotational energy (J), where the trajectories log spins (the
    /// friction option; see `rotation`).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub energy_rotational_j: Option<f64>,
    /// When the incident grain landed again after its rebound (s since launch), from
    /// the trajectories ([`crate::analyse::landing`]); `None` when it did not inside the record,
    /// or the analysis had no trajectories.
    pub incident_lands_again_s: Option<f64>,
    pub theta_e_mean_deg: Option<f64>,
    pub stop_rule: StopRule,
    pub end_time_s: f64,
    pub steps: u64,
    pub grains_left: u32,
}

fn mean3(v: &[[f64; 3]]) -> Option<[f64; 3]> {
    if v.is_empty() {
        return None;
    }
    let n = v.len() as f64;
    let mut s = [0.0; 3];
    for x in v {
        for k in 0..3 {
            s[k] += x[k];
        }
    }
    Some(s.map(|c| c / n))
}

/// Summary of a set of ejecta velocities; the paper energy uses the set's own count
/// and mean speed.
pub fn summarize_group(velocities: &[[f64; 3]], mass: f64) -> GroupSummary {
    let n = velocities.len();
    if n == 0 {
        return GroupSummary::default();
    }
    let speeds: Vec<f64> = velocities
        .iter()
        .map(|v| DVec3::from(*v).length())
        .collect();
    let mean_speed = speeds.iter().sum::<f64>() / n as f64;
    let abs: Vec<[f64; 3]> = velocities.iter().map(|v| v.map(f64::abs)).collect();
    GroupSummary {
        count: n,
        theta_e_mean_deg: Some(
            velocities
                .iter()
                .map(|v| ejection_angle_deg(*v))
                .sum::<f64>()
                / n as f64,
        ),
        v_mean_m_s: mean3(velocities),
        v_abs_mean_m_s: mean3(&abs),
        speed_mean_m_s: Some(mean_speed),
        energy_paper_j: 0.5 * mass * n as f64 * mean_speed * mean_speed,
        energy_exact_j: speeds.iter().map(|s| 0.5 * mass * s * s).sum(),
        energy_share: None,
        energy_share_exact: None,
    }
}

/// Fills in the shares E_R^alpha = E^alpha / sum_beta E^beta (paper, Sect. 3.5).
pub fn set_shares(groups: &mut [GroupSummary; 3]) {
    let tp: f64 = groups.iter().map(|g| g.energy_paper_j).sum();
    let te: f64 = groups.iter().map(|g| g.energy_exact_j).sum();
    for g in groups.iter_mut() {
        g.energy_share = (tp > 0.0).then(|| g.energy_paper_j / tp);
        g.energy_share_exact = (te > 0.0).then(|| g.energy_exact_j / te);
    }
}

/// The summaries of the three timing groups of `record`'s ejections, `groups[i]` the
/// group (0, 1, 2) of ejection `i`, with their energy shares.
fn group_summaries(record: &ImpactRecord, groups: &[usize], mass: f64) -> [GroupSummary; 3] {
    let mut out: [GroupSummary; 3] = Default::default();
    for (k, g) in out.iter_mut().enumerate() {
        let v: Vec<[f64; 3]> = record
            .ejections
            .iter()
            .zip(groups)
            .filter(|(_, &i)| i == k)
            .map(|(c, _)| c.velocity)
            .collect();
        *g = summarize_group(&v, mass);
    }
    set_shares(&mut out);
    out
}

/// The horizontal distance of crossing `c` from the collision point `at` (m).
fn from_collision(c: &Crossing, at: [f64; 2]) -> f64 {
    (c.position[0] - at[0]).hypot(c.position[1] - at[1])
}

/// Analyses one impact record with the grain mass `mass` (kg).
pub fn analyze(record: &ImpactRecord, mass: f64) -> ImpactAnalysis {
    let s = &record.setup;
    let groups_idx = splash_format::record::timing_groups(record);
    let ejecta: Vec<Ejecta> = record
        .ejections
        .iter()
        .zip(&groups_idx)
        .map(|(c, &g)| Ejecta {
            grain: c.grain,
            time_s: c.time,
            position_m: c.position,
            from_collision_m: from_collision(c, s.collision_point),
            velocity_m_s: c.velocity,
            speed_m_s: DVec3::from(c.velocity).length(),
            theta_e_deg: ejection_angle_deg(c.velocity),
            group: g as u8 + 1,
        })
        .collect();
    let groups = group_summaries(record, &groups_idx, mass);
    let mut near = record.clone();
    near.ejections
        .retain(|c| from_collision(c, s.collision_point) <= FAR_FROM_COLLISION_M);
    let ejected_far = record.ejections.len() - near.ejections.len();
    let groups_near = group_summaries(&near, &splash_format::record::timing_groups(&near), mass);
    let all: Vec<[f64; 3]> = ejecta.iter().map(|e| e.velocity_m_s).collect();
    let whole = summarize_group(&all, mass);
    let t0 = record.impact_time.unwrap_or(0.0);
    ImpactAnalysis {
        bed: s.bed.clone(),
        speed_m_s: s.speed,
        angle_deg: s.angle_deg,
        impact_index: s.impact_index,
        seed: s.seed,
        surface_m: s.surface,
        z_th_m: s.z_th,
        impact_time_s: record.impact_time,
        e_r: record
            .rebound
            .map(|r| DVec3::from(r.velocity).length() / s.speed),
        rebound: record.rebound,
        ejection_period_s: ejecta
            .iter()
            .map(|e| e.time_s)
            .reduce(f64::max)
            .map(|t1| [t0, t1]),
        groups,
        ejected_far,
        groups_near,
        energy_paper_j: whole.energy_paper_j,
        energy_exact_j: whole.energy_exact_j,
        energy_rotational_j: None,
        incident_lands_again_s: None,
        theta_e_mean_deg: whole.theta_e_mean_deg,
        ejecta,
        stop_rule: record.stop_rule,
        end_time_s: record.end_time,
        steps: record.steps,
        grains_left: record.grains_left,
    }
}

/// [`analyze`], with what only the trajectories `frames` tell: the ejecta's rotational
/// energy and the incident grain's second landing.
pub fn analyze_logged(
    record: &ImpactRecord,
    frames: &[TrajectoryFrame],
    p: &Physics,
) -> ImpactAnalysis {
    let mut a = analyze(record, p.mass_kg);
    let r = p.radius_m;
    let inertia = 0.4 * p.mass_kg * r * r;
    a.energy_rotational_j =
        crate::analyse::rotation::ejected_rotational_energy(record, frames, inertia);
    a.incident_lands_again_s = crate::analyse::landing::incident_lands_again(record, frames, p);
    a
}

#[cfg(test)]
pub(crate) mod tests_support {
    use splash_format::record::{Crossing, ImpactRecord, ImpactSetup, StopRule};

    fn crossing(grain: u32, time: f64, v: [f64; 3]) -> Crossing {
        Crossing {
            grain,
            time,
            position: [0.0, 0.0, 0.1],
            velocity: v,
        }
    }

    /// A hand-made impact: contact at t = 1 ms, ejections at 1.5, 2, 4, 6.9 and 7 ms, so
    /// the period is [1, 7] ms and its thirds end at 3 and 5 ms: G1 = {1.5, 2},
    /// G2 = {4}, G3 = {6.9, 7}.
    pub fn hand_made() -> ImpactRecord {
        ImpactRecord {
            setup: ImpactSetup {
                bed: "rp".into(),
                speed: 10.0,
                angle_deg: 90.0,
                impact_index: 0,
                seed: 1,
                collision_point: [0.0, 0.0],
                z_b: 0.1,
                z_th: 0.11,
                surface: 0.1,
                capture_height: 0.105,
                t_c: 1e-3,
                start_position: [0.0, 0.0, 0.11],
                start_velocity: [0.0, 0.0, -10.0],
                incident_grain: 99,
            },
            impact_time: Some(1e-3),
            rebound: Some(crossing(99, 2e-3, [0.0, 3.0, 4.0])),
            ejections: vec![
                crossing(1, 1.5e-3, [0.0, 0.0, 2.0]),
                crossing(2, 2e-3, [0.0, 0.0, 4.0]),
                crossing(3, 4e-3, [1.0, 0.0, 0.0]),
                crossing(4, 6.9e-3, [0.0, 1.0, 1.0]),
                crossing(5, 7e-3, [0.0, -1.0, 1.0]),
            ],
            stop_rule: StopRule::Settled,
            end_time: 8e-3,
            steps: 100,
            mean_active_grains: 10.0,
            grains_left: 0,
            run_on: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::tests_support::hand_made;
    use super::*;

    #[test]
    fn hand_made_groups_and_energies() {
        let m = 1e-4;
        let a = analyze(&hand_made(), m);
        // e_R = |(0, 3, 4)| / 10 = 0.5.
        assert_eq!(a.e_r, Some(0.5));
        let groups: Vec<u8> = a.ejecta.iter().map(|e| e.group).collect();
        assert_eq!(groups, vec![1, 1, 2, 3, 3]);
        assert_eq!(a.ejection_period_s, Some([1e-3, 7e-3]));
        let [g1, g2, g3] = &a.groups;
        assert_eq!((g1.count, g2.count, g3.count), (2, 1, 2));
        // G1: speeds 2 and 4: paper 0.5 m 2 3^2 = 9 m; exact 0.5 m (4 + 16) = 10 m.
        let tol = 1e-18; // about ten ulps of these 1e-3 J values (an ulp is 1.1e-19 J)
        assert!((g1.energy_paper_j - 9.0 * m).abs() < tol);
        assert!((g1.energy_exact_j - 10.0 * m).abs() < tol);
        // G2: speed 1: both 0.5 m.
        assert!((g2.energy_paper_j - 0.5 * m).abs() < tol);
        assert!((g2.energy_exact_j - 0.5 * m).abs() < tol);
        // G3: speeds sqrt 2 twice: paper 0.5 m 2 2 = 2 m = exact.
        assert!((g3.energy_paper_j - 2.0 * m).abs() < tol);
        assert!((g3.energy_exact_j - 2.0 * m).abs() < tol);
        // Shares: paper 9 : 0.5 : 2 of 11.5; exact 10 : 0.5 : 2 of 12.5.
        assert!((g1.energy_share.unwrap() - 9.0 / 11.5).abs() < 1e-12);
        assert!((g3.energy_share.unwrap() - 2.0 / 11.5).abs() < 1e-12);
        assert!((g1.energy_share_exact.unwrap() - 0.8).abs() < 1e-12);
        // Angles: G1 both vertical (90), G2 horizontal (0), G3 both 45.
        assert!((g1.theta_e_mean_deg.unwrap() - 90.0).abs() < 1e-12);
        assert!(g2.theta_e_mean_deg.unwrap().abs() < 1e-12);
        assert!((g3.theta_e_mean_deg.unwrap() - 45.0).abs() < 1e-12);
        // G3 mean |v_y| is 1 while the signed mean is 0.
        assert_eq!(g3.v_abs_mean_m_s.unwrap()[1], 1.0);
        assert_eq!(g3.v_mean_m_s.unwrap()[1], 0.0);
        // Whole impact: exact 12.5 m; paper uses the mean speed of all five.
        assert!((a.energy_exact_j - 12.5 * m).abs() < tol);
        let ms = (2.0 + 4.0 + 1.0 + 2.0 * 2f64.sqrt()) / 5.0;
        assert!((a.energy_paper_j - 0.5 * m * 5.0 * ms * ms).abs() < tol);
    }

    /// An ejection more than FAR_FROM_COLLISION_M from the collision is counted apart,
    /// and the near-only groups end their period at the last ejection kept.
    #[test]
    fn far_ejection_is_counted_apart() {
        let mut r = hand_made();
        r.ejections[4].position = [0.2, 0.0, 0.1];
        let a = analyze(&r, 1e-4);
        assert_eq!(a.ejected_far, 1);
        assert_eq!(a.ejecta[4].from_collision_m, 0.2);
        // Still in the impact's own groups: G1 = {1.5, 2}, G2 = {4}, G3 = {6.9, 7} ms.
        let counts = |g: &[GroupSummary; 3]| g.each_ref().map(|g| g.count);
        assert_eq!(counts(&a.groups), [2, 1, 2]);
        // Without it the period is [1, 6.9] ms, thirds at 2.97 and 4.93 ms.
        assert_eq!(counts(&a.groups_near), [2, 1, 1]);
        assert_eq!(counts(&analyze(&hand_made(), 1e-4).groups_near), [2, 1, 2]);
    }

    #[test]
    fn trapped_impact_has_no_restitution() {
        let mut r = hand_made();
        r.rebound = None;
        r.ejections.clear();
        let a = analyze(&r, 1e-4);
        assert_eq!(a.e_r, None);
        assert_eq!(a.ejection_period_s, None);
        assert!(a
            .groups
            .iter()
            .all(|g| g.count == 0 && g.energy_share.is_none()));
    }
}
