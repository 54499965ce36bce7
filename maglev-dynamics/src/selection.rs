//! [`PointSelection`]: a list of points whose kinematics are wanted at many states, prepared
//! once.

/// The points whose kinematics [`VehicleDynamics::stage`] computes, prepared once by
/// [`VehicleDynamics::select_points`] for the many stages that ask for the same list.
///
/// What it promises does not depend on the engine: the kinematics of a stage are
/// `out[j]` for point `points()[j]`, in the list's order, repeats included. What an engine
/// prepares beyond the list is its own business. The generated engines group the points by
/// class of coincident points (points at the same body position have the same kinematics):
/// the selection records, for each class, the first entry of the list in that class (its
/// *slot*, computed once) and, for every later entry of a class already listed, which entry
/// it copies. Their `stage` then computes each listed class once, into its slot, and copies
/// the rest, without mapping points to classes at every call.
///
/// A selection records the classes it was grouped by, so an engine can tell whether a
/// selection was prepared for it ([`class_slots`](PointSelection::class_slots)); engines fall
/// back to the plain list otherwise, so any selection gives the same results on any engine of
/// the same geometry.
///
/// [`VehicleDynamics::stage`]: crate::VehicleDynamics::stage
/// [`VehicleDynamics::select_points`]: crate::VehicleDynamics::select_points
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct PointSelection {
    points: Vec<usize>,
    point_count: usize,
    grouping: Option<Grouping>,
}

/// The classes of a grouped selection.
#[derive(Clone, Debug, PartialEq, Eq)]
struct Grouping {
    /// Class of each point of the geometry.
    classes: &'static [u16],
    /// First entry of the list in each class, [`PointSelection::ABSENT`] if none.
    slots: Vec<usize>,
    /// (entry, earlier entry of the same class) for every entry that is not its class's first.
    copies: Vec<(usize, usize)>,
}

/// Panics unless every point is below `point_count`.
fn check(points: &[usize], point_count: usize) {
    for &p in points {
        assert!(
            p < point_count,
            "point index {p} out of range: the geometry has {point_count} points"
        );
    }
}

impl PointSelection {
    /// The slot of a class none of whose points is selected (see
    /// [`class_slots`](PointSelection::class_slots)).
    pub const ABSENT: usize = usize::MAX;

    /// The points `points` (any order, repeats allowed) of a geometry of `point_count`
    /// points, without grouping. Panics if an index is not below `point_count`.
    pub fn new(points: &[usize], point_count: usize) -> PointSelection {
        check(points, point_count);
        PointSelection { points: points.to_vec(), point_count, grouping: None }
    }

    /// The points `points` (any order, repeats allowed) grouped by class: point `p` is in
    /// class `classes[p]`, and the classes are numbered from 0 without gaps (the number of
    /// classes is the largest entry plus one). The geometry has `classes.len()` points. Panics
    /// if an index is not below `classes.len()`.
    ///
    /// For engines whose classes are fixed when they are compiled (the generated ones keep
    /// `classes` in a `static`, so that recognising their own selections is a comparison of
    /// two pointers).
    pub fn with_classes(points: &[usize], classes: &'static [u16]) -> PointSelection {
        check(points, classes.len());
        let class_count = classes.iter().map(|&c| c as usize + 1).max().unwrap_or(0);
        let mut slots = vec![Self::ABSENT; class_count];
        let mut copies = Vec::new();
        for (j, &p) in points.iter().enumerate() {
            let slot = &mut slots[classes[p] as usize];
            if *slot == Self::ABSENT {
                *slot = j;
            } else {
                copies.push((j, *slot));
            }
        }
        PointSelection {
            points: points.to_vec(),
            point_count: classes.len(),
            grouping: Some(Grouping { classes, slots, copies }),
        }
    }

    /// The selected points, in order: a stage's kinematics `out[j]` are those of `points()[j]`.
    pub fn points(&self) -> &[usize] {
        &self.points
    }

    /// Number of selected points (entries of the list, repeats counted).
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True if no point is selected.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Number of points of the geometry the selection was made for.
    pub fn point_count(&self) -> usize {
        self.point_count
    }

    /// The class of each point of the geometry, if the selection was grouped
    /// ([`with_classes`](PointSelection::with_classes)).
    pub fn classes(&self) -> Option<&'static [u16]> {
        self.grouping.as_ref().map(|g| g.classes)
    }

    /// If the selection was grouped by exactly `classes`: for each class, the entry of the
    /// list that holds its first selected point, or [`ABSENT`](PointSelection::ABSENT) if
    /// none of its points is selected. `None` for a selection without grouping or grouped by
    /// other classes. Cheap when `classes` is the very slice the selection was made with (two
    /// pointers are compared), otherwise the classes are compared entry by entry.
    #[inline]
    pub fn class_slots(&self, classes: &[u16]) -> Option<&[usize]> {
        let g = self.grouping.as_ref()?;
        (std::ptr::eq(g.classes, classes) || g.classes == classes).then_some(&g.slots[..])
    }

    /// For a grouped selection, `(j, i)` for every entry `j` whose class has an earlier entry
    /// `i` (the class's slot): entry `j` is a copy of entry `i`. In increasing `j`. Empty for a
    /// selection without grouping.
    #[inline]
    pub fn copies(&self) -> &[(usize, usize)] {
        self.grouping.as_ref().map_or(&[], |g| &g.copies[..])
    }
}

#[cfg(test)]
mod tests {
    use super::PointSelection;

    static CLASSES: [u16; 5] = [0, 1, 0, 2, 1];

    #[test]
    fn slots_and_copies_of_a_grouped_selection() {
        let s = PointSelection::with_classes(&[4, 2, 0, 4, 1], &CLASSES);
        assert_eq!(s.points(), &[4, 2, 0, 4, 1]);
        assert_eq!((s.len(), s.point_count()), (5, 5));
        assert_eq!(s.class_slots(&CLASSES), Some(&[1, 0, PointSelection::ABSENT][..]));
        // Another slice with the same classes is recognised too.
        assert_eq!(s.class_slots(&[0, 1, 0, 2, 1]), Some(&[1, 0, PointSelection::ABSENT][..]));
        assert_eq!(s.class_slots(&[0, 1, 2, 3, 4]), None);
        assert_eq!(s.copies(), &[(2, 1), (3, 0), (4, 0)]);
        assert_eq!(s.classes(), Some(&CLASSES[..]));
    }

    #[test]
    fn a_plain_selection_has_no_classes() {
        let s = PointSelection::new(&[3, 3], 4);
        assert_eq!(s.class_slots(&[0, 1, 2, 3]), None);
        assert!(s.copies().is_empty());
        assert_eq!(s.classes(), None);
        let empty = PointSelection::with_classes(&[], &CLASSES);
        assert!(empty.is_empty());
        assert_eq!(empty.class_slots(&CLASSES), Some(&[PointSelection::ABSENT; 3][..]));
    }

    #[test]
    #[should_panic(expected = "point index 5 out of range: the geometry has 5 points")]
    fn an_index_out_of_range_panics() {
        PointSelection::with_classes(&[0, 5], &CLASSES);
    }
}
