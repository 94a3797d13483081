//! How far each active grain may move before the lists must be rebuilt. The Verlet
//! criterion gives every grain half the skin; with the clearance option, a grain whose
//! row is empty (no grain within the cutoff at the build) gets half its clearance
//! instead. A grain in flight far from the bed then no longer rebuilds the lists of
//! the whole bed every half skin it flies (a 14 m/s rebound did so every 36 us).
//!
//! Why the lists stay complete: a pair missing from the lists stood at least its build
//! distance L apart, L >= the cutoff = 2r + skin, and each grain has moved at most its
//! budget b since, so it is still apart while b_i + b_j <= L - 2r. With b = half the
//! skin that is the Verlet criterion. A grain with an empty row and clearance D (the
//! distance to the nearest other grain at the build, so D <= L for each of its pairs)
//! gets b = (D - 2r) / 2: two such grains sum to at most L - 2r, and one with a
//! half-skin grain to (L - 2r) / 2 + (L - 2r) / 2. Any lower bound on D serves; the one
//! taken is whole cells of the grid around the grain that hold no other grain.

use super::NeighbourList;

/// How many cells around a grain with an empty row are searched for its clearance: a
/// clearance of up to this many cell edges (about 4.5 cm on the paper's grains; a
/// budget of 1.8 cm against the skin's 0.5 mm).
const CLEARANCE_CELLS: usize = 4;

/// The share of the clearance bound a budget uses, so that rounding in the
/// displacement test cannot take a grain past it.
const ROUNDING_MARGIN: f64 = 0.999;

/// The clearance option's lengths (m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(in crate::world) struct Clearance {
    pub skin: f64,
    /// Centre distance at contact, 2r.
    pub contact: f64,
}

impl NeighbourList {
    /// Turns the clearance option on (`Some`) or off, and sets every live slot's
    /// budget for it.
    pub(in crate::world) fn set_clearance(&mut self, c: Option<Clearance>, n_active: usize) {
        self.clearance = c;
        self.refresh_budgets(n_active);
    }

    /// Sets every active slot's budget from the lists as they stand (a function of the
    /// build positions, the grid and the rows alone, so a restored world gets the same
    /// budgets), and half the skin for the sleepers.
    pub(super) fn refresh_budgets(&mut self, n_active: usize) {
        self.drift_scale.clear();
        self.drift_scale.resize(self.anchor.len(), 1.0);
        for s in 0..n_active {
            self.drift_scale[s] = self.drift_scale_of(s);
        }
    }

    /// The factor on active slot s's squared displacement in the half-skin test:
    /// (half skin / budget)^2, 1 where the budget is half the skin.
    pub(super) fn drift_scale_of(&self, s: usize) -> f64 {
        let Some(c) = self.clearance else {
            return 1.0;
        };
        if self.count[s] != 0 {
            return 1.0;
        }
        let cell_of_s = self.grid.index(self.anchor[s]);
        let free = self
            .grid
            .free_cells(self.anchor[s], CLEARANCE_CELLS, |cell| {
                let members = (self.cell_start[cell + 1] - self.cell_start[cell]) as usize;
                members > usize::from(cell == cell_of_s)
            });
        let budget = 0.5 * (free as f64 * self.grid.edge - c.contact) * ROUNDING_MARGIN;
        let half_skin = 0.5 * c.skin;
        if budget <= half_skin {
            1.0
        } else {
            (half_skin / budget).powi(2)
        }
    }

    /// Whether slot s moves on half the skin (the sleep patch keeps only such grains:
    /// a sleeper's budget is half the skin).
    pub(super) fn on_half_skin(&self, s: usize) -> bool {
        self.drift_scale[s] == 1.0
    }
}
