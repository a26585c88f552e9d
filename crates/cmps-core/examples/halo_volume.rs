//! The halo each rank would receive if a case's initial particles were cut into P ranks: the
//! communication volume of docs/scaling.md, measured with the decomposition a parallel run uses.
//!
//! ```sh
//! cargo run --release -p cmps-core --example halo_volume -- cases/spheric2_dam_break_3d.toml \
//!     --set particles.spacing=0.0125 --ranks 2,8,64,512
//! ```
//!
//! `--bin W` places the cuts on a grid of W metres (default: the particle spacing, as a run does).
//! Prints a markdown table: particles per rank, halo copies per rank (mean and largest), the halo
//! over the owned count, the ranks each rank exchanges with (messages per exchange) and the
//! load imbalance of the cut.

use std::path::Path;

use cmps_core::parallel::decomposition::Decomposition;
use cmps_core::scheme::Simulation;
use cmps_core::setup::case::Case;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let path = args.next().ok_or("usage: halo_volume CASE [--set key=value]... [--ranks 2,8,64] [--bin W]")?;
    let mut overrides = Vec::new();
    let mut ranks = vec![2, 4, 8, 16, 64];
    let mut bin = None;
    while let Some(arg) = args.next() {
        let value = args.next().ok_or_else(|| format!("{arg} needs a value"))?;
        match arg.as_str() {
            "--set" => {
                let (key, v) = value.split_once('=').ok_or_else(|| format!("--set {value}: not key=value"))?;
                overrides.push((key.to_string(), v.to_string()));
            }
            "--ranks" => ranks = value.split(',').map(str::parse).collect::<Result<_, _>>()?,
            "--bin" => bin = Some(value.parse()?),
            _ => return Err(format!("unknown argument {arg}").into()),
        }
    }
    let mut case = Case::from_path(Path::new(&path))?.with_overrides(&overrides)?;
    case.locate_files(Path::new(&path));
    match case.domain.dimension {
        2 => table::<2>(&case, &ranks, bin),
        _ => table::<3>(&case, &ranks, bin),
    }
}

fn table<const D: usize>(case: &Case, ranks: &[usize], bin: Option<f64>) -> Result<(), Box<dyn std::error::Error>> {
    let simulation = Simulation::<D>::new(case)?;
    let positions = &simulation.particles.position;
    let radius = case.largest_radius();
    // Cuts on a grid of the particle spacing, as a run places them; `--bin` to try others.
    let bin = bin.unwrap_or(case.particles.spacing);
    println!("{} particles, interaction radius {radius} m, cuts on a grid of {bin} m\n", positions.len());
    println!("| ranks | particles per rank | halo per rank (mean / largest) | halo / owned | ranks exchanged with (mean / largest) | imbalance |");
    println!("|---|---|---|---|---|---|");
    for &p in ranks {
        let decomposition = Decomposition::balance_points(simulation.space(), bin, p, positions)?;
        let mut owned = vec![0u64; p];
        let mut halo = vec![0u64; p];
        let mut partners = vec![vec![false; p]; p];
        for x in positions {
            let owner = decomposition.owner(x);
            owned[owner] += 1;
            decomposition.halo_ranks(x, radius, |r| {
                halo[r] += 1;
                partners[r][owner] = true;
            });
        }
        let partner_counts: Vec<usize> = partners.iter().map(|row| row.iter().filter(|&&b| b).count()).collect();
        let mean = |v: &[u64]| v.iter().sum::<u64>() as f64 / v.len() as f64;
        println!(
            "| {p} | {:.0} | {:.0} / {} | {:.3} | {:.1} / {} | {:.3} |",
            mean(&owned),
            mean(&halo),
            halo.iter().max().unwrap_or(&0),
            halo.iter().sum::<u64>() as f64 / owned.iter().sum::<u64>() as f64,
            partner_counts.iter().sum::<usize>() as f64 / p as f64,
            partner_counts.iter().max().unwrap_or(&0),
            Decomposition::<D>::imbalance(&owned),
        );
    }
    Ok(())
}
