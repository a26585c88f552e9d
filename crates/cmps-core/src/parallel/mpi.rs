//! The MPI transport (cargo feature `mpi`): rsmpi over the system's MPI library.
//!
//! Everything a rank sends another goes through two collectives: an all-to-all of message
//! lengths and then of the messages themselves ([`Mpi::exchange`]), and a sum over ranks
//! ([`Mpi::sum`]) for the histograms that place the cuts and for counts. Which particles go
//! where is decided by [`super::halo`] and [`super::decomposition`], the same code that the
//! one-process tests check against brute force.

use mpi::collective::SystemOperation;
use mpi::datatype::{Partition, PartitionMut};
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;

use crate::model::particles::Vector;
use crate::model::space::Space;
use crate::parallel::decomposition::{Decomposition, DecompositionError, local_histogram};

/// The world communicator of an MPI job, initialised once per process.
pub struct Mpi {
    world: SimpleCommunicator,
    // Finalises MPI when dropped, after `world` (fields drop in order).
    _universe: mpi::environment::Universe,
}

impl Mpi {
    /// Initialises MPI; `None` if it was initialised already in this process.
    ///
    /// MPI is called from the main thread only, while rayon's threads compute (the `Funneled`
    /// level). A panic on any rank aborts the whole job: the other ranks would otherwise wait in
    /// their next collective for ever.
    pub fn initialize() -> Option<Self> {
        let (universe, _) = mpi::initialize_with_threading(mpi::Threading::Funneled)?;
        let world = universe.world();
        let report = std::panic::take_hook();
        std::panic::set_hook(Box::new(move |info| {
            report(info);
            SimpleCommunicator::world().abort(1);
        }));
        Some(Self { world, _universe: universe })
    }

    pub fn rank(&self) -> usize {
        self.world.rank() as usize
    }

    pub fn size(&self) -> usize {
        self.world.size() as usize
    }

    /// Sends `outgoing[r]` to rank r for every r and returns what each rank sent this one,
    /// indexed by the sender. Every rank must call it.
    pub fn exchange(&self, outgoing: &[Vec<f64>]) -> Vec<Vec<f64>> {
        let size = self.size();
        assert_eq!(outgoing.len(), size, "one message per rank");
        let send_counts: Vec<i32> = outgoing.iter().map(|m| count(m.len())).collect();
        let mut receive_counts = vec![0i32; size];
        self.world.all_to_all_into(&send_counts[..], &mut receive_counts[..]);
        let send: Vec<f64> = outgoing.concat();
        let send_displacements = displacements(&send_counts);
        let receive_displacements = displacements(&receive_counts);
        let total: usize = receive_counts.iter().map(|&c| c as usize).sum();
        // MPI's displacements are i32 too: both sides' totals must fit.
        count(send.len());
        count(total);
        let mut receive = vec![0.0f64; total];
        {
            let partition = Partition::new(&send[..], &send_counts[..], &send_displacements[..]);
            let mut into = PartitionMut::new(&mut receive[..], &receive_counts[..], &receive_displacements[..]);
            self.world.all_to_all_varcount_into(&partition, &mut into);
        }
        receive_displacements
            .iter()
            .zip(&receive_counts)
            .map(|(&at, &len)| receive[at as usize..(at + len) as usize].to_vec())
            .collect()
    }

    /// Ends every rank of the job with exit status `code`.
    pub fn abort(&self, code: i32) -> ! {
        self.world.abort(code)
    }

    /// The communicator of every rank, for the distributed pressure solve.
    pub fn world(&self) -> &SimpleCommunicator {
        &self.world
    }

    /// The largest `x` over every rank.
    pub fn max(&self, x: f64) -> f64 {
        let mut total = 0.0;
        self.world.all_reduce_into(&x, &mut total, SystemOperation::max());
        total
    }

    /// The element-wise sum of `x` over every rank, in place.
    pub fn sum_f64(&self, x: &mut [f64]) {
        let local = x.to_vec();
        self.world.all_reduce_into(&local[..], x, SystemOperation::sum());
    }

    /// The element-wise sum of `local` over every rank.
    pub fn sum(&self, local: &[u64]) -> Vec<u64> {
        let mut total = vec![0u64; local.len()];
        self.world.all_reduce_into(local, &mut total[..], SystemOperation::sum());
        total
    }

    /// Cuts `space` for this job's ranks from every rank's `positions` (its own particles):
    /// the same cuts on every rank.
    pub fn balance<const D: usize>(&self, space: &Space<D>, cell: f64, positions: &[Vector<D>]) -> Result<Decomposition<D>, DecompositionError> {
        Decomposition::balance(space, cell, self.size(), &mut |region, axis, bins| {
            self.sum(&local_histogram(space, positions, region, axis, bins, cell))
        })
    }
}

/// A message length as MPI's count.
///
/// # Panics
/// For 2³¹ numbers or more, beyond what one MPI call sends (the job is aborted, see
/// [`Mpi::initialize`]).
fn count(len: usize) -> i32 {
    i32::try_from(len).expect("a message of fewer than 2^31 numbers")
}

/// The offsets of consecutive messages of `counts`.
fn displacements(counts: &[i32]) -> Vec<i32> {
    counts
        .iter()
        .scan(0i32, |at, &c| {
            let start = *at;
            *at += c;
            Some(start)
        })
        .collect()
}
