//! Every contact of the scene by a fresh search (diagnostics: energies, tests).

use super::Grid;
use crate::world::forces::for_each_wall;
use crate::world::status::Status;
use crate::world::World;

/// One contact, for diagnostics (not used by the kernel).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    pub grain: usize,
    /// The partner grain's id, or `None` for the floor or a wall.
    pub partner: Option<usize>,
    pub overlap: f64,
}

impl World {
    /// Every current contact (grain-grain pairs once, lower id first).
    pub fn contacts(&self) -> Vec<Contact> {
        let ids = &self.grains.ids;
        let mut out = Vec::new();
        self.for_each_contact_slots(|s, partner, overlap| {
            let (a, b) = (ids[s] as usize, partner.map(|t| ids[t] as usize));
            let (grain, partner) = match b {
                Some(b) if b < a => (b, Some(a)),
                _ => (a, b),
            };
            out.push(Contact {
                grain,
                partner,
                overlap,
            });
        });
        out.sort_by_key(|c| (c.grain, c.partner));
        out
    }

    /// Calls `f(slot, partner slot or None for a wall, overlap)` once per contact of
    /// the grains in the scene, on a fresh grid (diagnostics only: allocates).
    pub(in crate::world) fn for_each_contact_slots(
        &self,
        mut f: impl FnMut(usize, Option<usize>, f64),
    ) {
        let (pos, status) = (&self.grains.pos, &self.grains.status);
        let live: Vec<usize> = (0..self.len())
            .filter(|&s| status[s] != Status::Gone)
            .collect();
        if live.is_empty() {
            return;
        }
        let (zmin, zmax) = live
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &s| {
                (a.min(pos[s].z), b.max(pos[s].z))
            });
        let two_r = 2.0 * self.params.radius;
        let grid = Grid::new(self.params.box_side, two_r, zmin, zmax);
        let mut start = vec![0u32; grid.cells() + 1];
        for &s in &live {
            start[grid.index(pos[s]) + 1] += 1;
        }
        for c in 0..grid.cells() {
            start[c + 1] += start[c];
        }
        let mut fill = start.clone();
        let mut members = vec![0u32; live.len()];
        for &s in &live {
            let c = grid.index(pos[s]);
            members[fill[c] as usize] = s as u32;
            fill[c] += 1;
        }
        for &s in &live {
            let p = pos[s];
            grid.for_each_near(p, &start, |a, b| {
                for &t in &members[a..b] {
                    let t = t as usize;
                    if t > s {
                        let d = (p - pos[t]).length();
                        if d < two_r {
                            f(s, Some(t), two_r - d);
                        }
                    }
                }
            });
            for_each_wall(
                p,
                self.params.radius,
                self.params.box_side,
                self.params.wall_height,
                |_, delta| f(s, None, delta),
            );
        }
    }
}
