//! Rail joints: where one length of rail ends and the next begins, each rail laid a little
//! higher or lower and a little to one side of its ideal line, with a gap in the iron between
//! them.
//!
//! A rail is laid in segments; the joints are at the same arc lengths on both rails (each rail's
//! own arc length). Each segment lies `h_k` above its ideal line and `y_k` to the vehicle's left
//! of it, drawn from normal distributions of the file's RMS with a seed, and before the first
//! joint the rail lies on its ideal line. At a joint the rail passes from one segment's level to
//! the next over a ramp of length `r` centred on the joint, along the smooth step
//! `3 t^2 - 2 t^3` (`t` from 0 to 1 over the ramp): height and slope are continuous, so a gap
//! rate has no jump. A magnet averages the rail over its pole faces, so a ramp as long as the
//! poles is the step as the magnet sees it.
//!
//! The gap between two segments is missing iron of width `g` centred on the joint. A magnet
//! whose pole faces, of length `l` along the rail and centred on its working point, lie partly
//! over it has that much less iron to pull on: its flux linkage, lift and guidance force are
//! those of the whole magnet times `1 - f`, with `f` the fraction of the pole length over the
//! gap (the flux takes the same path through less area). The flux fringes at the gap's edges,
//! so the iron is taken to fade out over a gap's width there rather than end at an edge: the
//! missing iron is a triangle of base `2 g` and height 1 about the joint (the gap's box
//! smoothed by a box of its own width, the same area `g`). Then `f` rises smoothly (its slope
//! continuous) from 0 to `g / l` (less for poles shorter than `2 g`) and falls back as the
//! poles pass, and an integration step
//! never straddles a jump in the rate of the flux it takes away.

use rand_distr::{Distribution, StandardNormal};
use rand_xoshiro::rand_core::SeedableRng;
use rand_xoshiro::Xoshiro256StarStar;

use super::guideway::Rail;
use maglev_geometry::{Field, InputError};

/// The most joints a rail may have.
pub const MAX_JOINTS: usize = 1_000_000;
/// The default ramp over which a joint's step is taken \[m\].
pub const DEFAULT_RAMP_LENGTH: f64 = 0.02;
/// The default length of the magnets' pole faces along the rail \[m\] (the default magnet's).
pub const DEFAULT_POLE_LENGTH: f64 = 0.06;
/// The largest RMS offset of a segment \[m\]: anything larger is no joint of a rail that a
/// magnet holds to within millimetres.
pub const MAX_JOINT_OFFSET_RMS: f64 = 0.005;

/// The rail joints as a guideway's irregularity object writes them (`"joints"`;
/// docs/formats.md): where they are, how the segments between them lie, and the gap at each.
#[derive(Debug, Clone, PartialEq, Default, serde::Deserialize)]
#[cfg_attr(feature = "schemars", derive(schemars::JsonSchema))]
#[serde(deny_unknown_fields)]
pub struct JointsFormat {
    /// The segments' length \[m\]: joints every `spacing` from `start` to the rail's end.
    pub spacing: Option<f64>,
    /// Arc length of the first joint \[m\] (default 0; with `spacing`).
    pub start: Option<f64>,
    /// Instead of `spacing`, the joints' arc lengths \[m\] in increasing order.
    pub at: Option<Vec<f64>>,
    /// RMS of each segment's height above its ideal line \[m\] (default 0).
    pub height_rms: Option<f64>,
    /// RMS of each segment's sideways offset toward the vehicle's left \[m\] (default 0).
    pub lateral_rms: Option<f64>,
    /// Seed of the segments' offsets (default 1: the inner rail's heights drawn with `seed`,
    /// the outer's with `seed + 1`, the sideways offsets with `seed + 2` and `seed + 3`).
    pub seed: Option<u64>,
    /// Length of the ramp over which the rail steps from one segment to the next \[m\]
    /// (default 0.02).
    pub ramp_length: Option<f64>,
    /// Width of the gap in the iron at each joint \[m\] (default 0).
    pub gap: Option<f64>,
    /// Length of the magnets' pole faces along the rail \[m\] (default 0.06), over which a
    /// magnet over a gap loses iron.
    pub pole_length: Option<f64>,
}

impl JointsFormat {
    /// The joints of rails of `rail_lengths` \[m\] (inner, outer); `at` is the joints object
    /// in its file.
    pub fn check(&self, at: &Field<'_>, rail_lengths: [f64; 2]) -> Result<RailJoints, InputError> {
        let longest = rail_lengths[0].max(rail_lengths[1]);
        let arc_lengths = match (&self.at, self.spacing) {
            (Some(_), Some(_)) => {
                return Err(at
                    .child("spacing")
                    .error("give the joints `at` their arc lengths or every `spacing`, not both"))
            }
            (None, None) => {
                return Err(at.error("the joints need a `spacing` or the arc lengths `at` them"))
            }
            (Some(list), None) => {
                if self.start.is_some() {
                    return Err(at.child("start").error("goes with `spacing`, not with `at`"));
                }
                if list.len() > MAX_JOINTS {
                    return Err(at
                        .child("at")
                        .error(format!("{} joints, more than {MAX_JOINTS}", list.len())));
                }
                for (k, pair) in list.windows(2).enumerate() {
                    if !(pair[1] > pair[0]) {
                        return Err(at.child("at").item(k + 1).error(format!(
                            "{} m is not beyond the joint before ({} m): the joints go in \
                             increasing arc length",
                            pair[1], pair[0]
                        )));
                    }
                }
                list.clone()
            }
            (None, Some(spacing)) => {
                let spacing = at.child("spacing").positive(spacing)?;
                let start = self.start.unwrap_or(0.0);
                let count = ((longest - start) / spacing).floor() + 1.0;
                if count > MAX_JOINTS as f64 {
                    return Err(at.child("spacing").error(format!(
                        "{spacing} m on rails of {longest:.0} m is more than {MAX_JOINTS} joints"
                    )));
                }
                (0..count.max(0.0) as usize).map(|k| start + k as f64 * spacing).collect()
            }
        };
        let ramp =
            at.child("ramp_length").positive(self.ramp_length.unwrap_or(DEFAULT_RAMP_LENGTH))?;
        let gap = at.child("gap").non_negative(self.gap.unwrap_or(0.0))?;
        let pole =
            at.child("pole_length").positive(self.pole_length.unwrap_or(DEFAULT_POLE_LENGTH))?;
        if gap >= pole {
            return Err(at.child("gap").error(format!(
                "a gap of {gap} m is at least as wide as the pole faces ({pole} m, \
                 `pole_length`): no joint this model takes"
            )));
        }
        // Each joint's ramp, and each magnet over a gap (the missing iron 2 g wide), sees one
        // joint only.
        let reach = if gap > 0.0 { ramp.max(pole + 2.0 * gap) } else { ramp };
        if let Some((k, pair)) =
            arc_lengths.windows(2).enumerate().find(|(_, pair)| pair[1] - pair[0] <= reach)
        {
            let field =
                if self.at.is_some() { at.child("at").item(k + 1) } else { at.child("spacing") };
            return Err(field.error(format!(
                "joints {} m apart: they must be further apart than the ramp ({ramp} m) and the \
                 pole faces with twice the gap ({} m)",
                pair[1] - pair[0],
                pole + 2.0 * gap
            )));
        }
        let rms = |name: &str, value: Option<f64>| -> Result<f64, InputError> {
            let value = at.child(name).non_negative(value.unwrap_or(0.0))?;
            if value > MAX_JOINT_OFFSET_RMS {
                return Err(at.child(name).error(format!(
                    "{value} m is no joint of a rail (at most {MAX_JOINT_OFFSET_RMS} m; in m, not mm)"
                )));
            }
            Ok(value)
        };
        let height_rms = rms("height_rms", self.height_rms)?;
        let lateral_rms = rms("lateral_rms", self.lateral_rms)?;
        let seed = self.seed.unwrap_or(1);
        let draw = |rms: f64, seed: u64| -> Vec<f64> {
            let mut rng = Xoshiro256StarStar::seed_from_u64(seed);
            arc_lengths
                .iter()
                .map(|_| {
                    let z: f64 = StandardNormal.sample(&mut rng);
                    rms * z
                })
                .collect::<Vec<f64>>()
        };
        Ok(RailJoints {
            heights: [draw(height_rms, seed), draw(height_rms, seed.wrapping_add(1))],
            shifts: [
                draw(lateral_rms, seed.wrapping_add(2)),
                draw(lateral_rms, seed.wrapping_add(3)),
            ],
            arc_lengths,
            ramp,
            gap,
            pole,
        })
    }
}

/// Both rails' joints (module documentation): the joints' arc lengths, each segment's height
/// and sideways offset, the ramp between segments, and the gap in the iron at each joint.
#[derive(Debug, Clone, PartialEq)]
pub struct RailJoints {
    /// The joints' arc lengths \[m\], increasing.
    arc_lengths: Vec<f64>,
    /// The height \[m, up\] of the segment after each joint, per rail (inner, outer).
    heights: [Vec<f64>; 2],
    /// The sideways offset \[m, toward the vehicle's left\] of the segment after each joint.
    shifts: [Vec<f64>; 2],
    ramp: f64,
    gap: f64,
    pole: f64,
}

impl RailJoints {
    /// The joints' arc lengths \[m\].
    pub fn arc_lengths(&self) -> &[f64] {
        &self.arc_lengths
    }

    /// The height \[m, up\] of `rail`'s segment after each joint.
    pub fn segment_heights(&self, rail: Rail) -> &[f64] {
        &self.heights[rail.index()]
    }

    /// The sideways offset \[m, toward the vehicle's left\] of `rail`'s segment after each
    /// joint.
    pub fn segment_shifts(&self, rail: Rail) -> &[f64] {
        &self.shifts[rail.index()]
    }

    /// The joint nearest arc length `s` \[m\] and the distance of `s` beyond it \[m\] (negative
    /// before it); `None` without joints.
    #[inline]
    fn nearest(&self, s: f64) -> Option<(usize, f64)> {
        let after = self.arc_lengths.partition_point(|&a| a <= s);
        let before = after.checked_sub(1);
        let candidates = [before, (after < self.arc_lengths.len()).then_some(after)];
        candidates
            .into_iter()
            .flatten()
            .map(|k| (k, s - self.arc_lengths[k]))
            .min_by(|a, b| a.1.abs().total_cmp(&b.1.abs()))
    }

    /// A rail's level (of `levels`, the segment after each joint; 0 before the first) and its
    /// slope d/ds at `s` \[m\]: the segment's level, or the smooth step over a joint's ramp.
    #[inline]
    fn level_and_slope(&self, levels: &[f64], s: f64) -> (f64, f64) {
        let Some((k, beyond)) = self.nearest(s) else { return (0.0, 0.0) };
        let before = if k == 0 { 0.0 } else { levels[k - 1] };
        let after = levels[k];
        let half = 0.5 * self.ramp;
        if beyond <= -half {
            (before, 0.0)
        } else if beyond >= half {
            (after, 0.0)
        } else {
            let t = (beyond + half) / self.ramp;
            let rise = after - before;
            (before + rise * t * t * (3.0 - 2.0 * t), rise * 6.0 * t * (1.0 - t) / self.ramp)
        }
    }

    /// `rail`'s height \[m, up\] above its ideal line and its slope dz/ds \[-\] at its arc
    /// length `s` \[m\].
    #[inline]
    pub fn height_and_slope(&self, rail: Rail, s: f64) -> (f64, f64) {
        self.level_and_slope(&self.heights[rail.index()], s)
    }

    /// The sideways shift \[m, toward the vehicle's left\] of `rail`'s centre line and its
    /// slope dy/ds \[-\] at its arc length `s` \[m\].
    #[inline]
    pub fn shift_and_slope(&self, rail: Rail, s: f64) -> (f64, f64) {
        self.level_and_slope(&self.shifts[rail.index()], s)
    }

    /// The fraction f \[-\] of the pole faces of a magnet centred at arc length `s` \[m\] that
    /// lies over a joint's gap (module documentation), and df/ds \[1/m\]. Both are 0 without
    /// gaps.
    #[inline]
    pub fn gap_fraction(&self, s: f64) -> (f64, f64) {
        if self.gap == 0.0 {
            return (0.0, 0.0);
        }
        let Some((_, beyond)) = self.nearest(s) else { return (0.0, 0.0) };
        let (half, gap) = (0.5 * self.pole, self.gap);
        // The missing iron is 1 - |x| / g for |x| < g about the joint. Its integral from -g to
        // x, and the poles over [beyond - half, beyond + half]:
        // f = (A(beyond + half) - A(beyond - half)) / l, f' = (T(..) - T(..)) / l.
        let missing = |x: f64| (1.0 - x.abs() / gap).max(0.0);
        let area = |x: f64| {
            let x = x.clamp(-gap, gap);
            let reach = x + gap;
            if x <= 0.0 {
                0.5 * reach * reach / gap
            } else {
                gap - 0.5 * (gap - x) * (gap - x) / gap
            }
        };
        let (front, back) = (beyond + half, beyond - half);
        if back >= gap || front <= -gap {
            return (0.0, 0.0);
        }
        ((area(front) - area(back)) / self.pole, (missing(front) - missing(back)) / self.pole)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use maglev_geometry::Document;
    use std::path::Path;

    fn joints(text: &str) -> Result<RailJoints, InputError> {
        let doc = Document::parse(Path::new("s.json"), text).unwrap();
        let format: JointsFormat = serde_json::from_str(text).unwrap();
        format.check(&doc.top(), [50.0, 52.0])
    }

    /// The levels are the drawn segments' with the smooth step between them: continuous in
    /// height and slope, the slope the height's derivative, the segments' RMS the file's.
    #[test]
    fn the_rail_steps_smoothly_from_segment_to_segment() {
        let j = joints(
            r#"{ "spacing": 0.5, "start": 1.0, "height_rms": 2e-4, "lateral_rms": 1e-4,
            "ramp_length": 0.04, "seed": 7 }"#,
        )
        .unwrap();
        assert_eq!(j.arc_lengths().len(), 103);
        assert_eq!(j.arc_lengths()[2], 2.0);
        let heights = j.segment_heights(Rail::Outer);
        let rms = (heights.iter().map(|h| h * h).sum::<f64>() / heights.len() as f64).sqrt();
        // 103 draws: the sample RMS is within about 3 sigma / sqrt(2 n) = 21 % of the RMS.
        assert!((rms / 2e-4 - 1.0).abs() < 0.21, "{rms}");
        assert_ne!(j.segment_heights(Rail::Inner), heights);
        assert_ne!(j.segment_shifts(Rail::Inner), j.segment_heights(Rail::Inner));
        assert_eq!(j.height_and_slope(Rail::Outer, 0.5), (0.0, 0.0));
        assert_eq!(j.height_and_slope(Rail::Outer, 1.25), (heights[0], 0.0));
        assert_eq!(j.height_and_slope(Rail::Outer, 1.75), (heights[1], 0.0));
        // A difference straddling a ramp's end, where the curvature jumps, is off by up to
        // h 6 |rise| / r^2: 1.5e-5 of the steepest slope.
        let h = 1e-7;
        for k in 0..=400 {
            let s = 1.45 + 1e-4 * k as f64;
            let (z, slope) = j.height_and_slope(Rail::Outer, s);
            let difference = (j.height_and_slope(Rail::Outer, s + h).0
                - j.height_and_slope(Rail::Outer, s - h).0)
                / (2.0 * h);
            assert!(
                (slope - difference).abs() < 1e-4 * (heights[1] - heights[0]).abs() / 0.04,
                "at {s}: {slope} {difference}"
            );
            let (lo, hi) = (heights[0].min(heights[1]), heights[0].max(heights[1]));
            assert!((lo..=hi).contains(&z), "at {s}: {z}");
        }
        // Halfway up the ramp, and at its ends.
        let (mid, _) = j.height_and_slope(Rail::Outer, 1.5);
        assert!((mid - 0.5 * (heights[0] + heights[1])).abs() < 1e-18);
        assert_eq!(j.height_and_slope(Rail::Outer, 1.52).0, heights[1]);
        let again = joints(r#"{ "spacing": 0.5, "start": 1.0, "height_rms": 2e-4, "seed": 7 }"#);
        assert_eq!(again.unwrap().segment_heights(Rail::Outer), heights);
    }

    /// A magnet over a gap loses the part of its poles over it: f is 0 until the poles' front
    /// end is a gap's width from the joint, g / l while the whole missing iron is under them,
    /// its integral over s the gap's area g, and df/ds its slope, continuous.
    #[test]
    fn a_magnet_over_a_gap_loses_the_iron_under_it() {
        let j = joints(r#"{ "at": [2.0, 3.0], "gap": 0.006, "pole_length": 0.06 }"#).unwrap();
        // The poles' front end reaches the missing iron at s = 2 - 0.006 - 0.03.
        assert_eq!(j.gap_fraction(1.964), (0.0, 0.0));
        // Halfway in, the poles cover half the missing iron's area.
        let (f, rate) = j.gap_fraction(1.97);
        assert!(
            (f - 0.5 * 0.006 / 0.06).abs() < 1e-12 && (rate - 1.0 / 0.06).abs() < 1e-9,
            "{f} {rate}"
        );
        let (f, rate) = j.gap_fraction(2.01);
        assert!((f - 0.1).abs() < 1e-12 && rate == 0.0, "{f} {rate}");
        assert_eq!(j.gap_fraction(2.5), (0.0, 0.0));
        let (ds, mut integral, mut last_rate) = (1e-5, 0.0, 0.0);
        for k in 0..10_000 {
            let s = 1.95 + ds * k as f64;
            let (f, rate) = j.gap_fraction(s);
            integral += f * ds;
            let difference = (j.gap_fraction(s + 1e-7).0 - j.gap_fraction(s - 1e-7).0) / 2e-7;
            assert!((0.0..=0.1 + 1e-15).contains(&f), "at {s}: {f}");
            // Where f'' jumps, a difference is off by up to h |jump| / 4 = 1e-7 / (l g) / 4.
            assert!(
                (rate - difference).abs() < 1e-7 / (0.06 * 0.006),
                "at {s}: {rate} {difference}"
            );
            // Continuous: no jump between neighbouring points beyond f'' = 1 / (l g) times ds.
            assert!((rate - last_rate).abs() <= 1.01 * ds / (0.06 * 0.006), "at {s}");
            last_rate = rate;
        }
        assert!((integral - 0.006).abs() < 1e-9, "{integral}");
    }

    #[test]
    fn joints_that_cannot_be_are_refused_naming_their_field() {
        for (text, field) in [
            (r#"{ "spacing": 0 }"#, "spacing"),
            (r#"{ "spacing": 1, "at": [1] }"#, "spacing"),
            (r#"{ "at": [1, 2, 1.5] }"#, "at[2]"),
            (r#"{ "at": [1, 1.05], "gap": 0.001 }"#, "at[1]"),
            (r#"{ "at": [1, 1.01] }"#, "at[1]"),
            (r#"{ "at": [1], "start": 0 }"#, "start"),
            (r#"{ "spacing": 1e-6 }"#, "spacing"),
            (r#"{ "spacing": 1, "gap": 0.07 }"#, "gap"),
            (r#"{ "spacing": 1, "gap": -0.001 }"#, "gap"),
            (r#"{ "spacing": 1, "height_rms": 0.01 }"#, "height_rms"),
            (r#"{ "spacing": 1, "lateral_rms": -1e-4 }"#, "lateral_rms"),
            (r#"{ "spacing": 1, "ramp_length": 0 }"#, "ramp_length"),
            (r#"{ "spacing": 1, "pole_length": -0.06 }"#, "pole_length"),
            (r#"{ "start": 1 }"#, ""),
        ] {
            let e = joints(text).unwrap_err();
            assert_eq!(e.field, field, "{text}: {e}");
        }
    }
}
