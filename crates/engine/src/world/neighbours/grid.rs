//! The uniform cell grid the neighbour search runs on.

use glam::DVec3;

/// The cell at `u` cell edges along an axis of `n` cells, clamped into [0, n - 1]:
/// `floor(u)` clamped, without the `floor` call. For u >= 0 truncation is the floor;
/// negative u and NaN clamp to 0 first, as `floor(u).max(0.0)` sends them; the cast
/// saturates +inf. The baseline x86-64 target has no rounding instruction, so `floor`
/// is a libm call, paid for every grain at every list build.
#[inline]
fn cell_along(u: f64, n: usize) -> usize {
    (u.max(0.0) as usize).min(n - 1)
}

/// Uniform cell grid over the box (edge >= the list cutoff), with grains outside the
/// box clamped into the edge cells. Clamping is monotonic and never separates
/// neighbouring cells, so a search of the 27 surrounding cells stays complete.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(in crate::world) struct Grid {
    pub(super) ncx: usize,
    pub(super) ncz: usize,
    pub(super) edge: f64,
    pub(super) zmin: f64,
}

impl Default for Grid {
    fn default() -> Grid {
        Grid {
            ncx: 1,
            ncz: 1,
            edge: 1.0,
            zmin: 0.0,
        }
    }
}

impl Grid {
    pub(in crate::world) fn new(side: f64, cutoff: f64, zmin: f64, zmax: f64) -> Grid {
        let ncx = ((side / cutoff).floor() as usize).max(1);
        let edge = side / ncx as f64;
        let ncz = ((((zmax - zmin) / edge).floor() as usize) + 1).max(1);
        Grid {
            ncx,
            ncz,
            edge,
            zmin,
        }
    }
    pub(in crate::world) fn cells(&self) -> usize {
        self.ncx * self.ncx * self.ncz
    }
    #[inline]
    fn coords(&self, p: DVec3) -> (usize, usize, usize) {
        let cx = cell_along(p.x / self.edge, self.ncx);
        let cy = cell_along(p.y / self.edge, self.ncx);
        let cz = cell_along((p.z - self.zmin) / self.edge, self.ncz);
        (cx, cy, cz)
    }
    #[inline]
    pub(in crate::world) fn index(&self, p: DVec3) -> usize {
        let (cx, cy, cz) = self.coords(p);
        (cz * self.ncx + cy) * self.ncx + cx
    }
    /// Calls `f(start, end)` for the ranges of `cell_start` covering the 27 cells
    /// around `p` (the x-neighbours of one row are contiguous).
    #[inline]
    pub(in crate::world) fn for_each_near(
        &self,
        p: DVec3,
        cell_start: &[u32],
        mut f: impl FnMut(usize, usize),
    ) {
        let (cx, cy, cz) = self.coords(p);
        let n = self.ncx;
        for z in cz.saturating_sub(1)..=(cz + 1).min(self.ncz - 1) {
            for y in cy.saturating_sub(1)..=(cy + 1).min(n - 1) {
                let base = (z * n + y) * n;
                let lo = base + cx.saturating_sub(1);
                let hi = base + (cx + 1).min(n - 1);
                f(cell_start[lo] as usize, cell_start[hi + 1] as usize);
            }
        }
    }

    /// The largest k <= `k_max` such that no cell within k cells of p's cell (in the
    /// max norm) is `occupied`: every grain outside those cells is then at least k
    /// edges from p. Grains clamped into the edge cells are farther than their cell,
    /// so the bound holds for them too.
    pub(in crate::world) fn free_cells(
        &self,
        p: DVec3,
        k_max: usize,
        occupied: impl Fn(usize) -> bool,
    ) -> usize {
        let (cx, cy, cz) = self.coords(p);
        let n = self.ncx;
        let mut free = k_max;
        for z in cz.saturating_sub(k_max)..=(cz + k_max).min(self.ncz - 1) {
            for y in cy.saturating_sub(k_max)..=(cy + k_max).min(n - 1) {
                for x in cx.saturating_sub(k_max)..=(cx + k_max).min(n - 1) {
                    let d = x.abs_diff(cx).max(y.abs_diff(cy)).max(z.abs_diff(cz));
                    if d <= free && occupied((z * n + y) * n + x) {
                        free = d.saturating_sub(1);
                    }
                }
            }
        }
        free
    }

    /// The grid as a snapshot stores it: cells across, cells up, edge, bottom.
    pub(in crate::world) fn to_numbers(self) -> [f64; 4] {
        [self.ncx as f64, self.ncz as f64, self.edge, self.zmin]
    }

    /// The grid [`Grid::to_numbers`] gave (checked by the caller).
    pub(super) fn from_numbers([ncx, ncz, edge, zmin]: [f64; 4]) -> Grid {
        Grid {
            ncx: ncx as usize,
            ncz: ncz as usize,
            edge,
            zmin,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::cell_along;

    /// `cell_along` is the clamped floor at every kind of input: the cell of a grain
    /// decides the slot order, so it must not move by one ulp.
    #[test]
    fn cell_along_is_the_clamped_floor() {
        let clamped_floor = |u: f64, n: usize| (u.floor().max(0.0) as usize).min(n - 1);
        let cases = [
            0.0,
            -0.0,
            1e-300,
            0.5,
            1.0,
            1.0 - f64::EPSILON,
            2.999_999_999,
            3.0,
            7.5,
            9.0,
            1e30,
            -1e-300,
            -0.5,
            -1.0,
            -3.7,
            -1e30,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for u in cases {
            for n in [1, 4, 10] {
                assert_eq!(cell_along(u, n), clamped_floor(u, n), "u = {u}, n = {n}");
            }
        }
    }
}
