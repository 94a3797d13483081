//! Snapshot: the whole dynamical state of a world between steps, part by part, each
//! part written and read by its own code in the order below (the layout of the bytes
//! in a state file).

use super::books::Books;
use super::cpu::Isa;
use super::forces::{ForceSettings, Forces};
use super::friction::spin::Spin;
use super::grains::Grains;
use super::multirate::Rates;
use super::neighbours::NeighbourList;
pub use super::snapshot_error::SnapshotError;
use super::stages::{Cpu, StageTimes};
use super::step_limit::LiveBound;
use super::{Scratch, World};
use crate::model::contact::{Arithmetic, NormalModel};
use crate::model::friction::FrictionModel;
use crate::model::Params;
use crate::store::{Decoder, Encoder};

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
    /// The tangential-contact option, when on; its spins and springs (`spin`) follow
    /// the other parts in the file (a frictionless snapshot ends before).
    pub friction: Option<FrictionModel>,
    spin: Spin,
    /// The multirate state, when on; written last (a single-rate snapshot ends before).
    rates: Option<Rates>,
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
            self.spin.encode(e);
        }
        // Only another law than the paper's is named, so a paper snapshot keeps its
        // bytes and older ones read as before.
        if !self.forces.normal.is_paper() {
            self.forces.normal.encode(e);
        }
        // Rolling resistance last, for the same reason (see `decode_rolling`).
        if let Some(model) = self.friction.filter(|m| m.rolling.is_some()) {
            model.encode_rolling(e);
            self.spin.encode_rolls(e);
        }
        // Multirate last, for the same reason (see `decode_multirate`).
        if let Some(r) = &self.rates {
            r.encode(e);
        }
    }

    /// Reads the multirate state, the part a snapshot of a world with rates ends with
    /// (whoever reads it knows from its own options whether the option is on).
    pub fn decode_multirate(&mut self, d: &mut Decoder) -> Result<(), SnapshotError> {
        self.rates = Some(Rates::decode(d, self.grains.len())?);
        Ok(())
    }

    /// Reads the rolling law and the rolling displacements, the part a snapshot of a
    /// frictional world with rolling resistance ends with (whoever reads it knows from
    /// its own options whether the option is on).
    pub fn decode_rolling(&mut self, d: &mut Decoder) -> Result<(), SnapshotError> {
        let model = self.friction.as_mut().ok_or(SnapshotError::Spin(
            "rolling resistance in a frictionless snapshot",
        ))?;
        model.decode_rolling(d)?;
        model.validate()?;
        self.spin.decode_rolls(d)
    }

    /// Reads a snapshot of a frictionless world (see [`WorldSnapshot::decode_for`]).
    pub fn decode(d: &mut Decoder) -> Result<WorldSnapshot, SnapshotError> {
        WorldSnapshot::decode_for(d, false)
    }

    /// Reads a snapshot of the paper's normal law, with the friction part when
    /// `frictional` (see [`WorldSnapshot::decode_with`]).
    pub fn decode_for(d: &mut Decoder, frictional: bool) -> Result<WorldSnapshot, SnapshotError> {
        WorldSnapshot::decode_with(d, frictional, false)
    }

    /// Reads a snapshot, with the friction part when `frictional` and the name of its
    /// normal law when `named_law` (whoever reads the snapshot knows from its own
    /// options whether the friction option is on and the law is another than the
    /// paper's).
    pub fn decode_with(
        d: &mut Decoder,
        frictional: bool,
        named_law: bool,
    ) -> Result<WorldSnapshot, SnapshotError> {
        let params = Params::decode(d)?;
        let mut forces = ForceSettings::decode(d)?;
        let books = Books::decode(d)?;
        if !d.bool()? {
            return Err(SnapshotError::ListsNotBuilt);
        }
        let grains = Grains::decode(d)?;
        let lists = NeighbourList::decode(d, &grains)?;
        let bound = LiveBound::decode(d)?;
        let (friction, spin) = if frictional {
            let model = FrictionModel::decode(d)?;
            model.validate()?;
            (Some(model), Spin::decode(d, grains.len())?)
        } else {
            (None, Spin::default())
        };
        if named_law {
            forces.normal = NormalModel::decode(d)?.ok_or(SnapshotError::UnknownLaw)?;
            forces.normal.validate()?;
        }
        Ok(WorldSnapshot {
            friction,
            spin,
            params,
            forces,
            books,
            grains,
            lists,
            bound,
            rates: None,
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
            spin: self.spin.clone(),
            rates: self.rates.clone(),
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
            spin: s.spin,
            params: s.params,
            books: s.books,
            grains,
            lists,
            bound: s.bound,
            rates: s.rates,
            // The machine's, not the snapshot's: a restored world may run elsewhere.
            isa: Isa::detect(),
            arithmetic: Arithmetic::F64,
            stages: Cpu,
            times: StageTimes::default(),
            scratch: Scratch::default(),
        })
    }
}
