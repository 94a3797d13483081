//! Frictional bodies at rest, against statics: a three-sphere stack that stands above
//! the critical friction coefficient of its statics and falls below it (`stack`), a
//! column in a narrow tube whose walls carry part of its weight (Janssen; `column`),
//! and a pile poured from a narrow source, its angle of repose reported (`pile`).
//! Each stays at rest after settling by the bounds of `settle::rest_bounds`.

pub mod column;
pub mod pile;
pub mod settle;
pub mod stack;

use super::super::{Case, Check, Size};
use crate::model::Params;

/// The stack at 5% above and 5% below the critical friction, held 0.2 s (some 500
/// periods of the stack's slowest ringing; a collapse has the top sphere down by
/// several radii by then).
pub fn stack_cases() -> Vec<Case> {
    let mu_c = stack::critical_friction();
    let hold = 0.2;
    let (above, below) = (1.05 * mu_c, 0.95 * mu_c);
    let standing = stack::stack(above, hold);
    let falling = stack::stack(below, hold);
    let params = Params::default();
    let bounds = settle::rest_bounds(&params);
    let name = |mu: f64, what: &str| format!("three-sphere stack, mu {mu:.4}: {what}");
    vec![
        // Placed without overlap, the stack sinks into its static overlaps and
        // springs; each deflection enters a sphere's displacement at most doubled
        // (a deflection along a contact 30 or 60 degrees off the motion).
        Case::new(
            name(above, &format!("largest displacement over {hold} s (m)")),
            standing.max_displacement,
            2.0 * stack::elastic_settlement(above),
            0.0,
            Check::AtMost,
            format!("stands: mu > mu_c = 2 - sqrt3 = {mu_c:.4}; 2x elastic settlement"),
        ),
        Case::new(
            name(above, "largest speed, second half of the hold (m/s)"),
            standing.late_speed,
            bounds.speed,
            0.0,
            Check::AtMost,
            "ringing below its static overlap",
        ),
        Case::new(
            name(below, &format!("top sphere's fall over {hold} s (m)")),
            falling.top_fall,
            params.radius,
            0.0,
            Check::AtLeast,
            format!("collapses: mu < mu_c = {mu_c:.4}; falls more than r"),
        ),
    ]
}

/// The tube: 3 grain diameters wide, 150 grains (Quick; about 6 widths tall) or 300
/// (Full; about 12).
pub fn column_cases(size: Size) -> Vec<Case> {
    column_cases_of(if size == Size::Full { 300 } else { 150 })
}

/// A column of `n` grains in the tube, mu = 0.5 at the walls and between grains, held
/// 0.05 s; the same pour frictionless beside it.
pub fn column_cases_of(n: usize) -> Vec<Case> {
    let (width, hold, mu) = (0.03, 0.05, 0.5);
    let fr = column::column(width, n, Some(mu), hold);
    let smooth = column::column(width, n, None, hold);
    let bounds = settle::rest_bounds(&column::soft_params(width));
    let name = |what: &str| {
        format!(
            "tube column of {n}, {:.1} widths tall, k_n 1e7, mu {mu}: {what}",
            fr.height_over_width
        )
    };
    let mut out = rest_rows(&name, fr.rest, bounds);
    out.extend([
        // Janssen: with wall friction mobilised to mu_m and a stress ratio K, the floor
        // bears lambda/H (1 - exp(-H/lambda)) of the weight, lambda = D / (4 K mu_m);
        // even a tenth of mu mobilised at K = 0.4 (Rankine's active ratio for
        // atan 0.5) leaves the walls over 20% at 6 widths: at least 10% is asked.
        Case::new(
            name("floor's vertical force / weight"),
            fr.floor_share,
            0.9,
            0.0,
            Check::AtMost,
            "Janssen: the walls carry part",
        ),
        // Newton: the grain-grain forces cancel, so floor + walls = weight up to the
        // column's momentum change and the damping forces, both set by the remaining
        // speeds (a grain ringing at the rest bound's speed carries m v omega_0, a
        // few % of its weight; in phase over the column, 1e-3 of the total).
        Case::new(
            name("(floor + walls) vertical force / weight"),
            fr.floor_share + fr.wall_share,
            1.0,
            1e-3,
            Check::Within,
            "force balance",
        ),
        Case::new(
            name("walls' vertical force / (mu x their normal force)"),
            fr.wall_mobilisation,
            1.0,
            0.0,
            Check::AtMost,
            "Coulomb: |F_t| <= mu F_n at each contact",
        ),
        Case::new(
            format!("tube column of {n}, frictionless: floor's vertical force / weight"),
            smooth.floor_share,
            1.0,
            1e-3,
            Check::Within,
            "smooth walls carry nothing vertical",
        ),
    ]);
    out
}

/// The pile: 600 grains (Quick) or 1500 (Full), k_n 1e6, mu = 0.5, held 0.05 s; the
/// same pour frictionless beside it.
pub fn pile_cases(size: Size) -> Vec<Case> {
    let (hold, mu) = (0.05, 0.5);
    let n = if size == Size::Full { 1500 } else { 600 };
    let fr = pile::pile(n, Some(mu), hold);
    let smooth = pile::pile(n, None, hold);
    let bounds = settle::rest_bounds(&pile::soft_params());
    let name = |what: &str| format!("poured pile of {n}, k_n 1e6, mu {mu}: {what}");
    let mut out = rest_rows(&name, fr.rest, bounds);
    out.extend([
        // No theory fixes the angle. A pile's slope stands where its surface layer
        // would slide: atan of the packing's macroscopic friction, which for spheres
        // of mu = 0.5 without rolling resistance is 0.35-0.45 in DEM shear tests
        // (about 19-24 degrees); the band is widened to 18-30 degrees for a small
        // pile's surface, a grain high on a slope a few grains long.
        Case::new(
            name("angle of repose (deg)"),
            fr.angle_deg,
            24.0,
            6.0,
            Check::Within,
            format!("apex {:.1} d high; 18-30 deg", fr.apex_over_diameter),
        ),
        // Frictionless spheres hold a slope too, by geometry alone: a frictionless
        // packing's contact network resists shear with a macroscopic friction of
        // about 0.10, an internal friction angle of 5.8 deg (Peyneau & Roux, Phys.
        // Rev. E 78, 011307, 2008), and a surface grain sits in a pocket of the layer
        // below. What friction adds is the steep slope, so the frictionless pour
        // stands below the frictional band's 18 deg: at most 15. At 1500 grains the
        // mound covers the whole rough floor and its surplus rolls off onto the flat
        // one, so it stands at the steepest slope it holds: at least 5 deg, the
        // internal friction angle less the fit's scatter. Measured on 2026-12-24:
        // 11.2, 10.7 and 10.0 deg for floors and pours of seeds 11, 12, 13
        // (the frictional pile 24.2, 22.9, 23.5), each within 0.01 deg after 0.25 s
        // (seed 11: 1 s) more without drag; 9.9 deg at 3000 grains (seed 11), so the
        // slope has converged at 1500; at 600 grains (Quick) 4.1 deg, a mound too
        // small to reach it, so Quick asks the 15 only.
        smooth_angle_case(n, size, &smooth),
    ]);
    out
}

/// The frictionless pile's angle of repose against 5-15 deg (Full) or at most 15 deg
/// (Quick; see `pile_cases`).
fn smooth_angle_case(n: usize, size: Size, smooth: &pile::Pile) -> Case {
    let (expected, tolerance, check, band) = match size {
        Size::Full => (10.0, 5.0, Check::Within, "5-15 deg"),
        Size::Quick => (15.0, 0.0, Check::AtMost, "at most 15 deg"),
    };
    Case::new(
        format!("poured pile of {n}, frictionless: angle of repose (deg)"),
        smooth.angle_deg,
        expected,
        tolerance,
        check,
        format!(
            "apex {:.1} d high; geometric friction only: {band}",
            smooth.apex_over_diameter
        ),
    )
}

/// The two rows of rest of a settled scene against `bounds`.
fn rest_rows(name: &dyn Fn(&str) -> String, rest: settle::Rest, bounds: settle::Rest) -> Vec<Case> {
    vec![
        Case::new(
            name("largest displacement over the hold (m)"),
            rest.displacement,
            bounds.displacement,
            0.0,
            Check::AtMost,
            "stays in place: below one static overlap",
        ),
        Case::new(
            name("largest speed over the hold (m/s)"),
            rest.speed,
            bounds.speed,
            0.0,
            Check::AtMost,
            "ringing below its static overlap",
        ),
    ]
}

/// All cases of frictional bodies at rest.
pub fn cases(size: Size) -> Vec<Case> {
    let mut out = stack_cases();
    out.extend(column_cases(size));
    out.extend(pile_cases(size));
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_stack_stands_above_the_critical_friction_and_falls_below_it() {
        let cases = stack_cases();
        assert!(!cases.is_empty());
        for c in cases {
            assert!(c.pass, "{c:?}");
        }
    }

    #[test]
    fn a_column_in_a_tube_hangs_on_its_walls() {
        // 60 grains, 2.6 widths tall: the walls already carry some 18%.
        let cases = column_cases_of(60);
        assert!(!cases.is_empty());
        for c in cases {
            assert!(c.pass, "{c:?}");
        }
    }

    #[test]
    fn a_small_frictional_pile_stands_and_a_frictionless_one_spreads() {
        // 120 grains: too few for a flank to fit (see `pile_cases`), enough for a heap.
        let bounds = settle::rest_bounds(&pile::soft_params());
        let fr = pile::pile(120, Some(0.5), 0.02);
        let smooth = pile::pile(120, None, 0.02);
        let cases = rest_rows(&|w| format!("pile of 120: {w}"), fr.rest, bounds);
        assert!(!cases.is_empty());
        for c in cases {
            assert!(c.pass, "{c:?}");
        }
        // Measured: apexes 2.0 d and 1.3 d high (the rough floor's layer is 0.5 d).
        assert!(
            fr.apex_over_diameter > smooth.apex_over_diameter + 0.5,
            "{fr:?} {smooth:?}"
        );
    }
}
