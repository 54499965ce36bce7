//! Evaluates the four support magnets of the default table the way the plant does, through one
//! dynamic call per stage, for instruction counts (callgrind):
//! `magnet_eval full|plant [N]` calls `MagnetModel::evaluate_all` or
//! `MagnetModel::evaluate_for_plant` N times (default 100 000) on sets of four inputs inside
//! the grid near the operating points of a ride.
use std::hint::black_box;

use maglev_plant::{
    magnet::default_table, magnet::MagnetInput, magnet::MagnetModel, magnet::MagnetOutput,
    magnet::PlantMagnetOutput,
};

/// 256 sets of four inputs: current linkages -2000..3000 A, gaps 1..4 mm, offsets +-2 mm.
fn input_sets() -> Vec<[MagnetInput; 4]> {
    let mut state = 0x9e37_79b9_7f4a_7c15u64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..256)
        .map(|_| {
            std::array::from_fn(|_| MagnetInput {
                current_linkage: -2000.0 + 5000.0 * next(),
                air_gap: 1e-3 + 3e-3 * next(),
                lateral_offset: -2e-3 + 4e-3 * next(),
            })
        })
        .collect()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let plant = match args.get(1).map(String::as_str) {
        Some("full") => false,
        Some("plant") => true,
        _ => panic!("usage: magnet_eval full|plant [N]"),
    };
    let n: usize = args.get(2).map_or(100_000, |s| s.parse().unwrap());
    let table = default_table().model();
    let model: &dyn MagnetModel = black_box(&table);
    let sets = input_sets();
    let mut full = [MagnetOutput::default(); 4];
    let mut part = [PlantMagnetOutput::default(); 4];
    let mut sum = 0.0;
    for k in 0..n {
        let inputs = &sets[k % sets.len()];
        if plant {
            model.evaluate_for_plant(inputs, &mut part).unwrap();
            sum += part[0].dflux_dair_gap;
        } else {
            model.evaluate_all(inputs, &mut full).unwrap();
            sum += full[0].dflux_dair_gap;
        }
    }
    println!("{} evaluations of 4 magnets, checksum {sum:e}", n);
}
