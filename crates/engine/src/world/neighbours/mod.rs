//! Neighbour search: the cell grid, full Verlet lists for the active grains, their
//! rebuild (which also re-orders the slots), in-place patches for wakes and sleeps
//! (`patch`), and a fresh contact search for diagnostics (`contacts`).

mod budget;
mod contacts;
mod grid;
mod patch;

pub(super) use budget::Clearance;
pub use contacts::Contact;
pub(super) use grid::Grid;

use super::chunks::{for_each_chunk, ChunkBody, Rows};
use super::cpu::Isa;
use super::grains::{Grains, PerSlot, PermuteScratch};
use super::snapshot_error::SnapshotError;
use super::status::Status;
use super::CHUNK;
use crate::model::Params;
use crate::store::{Decoder, Encoder};
use glam::DVec3;

/// Centre distance within which two grains share a neighbour-list entry: contact (2r)
/// plus the skin.
pub(super) fn list_cutoff(params: &Params) -> f64 {
    2.0 * params.radius + params.skin
}

/// Cell grid plus full Verlet lists (fixed slots per grain) for the active grains.
///
/// Every list is what a search at the *build positions* (`anchor`) gives. A full build
/// re-sorts the slots and takes the current positions as build positions; a wake or a
/// sleep ([`super::World::set_statuses`]) only moves the grain across the end of the
/// active prefix, keeping its build position (a sleeper moved less than half the skin
/// from it, and moves no more), so the skin criterion stays valid.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct NeighbourList {
    pub(super) stride: usize,
    pub(super) count: Vec<u32>,
    pub(super) list: Vec<u32>,
    /// Build position of every live slot: where it stood when the rows naming it were
    /// searched. The skin criterion measures the active grains' moves from here.
    pub(super) anchor: Vec<DVec3>,
    /// The grid of the last build; `cell_start`/`members` index the live slots by cell.
    pub(super) grid: Grid,
    pub(super) cell_start: Vec<u32>,
    pub(super) members: Vec<u32>,
    /// Where each live slot stands in `members` (so a slot swap patches it in O(1)).
    pub(super) member_of: Vec<u32>,
    /// Sleeping grains in each active row (the wake scan reads only rows that have some).
    pub(super) sleepers: Vec<u32>,
    /// The clearance option (`budget`), off in a snapshot: the world's owner turns it
    /// on again.
    pub(super) clearance: Option<Clearance>,
    /// Per live slot, the factor on its squared displacement in the half-skin test
    /// (`budget`; 1 without the clearance option).
    pub(super) drift_scale: Vec<f64>,
}

/// Working memory of the list build and patches, kept to stay allocation-free in the
/// step: sort keys, the permutation, counting-sort fill, one row, the rows a patch
/// touches.
#[derive(Clone, Debug, Default)]
pub(super) struct ListScratch {
    key: Vec<u32>,
    order: Vec<u32>,
    fill: Vec<u32>,
    row: Vec<u32>,
    touched: Vec<u32>,
    /// Each chunk's longest row of a build.
    worst: Vec<usize>,
    pub(super) permute: PermuteScratch,
}

impl NeighbourList {
    /// Empty lists, with room for 16 neighbours a row until a build asks for more.
    pub(super) fn new() -> NeighbourList {
        NeighbourList {
            stride: 16,
            count: Vec::new(),
            list: Vec::new(),
            anchor: Vec::new(),
            grid: Grid::default(),
            cell_start: Vec::new(),
            members: Vec::new(),
            member_of: Vec::new(),
            sleepers: Vec::new(),
            clearance: None,
            drift_scale: Vec::new(),
        }
    }

    /// The lists as a snapshot holds them: without the clearance option.
    pub(super) fn stored(&self) -> NeighbourList {
        let mut lists = self.clone();
        lists.set_clearance(None, self.count.len());
        lists
    }

    /// The row of active slot `s`.
    #[inline]
    pub(super) fn row(&self, s: usize) -> &[u32] {
        &self.list[s * self.stride..s * self.stride + self.count[s] as usize]
    }

    /// Counts each active row's sleeping grains: the live slots past the active prefix.
    pub(super) fn count_sleepers(&mut self, n_active: usize) {
        let (list, count, stride) = (&self.list, &self.count, self.stride);
        self.sleepers.clear();
        self.sleepers.extend((0..n_active).map(|s| {
            list[s * stride..s * stride + count[s] as usize]
                .iter()
                .filter(|&&t| t as usize >= n_active)
                .count() as u32
        }));
    }

    /// Re-orders the slots (active first, then asleep, then gone; each group by cell)
    /// and rebuilds the active grains' neighbour lists at the current positions.
    pub(super) fn rebuild(
        &mut self,
        grains: &mut Grains,
        extra: &mut dyn PerSlot,
        params: &Params,
        scratch: &mut ListScratch,
        isa: Isa,
    ) {
        let cutoff = list_cutoff(params);
        let grid = live_grid(grains, params.box_side, cutoff);
        let n_live = sort_slots(grains, extra, &grid, scratch);
        self.index_cells(grid, &scratch.fill);
        self.build_rows(
            &grains.pos,
            grains.n_active,
            cutoff,
            isa,
            &mut scratch.worst,
        );
        self.count_sleepers(grains.n_active);
        self.anchor.clear();
        self.anchor.extend_from_slice(&grains.pos[..n_live]);
        self.refresh_budgets(grains.n_active);
    }

    /// The grid's members: live slots by cell, active before asleep within a cell, each
    /// part in slot order. `bucket_end` is what [`sort_slots`] left: the end slot of
    /// every (status, cell) bucket, so cell c's members are two slot ranges, and no
    /// position is indexed a second time.
    fn index_cells(&mut self, grid: Grid, bucket_end: &[u32]) {
        let nc = grid.cells();
        let start = |k: usize| if k == 0 { 0 } else { bucket_end[k - 1] };
        self.cell_start.clear();
        self.members.clear();
        for c in 0..nc {
            self.cell_start.push(self.members.len() as u32);
            self.members.extend(start(c)..bucket_end[c]);
            self.members.extend(start(nc + c)..bucket_end[nc + c]);
        }
        self.cell_start.push(self.members.len() as u32);
        self.member_of.resize(self.members.len(), 0);
        for (i, &s) in self.members.iter().enumerate() {
            self.member_of[s as usize] = i as u32;
        }
        self.grid = grid;
    }

    /// Neighbour lists of the active grains, in parallel (each writes only its row),
    /// widening the stride until every row fits.
    fn build_rows(
        &mut self,
        pos: &[DVec3],
        n_active: usize,
        cutoff: f64,
        isa: Isa,
        worst: &mut Vec<usize>,
    ) {
        loop {
            let stride = self.stride;
            self.count.resize(n_active, 0);
            self.list.resize(n_active * stride, 0);
            worst.resize(n_active.div_ceil(CHUNK), 0);
            let build = RowBuild {
                pos,
                grid: self.grid,
                cell_start: &self.cell_start,
                members: &self.members,
                cut2: cutoff * cutoff,
            };
            let rows = Rows {
                data: &mut self.list[..],
                width: stride,
            };
            for_each_chunk(isa, n_active, (rows, &mut self.count[..]), worst, &build);
            let overflow = worst.iter().copied().max().unwrap_or(0);
            if overflow <= stride {
                break;
            }
            self.stride = overflow.next_multiple_of(4);
        }
    }

    pub(super) fn encode(&self, e: &mut Encoder) {
        e.vec3s(&self.anchor);
        e.len(self.stride);
        e.u32s(&self.count);
        e.u32s(&self.list);
        e.f64s(&self.grid.to_numbers());
        e.u32s(&self.cell_start);
        e.u32s(&self.members);
    }

    /// Reads what [`NeighbourList::encode`] wrote, for `grains` (already read), and
    /// refuses lists that would index out of range.
    pub(super) fn decode(d: &mut Decoder, grains: &Grains) -> Result<Self, SnapshotError> {
        let anchor = d.vec3s()?;
        let stride = d.u64()? as usize;
        let count = d.u32s()?;
        let list = d.u32s()?;
        let grid: [f64; 4] = d.f64s()?.try_into().map_err(|_| SnapshotError::GridSize)?;
        let cell_start = d.u32s()?;
        let members = d.u32s()?;
        if anchor.len() > grains.len() {
            return Err(grains.lengths_error());
        }
        let mut lists = NeighbourList {
            stride,
            count,
            list,
            anchor,
            grid: Grid::from_numbers(grid),
            cell_start,
            members,
            member_of: Vec::new(),
            sleepers: Vec::new(),
            clearance: None,
            drift_scale: Vec::new(),
        };
        lists.check(grid, grains.ids.len(), grains.n_active)?;
        lists.index(grains.len(), grains.n_active);
        Ok(lists)
    }

    /// Rebuilds what a snapshot does not store, `member_of`, `sleepers` and the
    /// budgets, for `n` grains, `n_active` of them active.
    pub(super) fn index(&mut self, n: usize, n_active: usize) {
        let mut member_of = vec![0u32; n];
        for (i, &t) in self.members.iter().enumerate() {
            member_of[t as usize] = i as u32;
        }
        member_of.truncate(self.members.len());
        self.member_of = member_of;
        self.count_sleepers(n_active);
        self.refresh_budgets(n_active);
    }

    /// Refuses lists that would index out of range for `n` grains, `n_active` of them
    /// active, on the grid `grid` (as a snapshot stores it). The file's CRC guards
    /// against damage; this guards the kernel against a state it could not have
    /// written.
    pub(super) fn check(
        &self,
        grid: [f64; 4],
        n: usize,
        n_active: usize,
    ) -> Result<(), SnapshotError> {
        let bad = |what: &'static str| Err(SnapshotError::Lists(what));
        if self.anchor.len() != self.members.len()
            || n_active > self.members.len()
            || self.count.len() != n_active
            || self.stride == 0
            || self.list.len() != n_active * self.stride
        {
            return bad("array lengths disagree with the active grains");
        }
        if self.count.iter().any(|&c| c as usize > self.stride) {
            return bad("a row longer than the stride");
        }
        if self.list.iter().any(|&t| t as usize >= n)
            || self.members.iter().any(|&t| t as usize >= n)
        {
            return bad("a slot out of range");
        }
        let [ncx, ncz, edge, _] = grid;
        let cells = ncx * ncx * ncz;
        if !(ncx >= 1.0 && ncz >= 1.0 && edge > 0.0 && cells.is_finite())
            || self.cell_start.len() as f64 != cells + 1.0
            || self.cell_start.windows(2).any(|w| w[0] > w[1])
            || self.cell_start.last().map(|&c| c as usize) != Some(self.members.len())
        {
            return bad("the cell grid is inconsistent");
        }
        Ok(())
    }
}

/// The grid over the grains in the scene (a flat one at z = 0 when there are none).
fn live_grid(grains: &Grains, box_side: f64, cutoff: f64) -> Grid {
    let (mut zmin, mut zmax) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in 0..grains.len() {
        if grains.status[s] != Status::Gone {
            zmin = zmin.min(grains.pos[s].z);
            zmax = zmax.max(grains.pos[s].z);
        }
    }
    if zmin > zmax {
        (zmin, zmax) = (0.0, 0.0);
    }
    Grid::new(box_side, cutoff, zmin, zmax)
}

/// Counting sort of the slots by (status, cell), gone grains sharing one last bucket;
/// sets the active count, leaves each bucket's end slot in `scratch.fill` and returns
/// the live (not gone) count.
fn sort_slots(
    grains: &mut Grains,
    extra: &mut dyn PerSlot,
    grid: &Grid,
    scratch: &mut ListScratch,
) -> usize {
    let n = grains.len();
    let nc = grid.cells();
    let ListScratch {
        key,
        order,
        fill,
        permute,
        ..
    } = scratch;
    key.resize(n, 0);
    // Bucket sizes, then (prefix sums) bucket starts, then the next free place of each.
    fill.clear();
    fill.resize(2 * nc + 2, 0);
    for s in 0..n {
        let k = match grains.status[s] {
            Status::Active => grid.index(grains.pos[s]),
            Status::Asleep => nc + grid.index(grains.pos[s]),
            Status::Gone => 2 * nc,
        };
        key[s] = k as u32;
        fill[k + 1] += 1;
    }
    for k in 0..2 * nc + 1 {
        fill[k + 1] += fill[k];
    }
    let (n_active, n_live) = (fill[nc] as usize, fill[2 * nc] as usize);
    order.resize(n, 0);
    for s in 0..n {
        let k = key[s] as usize;
        order[fill[k] as usize] = s as u32;
        fill[k] += 1;
    }
    grains.permute(order, permute, extra);
    grains.n_active = n_active;
    n_live
}

/// The list build's read-only inputs: the positions and the cell grid.
struct RowBuild<'a> {
    pos: &'a [DVec3],
    grid: Grid,
    cell_start: &'a [u32],
    members: &'a [u32],
    /// The squared list cutoff.
    cut2: f64,
}

impl<'s> ChunkBody<(Rows<'s, u32>, &'s mut [u32])> for RowBuild<'_> {
    /// The chunk's longest row, whether it fitted or not.
    type Out = usize;

    /// The rows of chunk `c` (each truncated to the stride) and their lengths.
    #[inline(always)]
    fn chunk(&self, c: usize, (rows, counts): (Rows<'s, u32>, &'s mut [u32])) -> usize {
        let (pos, stride) = (self.pos, rows.width);
        let mut worst = 0usize;
        for k in 0..counts.len() {
            let s = c * CHUNK + k;
            let p = pos[s];
            let row = &mut rows.data[k * stride..(k + 1) * stride];
            let mut cnt = 0usize;
            self.grid.for_each_near(p, self.cell_start, |a, b| {
                for &t in &self.members[a..b] {
                    if t as usize != s && (pos[t as usize] - p).length_squared() < self.cut2 {
                        if cnt < stride {
                            row[cnt] = t;
                        }
                        cnt += 1;
                    }
                }
            });
            counts[k] = cnt.min(stride) as u32;
            worst = worst.max(cnt);
        }
        worst
    }
}
