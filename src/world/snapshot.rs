//! Snapshot: the whole dynamical state of a world between steps, part by part, each
//! part written and read by its own code in the order below (the layout of the bytes
//! in a state file).

use super::books::Books;
use super::cpu::Isa;
use super::forces::{ForceSettings, Forces};
use super::friction::spin::Spin;
use super::grains::Grains;
use super::neighbours::NeighbourList;
use super::step_limit::LiveBound;
use super::{Scratch, World};
use crate::model::friction::FrictionModel;
use crate::model::{ParamError, Params};
use crate::store::{CodecError, Decoder, Encoder};
use thiserror::Error;

/// Why a world snapshot was refused.
#[derive(Debug, Error)]
pub enum SnapshotError {
    /// The payload ended early or held a malformed value.
    #[error(transparent)]
    Payload(#[from] CodecError),
    #[error(transparent)]
    Params(#[from] ParamError),
    #[error("world snapshot of {n} grains has arrays of lengths {lens:?}")]
    ArrayLengths { n: usize, lens: [usize; 6] },
    #[error("world snapshot: grain id {0} repeated or out of range")]
    GrainId(u32),
    #[error("world snapshot: unknown grain status")]
    UnknownStatus,
    #[error("world snapshot: a grid of other than 4 numbers")]
    GridSize,
    #[error("world snapshot: neighbour lists: {0}")]
    Lists(&'static str),
    /// A world builds its lists at once, so every snapshot it writes says they are built.
    #[error("world snapshot: neighbour lists marked as not built")]
    ListsNotBuilt,
    #[error("world snapshot: spins and tangential springs: {0}")]
    Spin(&'static str),
}

/// The whole dynamical state of a [`World`], taken between steps: restoring it with
/// [`World::restore`] continues the run bit for bit (same slot order, same neighbour
/// lists, same accelerations), so a killed run resumed from a snapshot equals one that
/// never stopped.
#[derive(Clone, Debug, PartialEq)]
pub struct WorldSnapshot {
    pub params: Params,
    forces: ForceSettings,
    books: Books,
    grains: Grains,
    /// The neighbour lists and cell grid as they stand (after in-place wakes they are
    /// not what a fresh build would give, so they are kept, not rebuilt).
    lists: NeighbourList,
    bound: LiveBound,
    /// The tangential-contact option, when on; its spins and springs are in `grains`
    /// and follow the other parts in the file (a frictionless snapshot ends before).
    pub friction: Option<FrictionModel>,
}

impl WorldSnapshot {
    pub fn encode(&self, e: &mut Encoder) {
        self.params.encode(e);
        self.forces.encode(e);
        self.books.encode(e);
        // The lists are built: a world builds them at once.
        e.bool(true);
        self.grains.encode(e);
        self.lists.encode(e);
        self.bound.encode(e);
        if let Some(model) = &self.friction {
            model.encode(e);
            self.grains.spin.encode(e);
        }
    }

    /// Reads a snapshot of a frictionless world (see [`WorldSnapshot::decode_for`]).
    pub fn decode(d: &mut Decoder) -> Result<WorldSnapshot, SnapshotError> {
        WorldSnapshot::decode_for(d, false)
    }

    /// Reads a snapshot, with the friction part when `frictional` (whoever reads the
    /// snapshot knows from its own options whether the option is on).
    pub fn decode_for(d: &mut Decoder, frictional: bool) -> Result<WorldSnapshot, SnapshotError> {
        let params = Params::decode(d)?;
        let forces = ForceSettings::decode(d)?;
        let books = Books::decode(d)?;
        if !d.bool()? {
            return Err(SnapshotError::ListsNotBuilt);
        }
        let mut grains = Grains::decode(d)?;
        let lists = NeighbourList::decode(d, &grains)?;
        let bound = LiveBound::decode(d)?;
        let friction = if frictional {
            let model = FrictionModel::decode(d)?;
            model.validate()?;
            grains.spin = Spin::decode(d, grains.len())?;
            Some(model)
        } else {
            None
        };
        Ok(WorldSnapshot {
            friction,
            params,
            forces,
            books,
            grains,
            lists,
            bound,
        })
    }
}

impl World {
    /// The state now (see [`WorldSnapshot`]).
    pub fn snapshot(&self) -> WorldSnapshot {
        WorldSnapshot {
            params: self.params.clone(),
            forces: self.forces.settings(&self.params),
            books: self.books,
            grains: self.grains.clone(),
            lists: self.lists.stored(),
            bound: self.bound,
            friction: self.friction,
        }
    }

    /// The world a snapshot was taken of, lists and slot order included, so it steps
    /// on exactly as the world it was taken of would have.
    pub fn restore(s: WorldSnapshot) -> Result<World, SnapshotError> {
        s.params.validate()?;
        let (mut grains, mut lists) = (s.grains, s.lists);
        lists.check(lists.grid.to_numbers(), grains.ids.len(), grains.n_active)?;
        grains.index_ids();
        lists.index(grains.len(), grains.n_active);
        Ok(World {
            forces: Forces::new(&s.params, s.forces),
            friction: s.friction,
            params: s.params,
            books: s.books,
            grains,
            lists,
            bound: s.bound,
            // The machine's, not the snapshot's: a restored world may run elsewhere.
            isa: Isa::detect(),
            scratch: Scratch::default(),
        })
    }
}
