//! Body-shape classes (SPEC §5; seed 000 Fig. 4): curvature marks, runs, merging, pattern.

use std::fmt;

use nalgebra::Point2;
use serde::{Deserialize, Serialize};

use super::ShapeError;
use super::polyline::Polyline;

/// Curvature below which (in magnitude) a point is linear: 0.02 mm⁻¹ = 20 m⁻¹ (SPEC §5).
pub const LINEAR_CURVATURE_PER_M: f64 = 20.0;

/// Runs shorter than this fraction of the free length are merged away (SPEC §5).
pub const MIN_RUN_FRACTION: f64 = 0.15;

/// Lengths that differ by less than this fraction of the free length are equal when
/// comparing runs (shortest run, longer neighbour, the 15% threshold), so that rounding
/// (a rotated copy of the same shape) cannot change a decision.
const LENGTH_TIE_FRACTION: f64 = 1e-9;

/// The curvature mark of a point of the centerline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Mark {
    /// |κ| < 20 m⁻¹ (`L`).
    Linear,
    /// κ ≥ 20 m⁻¹, turning counter-clockwise (`C+`).
    CurvedPositive,
    /// κ ≤ −20 m⁻¹, turning clockwise (`C−`).
    CurvedNegative,
}

impl Mark {
    fn of_curvature(kappa_per_m: f64) -> Self {
        if kappa_per_m.abs() < LINEAR_CURVATURE_PER_M {
            Mark::Linear
        } else if kappa_per_m > 0.0 {
            Mark::CurvedPositive
        } else {
            Mark::CurvedNegative
        }
    }
}

impl fmt::Display for Mark {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Mark::Linear => "L",
            Mark::CurvedPositive => "C+",
            Mark::CurvedNegative => "C-",
        })
    }
}

/// A stretch of the free part with one mark.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Run {
    /// The mark every point of the run has.
    pub mark: Mark,
    /// Arc length from the base where the run starts, m.
    pub start: f64,
    /// Arc length of the run, m.
    pub length: f64,
}

/// Runs after the SPEC §5 merging, base to tip (see [`shape_class`] for the rules).
pub(crate) fn merged_runs(line: &Polyline) -> Vec<Run> {
    merge_short_runs(raw_runs(line), line.length)
}

/// SPEC §5's merge loop in O(r log r) for r runs: a min-segment-tree over the runs finds
/// the shortest (and the base-most of equally short ones) and a linked list keeps the
/// neighbours. Every merge removes a run, so there are fewer than r of them.
fn merge_short_runs(mut runs: Vec<Run>, free_length: f64) -> Vec<Run> {
    let eps = LENGTH_TIE_FRACTION * free_length;
    let threshold = MIN_RUN_FRACTION * free_length - eps;
    let n = runs.len();
    let mut prev: Vec<Option<usize>> = (0..n).map(|i| i.checked_sub(1)).collect();
    let mut next: Vec<Option<usize>> = (0..n).map(|i| Some(i + 1).filter(|&j| j < n)).collect();
    let mut head = 0;
    let mut alive = n;
    let mut tree = MinTree::new(runs.iter().map(|r| r.length));
    let mut unlink = |i: usize, prev: &mut [Option<usize>], next: &mut [Option<usize>]| {
        if let Some(p) = prev[i] {
            next[p] = next[i];
        } else if let Some(nx) = next[i] {
            head = nx;
        }
        if let Some(nx) = next[i] {
            prev[nx] = prev[i];
        }
    };
    while alive > 1 {
        let shortest = tree.min();
        if shortest >= threshold {
            break;
        }
        let i = tree.leftmost_at_most(shortest + eps);
        let (into, other) = match (prev[i], next[i]) {
            (Some(p), Some(nx)) if runs[nx].length > runs[p].length + eps => (nx, Some(p)),
            (Some(p), nx) => (p, nx),
            (None, Some(nx)) => (nx, None),
            (None, None) => unreachable!("more than one run is alive"),
        };
        absorb(&mut runs, into, i);
        unlink(i, &mut prev, &mut next);
        tree.set(i, f64::INFINITY);
        alive -= 1;
        // The run beyond the absorbed one is now `into`'s neighbour: join if equal.
        if let Some(o) = other.filter(|&o| runs[o].mark == runs[into].mark) {
            absorb(&mut runs, into, o);
            unlink(o, &mut prev, &mut next);
            tree.set(o, f64::INFINITY);
            alive -= 1;
        }
        tree.set(into, runs[into].length);
    }
    let mut out = Vec::with_capacity(alive);
    let mut at = Some(head);
    while let Some(i) = at {
        out.push(runs[i]);
        at = next[i];
    }
    out
}

/// Adds run `from` (adjacent to `into`) to run `into`.
fn absorb(runs: &mut [Run], into: usize, from: usize) {
    runs[into].length += runs[from].length;
    runs[into].start = runs[into].start.min(runs[from].start);
}

/// Minimum over slots with point updates and "leftmost slot at most x" queries, O(log n).
struct MinTree {
    leaves: usize,
    nodes: Vec<f64>,
}

impl MinTree {
    fn new(values: impl ExactSizeIterator<Item = f64>) -> Self {
        let leaves = values.len().next_power_of_two();
        let mut nodes = vec![f64::INFINITY; 2 * leaves];
        for (i, v) in values.enumerate() {
            nodes[leaves + i] = v;
        }
        for k in (1..leaves).rev() {
            nodes[k] = nodes[2 * k].min(nodes[2 * k + 1]);
        }
        Self { leaves, nodes }
    }

    fn min(&self) -> f64 {
        self.nodes[1]
    }

    fn set(&mut self, i: usize, v: f64) {
        let mut k = self.leaves + i;
        self.nodes[k] = v;
        while k > 1 {
            k /= 2;
            self.nodes[k] = self.nodes[2 * k].min(self.nodes[2 * k + 1]);
        }
    }

    /// The leftmost slot whose value is ≤ `bound`; call only when `min() ≤ bound`.
    fn leftmost_at_most(&self, bound: f64) -> usize {
        let mut k = 1;
        while k < self.leaves {
            k = if self.nodes[2 * k] <= bound {
                2 * k
            } else {
                2 * k + 1
            };
        }
        k - self.leaves
    }
}

/// Marks of the interior points joined into runs (before merging).
fn raw_runs(line: &Polyline) -> Vec<Run> {
    let h = &line.lengths;
    let n_seg = h.len();
    if n_seg < 2 {
        return vec![Run {
            mark: Mark::Linear,
            start: 0.0,
            length: line.length,
        }];
    }
    let mut runs: Vec<Run> = Vec::new();
    let mut start = 0.0;
    for i in 1..n_seg {
        let mean = 0.5 * (h[i - 1] + h[i]);
        let mark = Mark::of_curvature(line.turning(i) / mean);
        let mut arc = mean;
        if i == 1 {
            arc += 0.5 * h[0];
        }
        if i == n_seg - 1 {
            arc += 0.5 * h[n_seg - 1];
        }
        match runs.last_mut() {
            Some(run) if run.mark == mark => run.length += arc,
            _ => runs.push(Run {
                mark,
                start,
                length: arc,
            }),
        }
        start += arc;
    }
    runs
}

/// One of the ten body-shape classes of SPEC §5 (seed 000 Fig. 4). Serialised, and
/// displayed, as its number 1..=10. In the patterns, `C` is the first curved run's sign and
/// `C'` the opposite one.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(try_from = "u8", into = "u8")]
pub enum ShapeClass {
    /// 1: `L`.
    Straight = 1,
    /// 2: `C`.
    Curved = 2,
    /// 3: `L C`.
    StraightCurved = 3,
    /// 4: `C L`.
    CurvedStraight = 4,
    /// 5: `L C L`.
    StraightCurvedStraight = 5,
    /// 6: `C C'`.
    CurvedCounterCurved = 6,
    /// 7: `L C C'`.
    StraightCurvedCounterCurved = 7,
    /// 8: `C C' L`.
    CurvedCounterCurvedStraight = 8,
    /// 9: `C L C` or `C L C'`.
    CurvedStraightCurved = 9,
    /// 10: any other pattern.
    Other = 10,
}

impl ShapeClass {
    /// Every class, in number order.
    pub const ALL: [ShapeClass; 10] = [
        ShapeClass::Straight,
        ShapeClass::Curved,
        ShapeClass::StraightCurved,
        ShapeClass::CurvedStraight,
        ShapeClass::StraightCurvedStraight,
        ShapeClass::CurvedCounterCurved,
        ShapeClass::StraightCurvedCounterCurved,
        ShapeClass::CurvedCounterCurvedStraight,
        ShapeClass::CurvedStraightCurved,
        ShapeClass::Other,
    ];

    /// The class number, 1..=10.
    pub fn number(self) -> u8 {
        self as u8
    }

    /// The class's pattern as SPEC §5 writes it (`"L C C'"`; `"other"` for class 10).
    pub fn pattern(self) -> &'static str {
        match self {
            ShapeClass::Straight => "L",
            ShapeClass::Curved => "C",
            ShapeClass::StraightCurved => "L C",
            ShapeClass::CurvedStraight => "C L",
            ShapeClass::StraightCurvedStraight => "L C L",
            ShapeClass::CurvedCounterCurved => "C C'",
            ShapeClass::StraightCurvedCounterCurved => "L C C'",
            ShapeClass::CurvedCounterCurvedStraight => "C C' L",
            ShapeClass::CurvedStraightCurved => "C L C | C L C'",
            ShapeClass::Other => "other",
        }
    }

    /// The class of merged runs (as [`super::ShapeDescriptors::runs`] gives them).
    pub fn from_runs(runs: &[Run]) -> Self {
        use Symbol::{C, Cp, L};
        let symbols = symbols(runs);
        match symbols.as_slice() {
            [L] => ShapeClass::Straight,
            [C] => ShapeClass::Curved,
            [L, C] => ShapeClass::StraightCurved,
            [C, L] => ShapeClass::CurvedStraight,
            [L, C, L] => ShapeClass::StraightCurvedStraight,
            [C, Cp] => ShapeClass::CurvedCounterCurved,
            [L, C, Cp] => ShapeClass::StraightCurvedCounterCurved,
            [C, Cp, L] => ShapeClass::CurvedCounterCurvedStraight,
            [C, L, C] | [C, L, Cp] => ShapeClass::CurvedStraightCurved,
            _ => ShapeClass::Other,
        }
    }
}

impl fmt::Display for ShapeClass {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.number())
    }
}

impl From<ShapeClass> for u8 {
    fn from(class: ShapeClass) -> u8 {
        class.number()
    }
}

/// A number that is not a shape class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
#[error("shape class must be an integer from 1 to 10, got {0}")]
pub struct InvalidShapeClass(pub u8);

impl TryFrom<u8> for ShapeClass {
    type Error = InvalidShapeClass;

    fn try_from(n: u8) -> Result<Self, Self::Error> {
        ShapeClass::ALL
            .get(usize::from(n).wrapping_sub(1))
            .copied()
            .ok_or(InvalidShapeClass(n))
    }
}

/// A run in SPEC §5's pattern alphabet.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Symbol {
    L,
    C,
    Cp,
}

fn symbols(runs: &[Run]) -> Vec<Symbol> {
    let first_curved = runs.iter().map(|r| r.mark).find(|&m| m != Mark::Linear);
    runs.iter()
        .map(|r| match r.mark {
            Mark::Linear => Symbol::L,
            m if Some(m) == first_curved => Symbol::C,
            _ => Symbol::Cp,
        })
        .collect()
}

/// The runs written in SPEC §5's alphabet, space-separated (`"L C C'"`).
pub(crate) fn pattern_text(runs: &[Run]) -> String {
    let words: Vec<&str> = symbols(runs)
        .iter()
        .map(|s| match s {
            Symbol::L => "L",
            Symbol::C => "C",
            Symbol::Cp => "C'",
        })
        .collect();
    words.join(" ")
}

/// The body-shape class of a free-part centerline (SPEC §5), base first, in metres.
///
/// Curvature at interior point i is the discrete curvature κᵢ = φᵢ / ((hᵢ₋₁ + hᵢ)/2): the
/// turning angle φᵢ between the segments beside the point over their mean length (exact to
/// O((κh)²) on a sampled circle). Point i owns the arc from the middle of segment i − 1 to
/// the middle of segment i; the first interior point also owns the first half segment and
/// the last one the last half segment, so the runs cover the whole free length. A
/// centerline of one segment has no interior point and is one linear run.
///
/// Merging: while more than one run is left and some run is shorter than 15% of the free
/// length, the shortest one (the base-most of equally short ones) joins its longer
/// neighbour (the base-side one when both are equally long, the only one at either end)
/// and equal neighbours are joined. "Equally long" means within 10⁻⁹ of the free length.
/// A point is linear when |κ| < 20 m⁻¹ (so exactly 20 m⁻¹ is curved). Cost: O(n) to mark
/// the points, O(r log r) to merge r runs.
///
/// ```
/// use magplan::shape::{ShapeClass, shape_class};
/// use nalgebra::Point2;
/// // 12 mm straight, then 13 mm bending left at 0.1 mm⁻¹: pattern `L C`.
/// let mut points: Vec<_> = (0..=12).map(|i| Point2::new(i as f64 * 1e-3, 0.0)).collect();
/// for i in 1..=13 {
///     let t = 0.1 * i as f64; // turned angle after i mm at 100 m⁻¹
///     points.push(Point2::new(0.012 + 0.01 * t.sin(), 0.01 * (1.0 - t.cos())));
/// }
/// assert_eq!(shape_class(&points, 0.0).unwrap(), ShapeClass::StraightCurved);
/// ```
pub fn shape_class(
    centerline: &[Point2<f64>],
    base_heading_rad: f64,
) -> Result<ShapeClass, ShapeError> {
    let line = Polyline::new(centerline, base_heading_rad)?;
    Ok(ShapeClass::from_runs(&merged_runs(&line)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// SPEC §5's loop written plainly (O(r²)): the slow reference for the fast merge.
    fn merge_reference(mut runs: Vec<Run>, free_length: f64) -> Vec<Run> {
        let eps = LENGTH_TIE_FRACTION * free_length;
        let threshold = MIN_RUN_FRACTION * free_length - eps;
        while runs.len() > 1 {
            let min = runs.iter().map(|r| r.length).fold(f64::INFINITY, f64::min);
            if min >= threshold {
                break;
            }
            let i = runs.iter().position(|r| r.length <= min + eps).unwrap();
            let into = if i == 0 {
                1
            } else if i == runs.len() - 1 || runs[i + 1].length <= runs[i - 1].length + eps {
                i - 1
            } else {
                i + 1
            };
            let absorbed = runs.remove(i);
            let target = if into > i { into - 1 } else { into };
            runs[target].length += absorbed.length;
            runs[target].start = runs[target].start.min(absorbed.start);
            runs.dedup_by(|next, kept| {
                let same = next.mark == kept.mark;
                if same {
                    kept.length += next.length;
                }
                same
            });
        }
        runs
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

        #[test]
        fn fast_merge_matches_the_plain_loop(
            // Integer lengths: ties are exact, other differences far above the tolerance.
            raw in prop::collection::vec((0..3u8, 1..12u32), 1..60),
        ) {
            let mut runs: Vec<Run> = Vec::new();
            let mut start = 0.0;
            for (m, len) in raw {
                let mark = [Mark::Linear, Mark::CurvedPositive, Mark::CurvedNegative][m as usize];
                let length = len as f64;
                match runs.last_mut() {
                    Some(r) if r.mark == mark => r.length += length,
                    _ => runs.push(Run { mark, start, length }),
                }
                start += length;
            }
            let total = start;
            let fast = merge_short_runs(runs.clone(), total);
            let slow = merge_reference(runs, total);
            prop_assert_eq!(&fast, &slow);
            let covered: f64 = fast.iter().map(|r| r.length).sum();
            prop_assert_eq!(covered, total);
        }
    }

    #[test]
    fn class_serialises_as_its_number() {
        for (i, class) in ShapeClass::ALL.iter().enumerate() {
            let n = i as u8 + 1;
            assert_eq!(class.number(), n);
            assert_eq!(class.to_string(), n.to_string());
            assert_eq!(serde_json::to_string(class).unwrap(), n.to_string());
            let back: ShapeClass = serde_json::from_str(&n.to_string()).unwrap();
            assert_eq!(back, *class);
        }
        for bad in ["0", "11", "-1", "2.5", "\"2\""] {
            assert!(serde_json::from_str::<ShapeClass>(bad).is_err(), "{bad}");
        }
        let err = serde_json::from_str::<ShapeClass>("11")
            .unwrap_err()
            .to_string();
        assert!(err.contains("from 1 to 10, got 11"), "{err}");
    }

    #[test]
    fn patterns_name_c_by_the_first_curved_run() {
        let run = |mark| Run {
            mark,
            start: 0.0,
            length: 1.0,
        };
        use Mark::*;
        let runs = [run(Linear), run(CurvedNegative), run(CurvedPositive)];
        assert_eq!(pattern_text(&runs), "L C C'");
        assert_eq!(
            ShapeClass::from_runs(&runs),
            ShapeClass::StraightCurvedCounterCurved
        );
        let runs = [run(CurvedNegative), run(Linear), run(CurvedNegative)];
        assert_eq!(
            ShapeClass::from_runs(&runs),
            ShapeClass::CurvedStraightCurved
        );
        let runs = [
            run(Linear),
            run(CurvedPositive),
            run(Linear),
            run(CurvedNegative),
        ];
        assert_eq!(ShapeClass::from_runs(&runs), ShapeClass::Other);
        assert_eq!(pattern_text(&runs), "L C L C'");
    }
}
