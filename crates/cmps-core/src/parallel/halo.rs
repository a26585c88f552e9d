//! What ranks send each other: the halo copies a rank needs around its region, and the
//! particles that move into another rank's region (migration).
//!
//! Every particle carries a global id, kept through every move, so that a rank's particles are
//! those of the one-process run under other indices. A rank keeps the particles it owns
//! ([`Owned`]); before a neighbour-based stage it receives from the other ranks every particle
//! within the interaction radius of its region and holds both in one set sorted by global id
//! ([`Local`]). Sorted so, the neighbour search visits the neighbours of an owned particle in
//! the one-process order (cell by cell, increasing index within a cell), and a sum over them is
//! the one-process sum, bit for bit.
//!
//! A particle travels as a record of f64: its id (the u64's bits), then every field of the field
//! list ([`FIELDS`]) in order, vectors as D numbers, kinds and flags as small integers. Which rank
//! sends what is decided here, the same on one process and across ranks; the exchange itself
//! is the transport's (an MPI all-to-all, or a transposition in tests).

use crate::model::fields::{Column, ColumnMut, Element, FIELDS};
use crate::model::particles::{Kind, Particles};
use crate::parallel::decomposition::Decomposition;

/// The particles a rank owns, with their global ids.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Owned<const D: usize> {
    pub particles: Particles<D>,
    pub id: Vec<u64>,
}

/// A rank's particles and its halo copies, sorted by global id.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Local<const D: usize> {
    pub particles: Particles<D>,
    pub id: Vec<u64>,
    /// Whether the rank owns the particle (`false`: a halo copy).
    pub owned: Vec<bool>,
}

/// f64 numbers in one particle's record.
pub fn record_len<const D: usize>() -> usize {
    1 + FIELDS
        .iter()
        .map(|f| match f.element {
            Element::Vector => D,
            Element::Scalar | Element::Code | Element::Flag => 1,
        })
        .sum::<usize>()
}

/// Appends particle `i`'s record to `out`.
fn pack<const D: usize>(particles: &Particles<D>, id: u64, i: usize, out: &mut Vec<f64>) {
    out.push(f64::from_bits(id));
    for column in particles.columns() {
        match column {
            Column::Vector(v) => out.extend(v[i].iter()),
            Column::Scalar(v) => out.push(v[i]),
            Column::Code(v) => out.push(f64::from(v[i].code())),
            Column::Flag(v) => out.push(f64::from(u8::from(v[i]))),
        }
    }
}

/// Appends the particles of `records` (whole records) to `particles` and their ids to `ids`.
///
/// # Panics
/// If a record is damaged (a length that is not a whole number of records, an unknown kind):
/// records come from this module's [`pack`] on another rank of the same build.
fn unpack<const D: usize>(records: &[f64], particles: &mut Particles<D>, ids: &mut Vec<u64>) {
    let len = record_len::<D>();
    assert_eq!(records.len() % len, 0, "a message of {} numbers is not whole records of {len}", records.len());
    for record in records.chunks_exact(len) {
        ids.push(record[0].to_bits());
        let mut at = 1;
        for column in particles.columns_mut() {
            match column {
                ColumnMut::Vector(v) => {
                    v.push(crate::model::particles::Vector::<D>::from_column_slice(&record[at..at + D]));
                    at += D;
                }
                ColumnMut::Scalar(v) => {
                    v.push(record[at]);
                    at += 1;
                }
                ColumnMut::Code(v) => {
                    v.push(Kind::from_code(record[at] as u8).expect("a kind code packed by this build"));
                    at += 1;
                }
                ColumnMut::Flag(v) => {
                    v.push(record[at] != 0.0);
                    at += 1;
                }
            }
        }
    }
}

impl<const D: usize> Owned<D> {
    /// The particles `ids` are the global ids of.
    pub fn new(particles: Particles<D>, id: Vec<u64>) -> Self {
        assert_eq!(particles.len(), id.len(), "one id per particle");
        Self { particles, id }
    }

    /// The records to send to each rank (indexed by rank) for its halo: every owned particle
    /// within `radius` of the rank's region. `rank` is this rank, whose particles must all lie in
    /// its region (migrated since they last moved or the cuts changed).
    ///
    /// # Panics
    /// If a particle lies in another rank's region: its owner would never receive it.
    pub fn halo_outgoing(&self, decomposition: &Decomposition<D>, rank: usize, radius: f64) -> Vec<Vec<f64>> {
        self.halo_sends(decomposition, rank, radius).iter().map(|sends| records(&self.particles, &self.id, sends)).collect()
    }

    /// The indices of the owned particles that [`Self::halo_outgoing`] sends each rank.
    ///
    /// # Panics
    /// As [`Self::halo_outgoing`].
    pub fn halo_sends(&self, decomposition: &Decomposition<D>, rank: usize, radius: f64) -> Vec<Vec<usize>> {
        let mut sends = vec![Vec::new(); decomposition.ranks()];
        for (i, x) in self.particles.position.iter().enumerate() {
            let owner = decomposition.owner(x);
            assert_eq!(owner, rank, "particle {} lies in rank {owner}'s region: migrate before the halo", self.id[i]);
            decomposition.halo_ranks(x, radius, |to| sends[to].push(i));
        }
        sends
    }

    /// Takes out the particles that `rank`'s region no longer holds and returns their records,
    /// indexed by the rank that owns them now.
    pub fn take_leaving(&mut self, decomposition: &Decomposition<D>, rank: usize) -> Vec<Vec<f64>> {
        let mut outgoing = vec![Vec::new(); decomposition.ranks()];
        let owner: Vec<usize> = self.particles.position.iter().map(|x| decomposition.owner(x)).collect();
        for (i, &o) in owner.iter().enumerate() {
            if o != rank {
                pack(&self.particles, self.id[i], i, &mut outgoing[o]);
            }
        }
        let keep: Vec<bool> = owner.iter().map(|&o| o == rank).collect();
        self.particles.retain(&keep);
        let mut k = keep.iter();
        self.id.retain(|_| *k.next().unwrap_or(&true));
        outgoing
    }

    /// Adds the particles that arrived (one message per sending rank), keeping the ids sorted.
    pub fn receive(&mut self, incoming: &[Vec<f64>]) {
        (*self, _) = std::mem::take(self).joined(incoming);
    }

    /// This rank's particles and the halo that arrived (one message per sending rank), sorted
    /// by global id.
    pub fn with_halo(&self, incoming: &[Vec<f64>]) -> Local<D> {
        let owned_count = self.id.len();
        let (all, order) = self.clone().joined(incoming);
        Local { particles: all.particles, id: all.id, owned: order.iter().map(|&k| k < owned_count).collect() }
    }

    /// These particles and those of `incoming` (one message per sending rank), sorted by id,
    /// with the order that sorted them: entry k is the index before sorting, these particles
    /// first, then the messages' in turn.
    fn joined(mut self, incoming: &[Vec<f64>]) -> (Self, Vec<usize>) {
        for message in incoming {
            unpack(message, &mut self.particles, &mut self.id);
        }
        let order = sorted_order(&self.id);
        let sorted = Self { particles: permuted(&self.particles, &order), id: order.iter().map(|&k| self.id[k]).collect() };
        (sorted, order)
    }
}

/// The records of particles `indices` (with their ids), in that order.
pub fn records<const D: usize>(particles: &Particles<D>, ids: &[u64], indices: &[usize]) -> Vec<f64> {
    let mut out = Vec::with_capacity(indices.len() * record_len::<D>());
    for &i in indices {
        pack(particles, ids[i], i, &mut out);
    }
    out
}

/// Writes the particles of `records` over particles `at` (in that order), which must be the
/// same particles: `ids[at[k]]` is the id of record k.
///
/// # Panics
/// If a record's id is not that of the particle it would overwrite, or the counts differ:
/// the halo this refreshes is not the one the records were sent for.
pub fn overwrite<const D: usize>(particles: &mut Particles<D>, ids: &[u64], at: &[usize], records: &[f64]) {
    let mut arrived = Particles::<D>::default();
    let mut arrived_ids = Vec::with_capacity(at.len());
    unpack(records, &mut arrived, &mut arrived_ids);
    assert_eq!(arrived_ids.len(), at.len(), "{} records for {} halo copies", arrived_ids.len(), at.len());
    for (k, &i) in at.iter().enumerate() {
        assert_eq!(arrived_ids[k], ids[i], "a record for particle {} arrived for {}", arrived_ids[k], ids[i]);
        particles.copy_from(i, &arrived, k);
    }
}

/// The indices of `ids` in increasing id.
fn sorted_order(ids: &[u64]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..ids.len()).collect();
    order.sort_unstable_by_key(|&k| ids[k]);
    order
}

/// The particles `order[0]`, `order[1]`, … of `particles`.
fn permuted<const D: usize>(particles: &Particles<D>, order: &[usize]) -> Particles<D> {
    let mut out = Particles::<D>::default();
    let mut records = Vec::with_capacity(order.len() * record_len::<D>());
    for &k in order {
        pack(particles, 0, k, &mut records);
    }
    unpack(&records, &mut out, &mut Vec::new());
    out
}

/// What each rank receives when every rank sends `outgoing[rank]` (indexed by destination):
/// `incoming[rank][from] = outgoing[from][rank]`. The exchange of ranks that share one process.
pub fn transpose(outgoing: Vec<Vec<Vec<f64>>>) -> Vec<Vec<Vec<f64>>> {
    let ranks = outgoing.len();
    let mut incoming = vec![vec![Vec::new(); ranks]; ranks];
    for (from, messages) in outgoing.into_iter().enumerate() {
        for (to, message) in messages.into_iter().enumerate() {
            incoming[to][from] = message;
        }
    }
    incoming
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::neighbour::{CellGrid, NeighbourList, brute_force};
    use crate::model::particles::Vector;
    use crate::model::space::Space;
    use crate::model::weight::w;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// A cloud with every field set to something particle-specific.
    fn cloud<const D: usize>(n: usize, space: &Space<D>, seed: u64) -> Particles<D> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut p = Particles::<D>::default();
        for i in 0..n {
            let x = Vector::<D>::from_fn(|k, _| rng.random_range(space.min[k]..space.max[k]));
            let u = Vector::<D>::from_fn(|_, _| rng.random_range(-1.0..1.0));
            p.push(x, u, Kind::ALL[i % 3]);
            p.pressure[i] = rng.random_range(0.0..1e4);
            p.number_density[i] = i as f64;
            p.free_surface[i] = i % 5 == 0;
        }
        p
    }

    /// Splits `particles` among the ranks of `decomposition` by owner.
    fn scatter<const D: usize>(particles: &Particles<D>, decomposition: &Decomposition<D>) -> Vec<Owned<D>> {
        let mut ranks: Vec<Owned<D>> = vec![Owned::default(); decomposition.ranks()];
        let mut records = vec![Vec::new(); decomposition.ranks()];
        for (i, x) in particles.position.iter().enumerate() {
            pack(particles, i as u64, i, &mut records[decomposition.owner(x)]);
        }
        for (rank, records) in ranks.iter_mut().zip(records) {
            rank.receive(&[records]);
        }
        ranks
    }

    fn locals<const D: usize>(ranks: &[Owned<D>], decomposition: &Decomposition<D>, radius: f64) -> Vec<Local<D>> {
        let incoming = transpose(ranks.iter().enumerate().map(|(rank, r)| r.halo_outgoing(decomposition, rank, radius)).collect());
        ranks.iter().zip(&incoming).map(|(rank, incoming)| rank.with_halo(incoming)).collect()
    }

    /// Each rank's neighbour lists of its own particles, by global id, against the one-process
    /// brute force; and the number density summed over them against the one-process sum.
    fn check_against_one_process<const D: usize>(particles: &Particles<D>, space: &Space<D>, ranks: usize, radius: f64) {
        let oracle = brute_force(&particles.position, space, radius);
        let grid = CellGrid::build(&particles.position, space, radius);
        let list = NeighbourList::build(&particles.position, space, &grid, radius);
        let density = |p: &Particles<D>, list: &NeighbourList, i: usize| -> f64 {
            list.of(i).iter().map(|&j| w(space.displacement(&p.position[i], &p.position[j]).norm(), radius)).sum()
        };
        let decomposition = Decomposition::balance_points(space, radius, ranks, &particles.position).unwrap();
        let owned = scatter(particles, &decomposition);
        assert_eq!(owned.iter().map(|r| r.id.len()).sum::<usize>(), particles.len(), "every particle owned once");
        for (rank, local) in locals(&owned, &decomposition, radius).iter().enumerate() {
            let grid = CellGrid::build(&local.particles.position, space, radius);
            let local_list = NeighbourList::build(&local.particles.position, space, &grid, radius);
            for i in (0..local.id.len()).filter(|&i| local.owned[i]) {
                let global = local.id[i] as usize;
                let mut found: Vec<usize> = local_list.of(i).iter().map(|&j| local.id[j] as usize).collect();
                found.sort_unstable();
                assert_eq!(found, oracle[global], "{ranks} ranks: neighbours of particle {global} on rank {rank}");
                assert_eq!(local.particles.pressure[i], particles.pressure[global], "fields travel with the particle");
                assert_eq!(
                    density(&local.particles, &local_list, i).to_bits(),
                    density(particles, &list, global).to_bits(),
                    "{ranks} ranks: the number density of particle {global} differs from one process"
                );
            }
        }
    }

    #[test]
    fn halo_neighbourhoods_are_the_one_process_ones_2d_and_3d_periodic() {
        let space2 = Space::new(Vector::<2>::new(-0.2, 0.0), Vector::<2>::new(1.0, 0.5), [true, false]);
        let p2 = cloud(1500, &space2, 7);
        for ranks in [1, 2, 3, 5, 8] {
            check_against_one_process(&p2, &space2, ranks, 0.062);
        }
        let space3 = Space::new(Vector::<3>::zeros(), Vector::<3>::new(0.8, 0.5, 0.4), [true, false, true]);
        let p3 = cloud(2500, &space3, 8);
        for ranks in [2, 3, 7] {
            check_against_one_process(&p3, &space3, ranks, 0.093);
        }
    }

    #[test]
    fn migration_keeps_every_particle_once_with_its_fields() {
        let space = Space::new(Vector::<2>::zeros(), Vector::<2>::new(1.0, 0.5), [true, false]);
        let original = cloud(1200, &space, 9);
        let mut rng = ChaCha8Rng::seed_from_u64(10);
        let mut decomposition = Decomposition::balance_points(&space, 0.05, 3, &original.position).unwrap();
        let mut ranks = scatter(&original, &decomposition);
        let mut expected = original.clone();
        for round in 0..30 {
            // Every particle drifts along x (periodic) and jitters in y; the decomposition is
            // rebalanced every tenth round from the ranks' own histograms.
            let shift: Vec<Vector<2>> = (0..original.len()).map(|_| Vector::<2>::new(0.03, rng.random_range(-0.01..0.01))).collect();
            let move_to = |x: &mut Vector<2>, s: &Vector<2>| {
                *x += s;
                x[1] = x[1].clamp(0.0, 0.5);
                assert!(space.wrap(x));
            };
            for (x, s) in expected.position.iter_mut().zip(&shift) {
                move_to(x, s);
            }
            for rank in &mut ranks {
                for (x, &id) in rank.particles.position.iter_mut().zip(&rank.id) {
                    move_to(x, &shift[id as usize]);
                }
            }
            if round % 10 == 9 {
                decomposition = Decomposition::balance(&space, 0.05, 3, &mut |region, axis, bins| {
                    let mut sum = vec![0; bins];
                    for rank in &ranks {
                        let counts = crate::parallel::decomposition::local_histogram(&space, &rank.particles.position, region, axis, bins, 0.05);
                        sum.iter_mut().zip(counts).for_each(|(s, c)| *s += c);
                    }
                    sum
                })
                .unwrap();
            }
            let outgoing = ranks.iter_mut().enumerate().map(|(r, rank)| rank.take_leaving(&decomposition, r)).collect();
            for (rank, incoming) in ranks.iter_mut().zip(transpose(outgoing)) {
                rank.receive(&incoming);
            }
            let mut seen = vec![0u32; original.len()];
            for (r, rank) in ranks.iter().enumerate() {
                for (i, &id) in rank.id.iter().enumerate() {
                    seen[id as usize] += 1;
                    let x = rank.particles.position[i];
                    assert_eq!(decomposition.owner(&x), r, "round {round}: particle {id} on rank {r} lies in another region");
                    assert_eq!(x, expected.position[id as usize], "round {round}: particle {id} moved wrongly");
                    assert_eq!(rank.particles.velocity[i], original.velocity[id as usize], "its velocity travels with it");
                    assert_eq!(rank.particles.kind[i], original.kind[id as usize]);
                    assert_eq!(rank.particles.free_surface[i], original.free_surface[id as usize]);
                }
            }
            assert!(seen.iter().all(|&s| s == 1), "round {round}: a particle lost or duplicated");
        }
    }

    #[test]
    fn a_record_holds_the_id_and_every_field() {
        assert_eq!(record_len::<2>(), 1 + 2 + 2 + 1 + 1 + 1 + 1);
        assert_eq!(record_len::<3>(), 1 + 3 + 3 + 1 + 1 + 1 + 1);
    }
}
