//! What the stop rule reads: each active grain's neighbourhood (the grains of its
//! Verlet row) and the kinetic energy in it.

use super::forces::for_each_wall;
use super::World;
use glam::DVec3;

/// One active grain's neighbourhood at a check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Neighbourhood {
    /// The grain's id, position and velocity.
    pub id: usize,
    pub position: DVec3,
    pub velocity: DVec3,
    /// Sum of |v|^2 / 2 over the grain and every grain of its row (J/kg), with the
    /// friction option also I |omega|^2 / 2m (a spin can turn into flight): the most
    /// kinetic energy per unit mass the neighbourhood can hand one of its grains.
    pub kinetic_per_mass: f64,
    /// The grain's own |v|^2 / 2 plus that of the richest grain of its row (J/kg),
    /// spins counted as in `kinetic_per_mass`: what one neighbour could hand it
    /// whole, as in a head-on elastic collision of equal grains.
    pub richest_per_mass: f64,
    /// Highest centre among the grain itself and the row's grains that `eligible`
    /// accepts (m).
    pub top: f64,
    /// Whether the grain touches another grain, the floor or a wall (else it is in
    /// flight).
    pub in_contact: bool,
}

impl World {
    /// Calls `f` with the neighbourhood of every active grain, in slot order. A
    /// sleeping row member counts at rest; `eligible(id)` says which row members may
    /// count for the neighbourhood's top.
    pub fn for_each_neighbourhood(
        &self,
        eligible: impl Fn(usize) -> bool,
        mut f: impl FnMut(&Neighbourhood),
    ) {
        let g = &self.grains;
        let p = &self.params;
        let reach2 = 4.0 * p.radius * p.radius;
        // I / 2m of a solid sphere, 1/5 r^2; only with the option.
        let spin_per_mass = self.friction.map(|_| 0.2 * p.radius * p.radius);
        let spin =
            |s: usize| spin_per_mass.map_or(0.0, |k| k * self.spin.slots[s].omega.length_squared());
        for s in 0..g.n_active {
            let x = g.pos[s];
            let own = 0.5 * g.vel[s].length_squared() + spin(s);
            let mut n = Neighbourhood {
                id: g.ids[s] as usize,
                position: x,
                velocity: g.vel[s],
                kinetic_per_mass: own,
                richest_per_mass: own,
                top: x.z,
                in_contact: touches_container(x, p.radius, p.box_side, p.wall_height),
            };
            let mut richest = 0.0_f64;
            for &t in self.lists.row(s) {
                let t = t as usize;
                let e = 0.5 * g.vel[t].length_squared() + spin(t);
                n.kinetic_per_mass += e;
                richest = richest.max(e);
                n.in_contact |= (x - g.pos[t]).length_squared() < reach2;
                if eligible(g.ids[t] as usize) {
                    n.top = n.top.max(g.pos[t].z);
                }
            }
            n.richest_per_mass += richest;
            f(&n);
        }
    }
}

/// Whether a grain at `x` overlaps the floor or a side wall.
fn touches_container(x: DVec3, radius: f64, side: f64, wall_height: f64) -> bool {
    let mut touches = false;
    for_each_wall(x, radius, side, wall_height, |_, _| touches = true);
    touches
}

#[cfg(test)]
mod tests {
    use crate::model::friction::FrictionModel;
    use crate::model::Params;
    use crate::world::World;
    use glam::DVec3;

    #[test]
    fn the_pooled_energy_sums_the_row_and_the_richest_takes_one_neighbour() {
        let p = Params {
            box_side: 0.1,
            ..Params::default()
        };
        // Three grains in a row, 2r apart: the middle one's row holds both others.
        let d = 2.0 * p.radius;
        let at = (0..3)
            .map(|k| DVec3::new(0.03 + d * k as f64, 0.05, 0.05))
            .collect();
        let v = vec![
            DVec3::new(0.0, 2.0, 0.0),
            DVec3::new(1.0, 0.0, 0.0),
            DVec3::new(0.0, 0.0, 1.0),
        ];
        let w = World::new(p, at, v).unwrap();
        let mut middle = None;
        w.for_each_neighbourhood(
            |_| true,
            |n| {
                if n.id == 1 {
                    middle = Some(*n);
                }
            },
        );
        let n = middle.unwrap();
        // |v|^2 / 2: 2 and 0.5 for the neighbours, 0.5 for the grain itself.
        assert_eq!(n.kinetic_per_mass, 0.5 + 2.0 + 0.5);
        assert_eq!(n.richest_per_mass, 0.5 + 2.0);
    }

    #[test]
    fn a_spin_counts_toward_the_energy_a_neighbourhood_can_hand_over() {
        let p = Params {
            box_side: 0.1,
            ..Params::default()
        };
        let at = vec![DVec3::new(0.05, 0.05, 0.05)];
        let mut w = World::new(p.clone(), at.clone(), vec![DVec3::new(1.0, 0.0, 0.0)]).unwrap();
        let per_mass = |w: &World| {
            let mut e = 0.0;
            w.for_each_neighbourhood(|_| true, |n| e = n.kinetic_per_mass);
            e
        };
        assert_eq!(per_mass(&w), 0.5);
        w.set_friction(Some(FrictionModel::with_friction(0.5)))
            .unwrap();
        w.set_angular_velocity(0, DVec3::new(0.0, 100.0, 0.0));
        // 1/2 v^2 + I omega^2 / 2m with I = 2/5 m r^2: 0.5 + 0.2 (0.005 * 100)^2.
        let expected = 0.5 + 0.2 * (p.radius * 100.0).powi(2);
        assert!((per_mass(&w) - expected).abs() < 1e-15, "{}", per_mass(&w));
    }
}
