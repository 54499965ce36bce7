//! The runs of a study: every run's parameter values and noise seed, a function of the study
//! and the run's index alone (never of threads, shards or the order runs finish in).

use rand_xoshiro::rand_core::{RngCore, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use statrs::distribution::{ContinuousCDF, Normal};

use crate::error::StudyError;
use crate::study::{DesignFormat, Distribution, Study, Values};

/// One run of a study.
#[derive(Debug, Clone, PartialEq)]
pub struct RunPlan {
    /// Index in the design, from 0.
    pub index: u64,
    /// The value of every parameter, in the study's order.
    pub values: Vec<f64>,
    /// The seed of the scenario's sensor noise.
    pub seed: u64,
}

/// The design of a study laid out: what [`Design::run`] needs beyond the study.
#[derive(Debug, Clone)]
pub struct Design {
    study: Study,
    /// Latin hypercube: per parameter, the stratum of every run.
    strata: Vec<Vec<u32>>,
    /// The noise seed of a grid's runs (the base scenario's).
    base_seed: u64,
}

/// The most runs of a Latin hypercube (its strata are kept in memory, 4 bytes per run and
/// parameter).
pub const MAX_LATIN_HYPERCUBE_RUNS: u64 = 1_000_000;

impl Design {
    /// Lays out the design of `study`.
    pub fn new(study: &Study) -> Result<Design, StudyError> {
        let base_seed = study.scenario.get("seed").and_then(|s| s.as_u64()).unwrap_or(1);
        let mut strata = Vec::new();
        if let DesignFormat::LatinHypercube { runs, seed } = study.design {
            if runs > MAX_LATIN_HYPERCUBE_RUNS {
                return Err(StudyError::Design(format!(
                    "{}: field `design.latin_hypercube.runs`: a Latin hypercube of {runs} runs; at \
                     most {MAX_LATIN_HYPERCUBE_RUNS} are supported (its strata are kept in \
                     memory; use monte_carlo beyond)",
                    study.file.display()
                )));
            }
            for j in 0..study.parameters.len() {
                let mut rng = rng(seed ^ 0x5354_5241_5441, j as u64);
                let mut order: Vec<u32> = (0..runs as u32).collect();
                // Fisher-Yates.
                for i in (1..order.len()).rev() {
                    let k = (rng.next_u64() % (i as u64 + 1)) as usize;
                    order.swap(i, k);
                }
                strata.push(order);
            }
        }
        Ok(Design { study: study.clone(), strata, base_seed })
    }

    /// Number of runs.
    pub fn len(&self) -> u64 {
        self.study.runs()
    }

    /// True for a design without runs (never: a study has at least one).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The run with `index` (< [`Self::len`]).
    pub fn run(&self, index: u64) -> RunPlan {
        let parameters = &self.study.parameters;
        match self.study.design {
            DesignFormat::Grid => {
                // Mixed radix, the last parameter fastest.
                let mut rest = index;
                let mut values = vec![0.0; parameters.len()];
                for (slot, p) in values.iter_mut().zip(parameters).rev() {
                    let Values::List(list) = &p.values else { unreachable!("grid values") };
                    let n = list.len() as u64;
                    *slot = list[(rest % n) as usize];
                    rest /= n;
                }
                RunPlan { index, values, seed: self.base_seed }
            }
            DesignFormat::MonteCarlo { runs, seed }
            | DesignFormat::LatinHypercube { runs, seed } => {
                let mut rng = rng(seed, index);
                let noise_seed = rng.next_u64();
                let values = parameters
                    .iter()
                    .enumerate()
                    .map(|(j, p)| {
                        let Values::Sampled(d) = p.values else { unreachable!("sampled values") };
                        let u = open_unit(&mut rng);
                        let u = match self.strata.get(j) {
                            Some(strata) => (strata[index as usize] as f64 + u) / runs as f64,
                            None => u,
                        };
                        whole_if(p.integer, quantile(d, u))
                    })
                    .collect();
                RunPlan { index, values, seed: noise_seed }
            }
        }
    }
}

/// One of the values a design's check looks at before its first run ([`Design::extremes`]).
#[derive(Debug, Clone, PartialEq)]
pub enum Extreme {
    /// A run of a grid: every parameter at its first, smallest or largest value.
    Run(u64),
    /// Values a sampling design can draw: parameters at the ends of their distributions.
    Values(Vec<f64>),
}

impl Design {
    /// The few runs or values that a study checks before its first run, so that a design of
    /// millions of runs starts at once and still refuses at the start what is out of range:
    /// every parameter at its smallest and at its largest value (a grid's list; a
    /// distribution's bounds, or for a normal the farthest value a draw can reach, 8.29
    /// standard deviations below its mean and 8.21 above), all together and each alone with the others at their first
    /// (grid) or median (sampling) value. Every run is checked again as it starts.
    pub fn extremes(&self) -> Vec<Extreme> {
        let parameters = &self.study.parameters;
        let mut extremes = Vec::new();
        match self.study.design {
            DesignFormat::Grid => {
                let lists: Vec<&Vec<f64>> = parameters
                    .iter()
                    .map(|p| match &p.values {
                        Values::List(list) => list,
                        Values::Sampled(_) => unreachable!("grid values"),
                    })
                    .collect();
                let at = |pick: fn(&[f64]) -> usize| -> Vec<usize> {
                    lists.iter().map(|list| pick(list)).collect()
                };
                let (lowest, highest) = (at(position_of_min), at(position_of_max));
                let index = |digits: &[usize]| {
                    digits
                        .iter()
                        .zip(&lists)
                        .fold(0u64, |n, (&d, list)| n * list.len() as u64 + d as u64)
                };
                let mut candidates = vec![index(&lowest), index(&highest)];
                for j in 0..lists.len() {
                    for end in [&lowest, &highest] {
                        let mut digits = vec![0; lists.len()];
                        digits[j] = end[j];
                        candidates.push(index(&digits));
                    }
                }
                candidates.sort_unstable();
                candidates.dedup();
                extremes.extend(candidates.into_iter().map(Extreme::Run));
            }
            DesignFormat::MonteCarlo { .. } | DesignFormat::LatinHypercube { .. } => {
                let distributions: Vec<Distribution> = parameters
                    .iter()
                    .map(|p| match p.values {
                        Values::Sampled(d) => d,
                        Values::List(_) => unreachable!("sampled values"),
                    })
                    .collect();
                let (u_low, u_high) = (SMALLEST_UNIT, LARGEST_UNIT);
                let value = |j: usize, u: f64| {
                    whole_if(parameters[j].integer, quantile(distributions[j], u))
                };
                let all = |u: f64| (0..distributions.len()).map(|j| value(j, u)).collect();
                let median: Vec<f64> = all(0.5);
                extremes.push(Extreme::Values(all(u_low)));
                extremes.push(Extreme::Values(all(u_high)));
                for j in 0..distributions.len() {
                    for u in [u_low, u_high] {
                        let mut values = median.clone();
                        values[j] = value(j, u);
                        extremes.push(Extreme::Values(values));
                    }
                }
                extremes.dedup();
            }
        }
        extremes
    }
}

/// A draw of an `integer` parameter, rounded to the nearest whole number.
fn whole_if(integer: bool, x: f64) -> f64 {
    if integer {
        x.round()
    } else {
        x
    }
}

fn position_of_min(list: &[f64]) -> usize {
    (0..list.len()).fold(0, |best, i| if list[i] < list[best] { i } else { best })
}

fn position_of_max(list: &[f64]) -> usize {
    (0..list.len()).fold(0, |best, i| if list[i] > list[best] { i } else { best })
}

const TWO_TO_53: f64 = (1u64 << 53) as f64;

/// The generator of run `index` of a study with `seed`: Xoshiro256++ seeded (through its own
/// SplitMix64 expansion) with a mix of both, so that neighbouring runs get unrelated streams.
fn rng(seed: u64, index: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(splitmix64(seed) ^ index.wrapping_mul(0x9E37_79B9_7F4A_7C15))
}

fn splitmix64(x: u64) -> u64 {
    let mut z = x.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// Uniform on the open interval (0, 1): the quantile of a normal is finite there.
fn open_unit(rng: &mut Xoshiro256PlusPlus) -> f64 {
    // The largest draw, (2^53 - 1/2) / 2^53, rounds to 1 (the quantile of which is infinite):
    // it is taken as the largest number below 1 instead.
    (((rng.next_u64() >> 11) as f64 + 0.5) / TWO_TO_53).min(LARGEST_UNIT)
}

/// The smallest and largest numbers [`open_unit`] returns.
const SMALLEST_UNIT: f64 = 0.5 / TWO_TO_53;
const LARGEST_UNIT: f64 = 1.0 - 1.0 / TWO_TO_53;

/// The value with cumulative probability `u` in (0, 1).
pub(crate) fn quantile(d: Distribution, u: f64) -> f64 {
    match d {
        Distribution::Uniform { min, max } => min + (max - min) * u,
        Distribution::Normal { mean, std } => {
            Normal::new(mean, std).expect("std checked positive").inverse_cdf(u)
        }
        Distribution::TruncatedNormal { mean, std, min, max } => {
            let normal = Normal::new(mean, std).expect("std checked positive");
            let (lo, hi) = (normal.cdf(min), normal.cdf(max));
            normal.inverse_cdf(lo + (hi - lo) * u).clamp(min, max)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantiles_match_their_distributions() {
        let n = Distribution::Normal { mean: 1.0, std: 0.02 };
        assert!((quantile(n, 0.5) - 1.0).abs() < 1e-15);
        // The 97.5 % point of a normal is 1.959964 std above the mean.
        assert!((quantile(n, 0.975) - (1.0 + 1.959_963_985 * 0.02)).abs() < 1e-9);
        let t = Distribution::TruncatedNormal { mean: 0.0, std: 1.0, min: 0.0, max: 1.0 };
        for u in [1e-12, 0.3, 0.7, 1.0 - 1e-12] {
            let x = quantile(t, u);
            assert!((0.0..=1.0).contains(&x), "{u}: {x}");
        }
        let uniform = Distribution::Uniform { min: -0.3, max: 0.3 };
        assert_eq!(quantile(uniform, 0.5), 0.0);
    }

    #[test]
    fn unit_draws_stay_inside_the_open_interval() {
        let mut r = rng(7, 0);
        for _ in 0..10_000 {
            let u = open_unit(&mut r);
            assert!(u > 0.0 && u < 1.0);
        }
    }
}
