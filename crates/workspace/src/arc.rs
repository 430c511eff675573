//! Arcs and finite unions of arcs on the circle `R mod 2 pi`.
//!
//! Every angle set of the method (joint limits `A_i`, projections `P_i`, the
//! base-rotation set `B(c)`) is a finite union of closed arcs. Wrap-around is the
//! most common source of bugs here, so the types keep a normal form by
//! construction:
//!
//! - an [`Arc`] is a start in `[0, 2 pi)` and a width in `[0, 2 pi]`; a width of
//!   `2 pi` is the full circle, a width of 0 a single angle (a legal joint limit);
//! - an [`ArcSet`] stores sorted, disjoint closed intervals inside `[0, 2 pi]`.
//!   An arc that crosses the angle 0 is stored as two intervals, `[a, 2 pi]` and
//!   `[0, b]`; [`ArcSet::arcs`] joins them again.

use std::f64::consts::{PI, TAU};

/// Angles closer than this (radians) are the same angle when intervals are
/// merged and when containment is decided. Far below any resolution the
/// estimator works at, far above the rounding of the angle arithmetic.
pub const ANGLE_EPS: f64 = 1e-12;

/// `theta.rem_euclid(2 pi)`, bit for bit, without the `fmod` call for
/// `theta` in `(-2 pi, 4 pi)` (the range of joint angles and their
/// differences here): there one addition or subtraction of `2 pi` is exact
/// (Sterbenz) or is the same operation `rem_euclid` performs.
#[inline]
pub fn rem_tau(theta: f64) -> f64 {
    if (0.0..TAU).contains(&theta) {
        theta
    } else if theta > -TAU && theta < 0.0 {
        theta + TAU
    } else if (TAU..2.0 * TAU).contains(&theta) {
        theta - TAU
    } else {
        theta.rem_euclid(TAU)
    }
}

/// `theta mod 2 pi`, in `[0, 2 pi)`.
pub fn wrap_positive(theta: f64) -> f64 {
    let w = rem_tau(theta);
    if w >= TAU {
        0.0
    } else {
        w
    }
}

/// `theta mod 2 pi`, in `[-pi, pi)`.
pub fn wrap_signed(theta: f64) -> f64 {
    wrap_positive(theta + PI) - PI
}

/// A closed arc `[start, start + width]` on the circle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Arc {
    start: f64,
    width: f64,
}

impl Arc {
    /// The full circle.
    pub const FULL: Arc = Arc {
        start: 0.0,
        width: TAU,
    };

    /// The arc from `lo` to `hi` counter-clockwise, for `lo <= hi` (radians).
    /// A span `hi - lo` of `2 pi` or more is the full circle.
    ///
    /// # Panics
    /// If `lo > hi` or either is not finite.
    ///
    /// ```
    /// use ftw_workspace::Arc;
    /// use std::f64::consts::PI;
    /// let a = Arc::new(-PI / 2.0, PI / 2.0); // crosses the angle 0
    /// assert!(a.contains(0.0) && a.contains(2.0 * PI - 0.1));
    /// assert!(!a.contains(PI));
    /// assert!((a.width() - PI).abs() < 1e-15);
    /// ```
    pub fn new(lo: f64, hi: f64) -> Arc {
        assert!(lo.is_finite() && hi.is_finite(), "arc ends must be finite");
        assert!(lo <= hi, "arc needs lo <= hi, got [{lo}, {hi}]");
        Arc::from_start_width(lo, hi - lo)
    }

    /// The arc starting at `start` of angular `width` (clamped to `[0, 2 pi]`).
    pub fn from_start_width(start: f64, width: f64) -> Arc {
        if width >= TAU {
            Arc::FULL
        } else {
            Arc {
                start: wrap_positive(start),
                width: width.max(0.0),
            }
        }
    }

    /// A single angle (zero width).
    pub fn point(theta: f64) -> Arc {
        Arc::from_start_width(theta, 0.0)
    }

    /// Start angle in `[0, 2 pi)`.
    pub fn start(&self) -> f64 {
        self.start
    }

    /// Width in `[0, 2 pi]`.
    pub fn width(&self) -> f64 {
        self.width
    }

    /// End angle `start + width` (not wrapped; up to `4 pi`).
    pub fn end(&self) -> f64 {
        self.start + self.width
    }

    /// True for the full circle.
    pub fn is_full(&self) -> bool {
        self.width >= TAU
    }

    /// The counter-clockwise offset of `theta` from the start, in `[0, 2 pi)`.
    fn offset(&self, theta: f64) -> f64 {
        wrap_positive(theta - self.start)
    }

    /// True when `theta` (any real) lies on the arc.
    pub fn contains(&self, theta: f64) -> bool {
        self.is_full() || {
            let d = self.offset(theta);
            d <= self.width + ANGLE_EPS || d >= TAU - ANGLE_EPS
        }
    }

    /// Signed circular distance of `theta` from the arc's boundary: positive
    /// inside, negative outside, zero on an end. Continuous in `theta`, so its
    /// sign changes locate where a moving joint crosses a limit. The full circle
    /// gives `+infinity`.
    pub fn margin(&self, theta: f64) -> f64 {
        if self.is_full() {
            return f64::INFINITY;
        }
        let d = self.offset(theta);
        if d <= self.width {
            d.min(self.width - d)
        } else {
            -(d - self.width).min(TAU - d)
        }
    }
}

/// The interval(s) of `[0, 2 pi]` an arc covers: one, or two where it
/// crosses `2 pi`.
fn arc_intervals(arc: Arc) -> [Option<(f64, f64)>; 2] {
    if arc.is_full() {
        [Some((0.0, TAU)), None]
    } else if arc.end() <= TAU {
        [Some((arc.start, arc.end())), None]
    } else {
        [Some((arc.start, TAU)), Some((0.0, arc.end() - TAU))]
    }
}

/// True when [`ArcSet::normalize`]'s sweep puts the intervals `x` and `y` in
/// one merged interval whatever else it holds: the later-starting one
/// (in the sweep's `total_cmp` order) starts at most [`ANGLE_EPS`] after the
/// earlier one ends.
fn merges(x: (f64, f64), y: (f64, f64)) -> bool {
    let (first, second) = if y.0.total_cmp(&x.0).is_lt() {
        (y, x)
    } else {
        (x, y)
    };
    second.0 <= first.1 + ANGLE_EPS
}

/// The interval the sweep makes of two that [`merges`] accepts: the start
/// first in `total_cmp` order, the larger end (as the sweep's `f64::max`).
fn merged(x: (f64, f64), y: (f64, f64)) -> (f64, f64) {
    let start = if y.0.total_cmp(&x.0).is_lt() {
        y.0
    } else {
        x.0
    };
    (start, x.1.max(y.1))
}

/// A few open intervals that new ones are merged into before the sort of
/// [`ArcSet::normalize`].
///
/// The sweep of `normalize` merges exactly the connected components of "one
/// interval starts at most `ANGLE_EPS` after another ends" into (first
/// start, largest end). Replacing two intervals of one component by their
/// [`merged`] interval keeps every component and its ends, so the
/// normalized set is the same to the bit, whatever the order of the pushes.
#[derive(Debug, Default)]
struct Coalescer {
    open: [(f64, f64); Coalescer::SLOTS],
    len: usize,
    /// The slot handed to the next interval that merges with none (oldest).
    next: usize,
    /// The slot the last interval went into.
    last: usize,
}

impl Coalescer {
    /// Open intervals kept: enough for the branches of a few curves.
    const SLOTS: usize = 8;

    /// Merges `iv` into an open interval, or opens it, closing the oldest
    /// into `out` when every slot is taken.
    fn push(&mut self, iv: (f64, f64), out: &mut Vec<(f64, f64)>) {
        // The slot merged into last first: a curve's pieces come in runs.
        if self.last < self.len && merges(self.open[self.last], iv) {
            self.open[self.last] = merged(self.open[self.last], iv);
            return;
        }
        if let Some(k) = self.open[..self.len].iter().position(|o| merges(*o, iv)) {
            self.open[k] = merged(self.open[k], iv);
            self.last = k;
            return;
        }
        if self.len < Self::SLOTS {
            self.open[self.len] = iv;
            self.last = self.len;
            self.len += 1;
        } else {
            out.push(self.open[self.next]);
            self.open[self.next] = iv;
            self.last = self.next;
            self.next = (self.next + 1) % Self::SLOTS;
        }
    }

    /// Closes every open interval into `out`.
    fn flush(&mut self, out: &mut Vec<(f64, f64)>) {
        out.extend_from_slice(&self.open[..self.len]);
        self.len = 0;
        self.next = 0;
        self.last = 0;
    }
}

/// A finite union of closed arcs, kept sorted and disjoint inside `[0, 2 pi]`.
///
/// ```
/// use ftw_workspace::{Arc, ArcSet};
/// use std::f64::consts::PI;
/// // Two arcs that overlap across the angle 0 merge into one.
/// let s = ArcSet::from_arc(Arc::new(-0.5, 0.25)).union(&ArcSet::from_arc(Arc::new(0.2, 1.0)));
/// assert_eq!(s.arcs().len(), 1);
/// assert!((s.measure() - 1.5).abs() < 1e-12);
/// assert!(s.contains_arc(Arc::new(-0.4, 0.9)));
/// assert!(!s.contains_arc(Arc::new(-0.6, 0.0)));
/// assert!(ArcSet::full().contains_arc(Arc::new(-PI, PI)));
/// ```
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ArcSet {
    /// Sorted, disjoint closed intervals `[a, b]`, `0 <= a <= b <= 2 pi`.
    intervals: Vec<(f64, f64)>,
}

impl ArcSet {
    /// The empty set.
    pub fn empty() -> ArcSet {
        ArcSet::default()
    }

    /// The full circle.
    pub fn full() -> ArcSet {
        ArcSet {
            intervals: vec![(0.0, TAU)],
        }
    }

    /// The set holding one arc.
    pub fn from_arc(arc: Arc) -> ArcSet {
        let mut s = ArcSet::empty();
        s.push_arc(arc);
        s.normalize();
        s
    }

    /// The union of the given arcs.
    ///
    /// The arcs of a curve's pieces come mostly in overlapping runs, so each
    /// interval is first merged into one of a few recent ones it overlaps
    /// (a private `Coalescer`); the set is the same, bit for bit, as sorting and
    /// merging them all, for fewer to sort.
    pub fn from_arcs<I: IntoIterator<Item = Arc>>(arcs: I) -> ArcSet {
        let mut s = ArcSet::empty();
        let mut open = Coalescer::default();
        for a in arcs {
            for iv in arc_intervals(a).into_iter().flatten() {
                open.push(iv, &mut s.intervals);
            }
        }
        open.flush(&mut s.intervals);
        s.normalize();
        s
    }

    /// Appends an arc's interval(s) without normalizing.
    fn push_arc(&mut self, arc: Arc) {
        self.intervals
            .extend(arc_intervals(arc).into_iter().flatten());
    }

    /// Sorts and merges overlapping or touching intervals.
    fn normalize(&mut self) {
        if self.intervals.len() <= 1 {
            return;
        }
        self.intervals.sort_by(|a, b| a.0.total_cmp(&b.0));
        let mut merged: Vec<(f64, f64)> = Vec::with_capacity(self.intervals.len());
        for &(a, b) in &self.intervals {
            match merged.last_mut() {
                Some(last) if a <= last.1 + ANGLE_EPS => last.1 = last.1.max(b),
                _ => merged.push((a, b)),
            }
        }
        self.intervals = merged;
    }

    /// True when the set has no point.
    pub fn is_empty(&self) -> bool {
        self.intervals.is_empty()
    }

    /// True when the set is the whole circle (up to [`ANGLE_EPS`]).
    pub fn is_full(&self) -> bool {
        self.measure() >= TAU - 2.0 * ANGLE_EPS && self.arcs().len() == 1
    }

    /// Lebesgue measure (total angle, radians) in `[0, 2 pi]`.
    pub fn measure(&self) -> f64 {
        self.intervals
            .iter()
            .map(|(a, b)| b - a)
            .sum::<f64>()
            .min(TAU)
    }

    /// The sorted, disjoint intervals inside `[0, 2 pi]` (an arc across 0 is two).
    pub fn intervals(&self) -> &[(f64, f64)] {
        &self.intervals
    }

    /// The set as maximal arcs on the circle: the intervals, with `[a, 2 pi]`
    /// and `[0, b]` joined into one arc across the angle 0.
    pub fn arcs(&self) -> Vec<Arc> {
        let iv = &self.intervals;
        match iv.len() {
            0 => Vec::new(),
            1 if iv[0].0 <= ANGLE_EPS && iv[0].1 >= TAU - ANGLE_EPS => vec![Arc::FULL],
            _ => {
                let first = iv[0];
                let last = iv[iv.len() - 1];
                let wraps = iv.len() > 1 && first.0 <= ANGLE_EPS && last.1 >= TAU - ANGLE_EPS;
                let mut out = Vec::with_capacity(iv.len());
                let inner = if wraps { &iv[1..iv.len() - 1] } else { &iv[..] };
                out.extend(inner.iter().map(|&(a, b)| Arc::from_start_width(a, b - a)));
                if wraps {
                    out.push(Arc::from_start_width(last.0, TAU - last.0 + first.1));
                }
                out
            }
        }
    }

    /// True when `theta` lies in the set.
    pub fn contains(&self, theta: f64) -> bool {
        let t = wrap_positive(theta);
        self.intervals
            .iter()
            .any(|&(a, b)| t >= a - ANGLE_EPS && t <= b + ANGLE_EPS)
            || (t >= TAU - ANGLE_EPS && self.contains(0.0))
    }

    /// `A subset of self` for an arc `A`: the test of condition C2.
    pub fn contains_arc(&self, arc: Arc) -> bool {
        if arc.is_full() {
            return self.is_full();
        }
        self.arcs().iter().any(|p| {
            if p.is_full() {
                return true;
            }
            let mut d = wrap_positive(arc.start - p.start);
            if d > TAU - ANGLE_EPS {
                d -= TAU;
            }
            d >= -ANGLE_EPS && d + arc.width <= p.width + ANGLE_EPS
        })
    }

    /// Union `self ∪ other`.
    pub fn union(&self, other: &ArcSet) -> ArcSet {
        let mut s = ArcSet {
            intervals: self
                .intervals
                .iter()
                .chain(&other.intervals)
                .copied()
                .collect(),
        };
        s.normalize();
        s
    }

    /// Adds an arc in place.
    pub fn insert(&mut self, arc: Arc) {
        self.push_arc(arc);
        self.normalize();
    }

    /// Intersection `self ∩ other`.
    pub fn intersection(&self, other: &ArcSet) -> ArcSet {
        let (mut i, mut j) = (0, 0);
        let (x, y) = (&self.intervals, &other.intervals);
        let mut out = Vec::new();
        while i < x.len() && j < y.len() {
            let a = x[i].0.max(y[j].0);
            let b = x[i].1.min(y[j].1);
            if a <= b {
                out.push((a, b));
            }
            if x[i].1 < y[j].1 {
                i += 1;
            } else {
                j += 1;
            }
        }
        let mut s = ArcSet { intervals: out };
        s.normalize();
        s
    }

    /// The set rotated by `delta`: `{theta + delta : theta in self}`.
    pub fn rotated(&self, delta: f64) -> ArcSet {
        ArcSet::from_arcs(
            self.arcs()
                .into_iter()
                .map(|a| Arc::from_start_width(a.start + delta, a.width)),
        )
    }

    /// The complement on the circle, `[0, 2 pi] \ self` (closed arcs: the
    /// shared ends stay in both).
    pub fn complement(&self) -> ArcSet {
        let mut arcs = Vec::new();
        let mut prev = 0.0;
        for &(a, b) in &self.intervals {
            if a > prev {
                arcs.push(Arc::new(prev, a));
            }
            prev = b;
        }
        if prev < TAU {
            arcs.push(Arc::new(prev, TAU));
        }
        ArcSet::from_arcs(arcs)
    }

    /// Minkowski difference `{a - t : a in arc, t in self}`.
    ///
    /// Condition C1 for the base joint: the rotations `beta` that bring a base
    /// angle `t` of the pre-image into the limit arc `A_1` are `A_1 - T`.
    pub fn subtracted_from(&self, arc: Arc) -> ArcSet {
        ArcSet::from_arcs(
            self.arcs()
                .into_iter()
                .map(|t| Arc::from_start_width(arc.start - t.end(), arc.width + t.width)),
        )
    }

    /// The rotations `beta` for which `arc ⊂ self + beta`, i.e.
    /// `{beta : arc - beta ⊂ self}`.
    ///
    /// Condition C2 for the base joint: a point rotated by `beta` about joint 1
    /// has the projection `P_1 + beta`, which must contain `A_1`.
    pub fn shifts_containing(&self, arc: Arc) -> ArcSet {
        if self.is_full() {
            return ArcSet::full();
        }
        if arc.is_full() {
            return ArcSet::empty();
        }
        ArcSet::from_arcs(self.arcs().into_iter().filter_map(|p| {
            let slack = p.width - arc.width;
            (slack >= -ANGLE_EPS)
                .then(|| Arc::from_start_width(arc.start - p.start - slack, slack.max(0.0)))
        }))
    }
}

#[cfg(test)]
mod tests {

    #[test]
    fn complement_covers_the_rest_of_the_circle() {
        let set =
            ArcSet::from_arc(Arc::new(-0.5, 0.25)).union(&ArcSet::from_arc(Arc::new(1.0, 2.0)));
        let rest = set.complement();
        assert!((set.measure() + rest.measure() - TAU).abs() < 1e-12);
        assert!(
            rest.contains(0.5) && rest.contains(3.0) && !rest.contains(0.0) && !rest.contains(1.5)
        );
        assert!(ArcSet::full().complement().is_empty());
        assert!(ArcSet::empty().complement().is_full());
    }

    #[test]
    fn rem_tau_is_rem_euclid_bit_for_bit() {
        let mut x = -20.0f64;
        let mut values = vec![
            -TAU,
            0.0,
            -0.0,
            TAU,
            2.0 * TAU,
            -1e-300,
            TAU - 1e-15,
            4.0 * TAU,
        ];
        while x < 20.0 {
            values.push(x);
            x += 0.000_731;
        }
        for v in values {
            for w in [v, v.next_up(), v.next_down()] {
                assert_eq!(rem_tau(w).to_bits(), w.rem_euclid(TAU).to_bits(), "{w}");
            }
        }
    }

    use super::*;
    use crate::curve::piece_arc;
    use proptest::prelude::*;

    /// Brute-force membership of an angle in an arc list, for the oracle tests.
    fn in_any(arcs: &[Arc], t: f64) -> bool {
        arcs.iter().any(|a| a.contains(t))
    }

    fn arc_strategy() -> impl Strategy<Value = Arc> {
        (-10.0..10.0f64, prop_oneof![Just(0.0), Just(TAU), 0.0..TAU])
            .prop_map(|(s, w)| Arc::from_start_width(s, w))
    }

    /// Sample angles away from every arc end, where membership is unambiguous.
    fn probes(arcs: &[Arc]) -> Vec<f64> {
        (0..720)
            .map(|k| (k as f64 + 0.37) * TAU / 720.0)
            .filter(|&t| {
                arcs.iter()
                    .all(|a| a.is_full() || (a.margin(t).abs() > 1e-9))
            })
            .collect()
    }

    #[test]
    fn arc_across_zero_is_split_and_rejoined() {
        let s = ArcSet::from_arc(Arc::new(-1.0, 1.0));
        assert_eq!(s.intervals().len(), 2);
        let arcs = s.arcs();
        assert_eq!(arcs.len(), 1);
        assert!((arcs[0].start() - (TAU - 1.0)).abs() < 1e-12);
        assert!((arcs[0].width() - 2.0).abs() < 1e-12);
    }

    #[test]
    fn zero_width_arc_is_contained_only_where_it_lies() {
        let s = ArcSet::from_arc(Arc::new(1.0, 2.0));
        assert!(s.contains_arc(Arc::point(1.5)));
        assert!(s.contains_arc(Arc::point(1.0)));
        assert!(!s.contains_arc(Arc::point(2.1)));
        assert!(s.contains_arc(Arc::point(1.5 + TAU)));
    }

    #[test]
    fn full_arc_needs_full_set() {
        let almost = ArcSet::from_arc(Arc::from_start_width(0.3, TAU - 1e-6));
        assert!(!almost.contains_arc(Arc::FULL));
        assert!(ArcSet::full().contains_arc(Arc::FULL));
        let joined = ArcSet::from_arcs([Arc::new(-2.0, 1.0), Arc::new(1.0, 4.5)]);
        assert!(joined.is_full());
    }

    #[test]
    fn shifts_containing_wraps_around() {
        // P = [-0.5, 0.5] (across zero), A = [1.0, 1.2]: A - beta in P for
        // beta in [0.7, 1.5].
        let p = ArcSet::from_arc(Arc::new(-0.5, 0.5));
        let b = p.shifts_containing(Arc::new(1.0, 1.2));
        let arcs = b.arcs();
        assert_eq!(arcs.len(), 1);
        assert!((arcs[0].start() - 0.7).abs() < 1e-12);
        assert!((arcs[0].width() - 0.8).abs() < 1e-12);
    }

    #[test]
    fn margin_is_signed_distance_to_the_arc() {
        let a = Arc::new(-0.5, 0.5);
        assert!((a.margin(0.0) - 0.5).abs() < 1e-12);
        assert!((a.margin(0.7) + 0.2).abs() < 1e-12);
        assert!((a.margin(-0.9) + 0.4).abs() < 1e-12);
        assert!((a.margin(PI) + (PI - 0.5)).abs() < 1e-12);
    }

    /// The union by the plain method: every interval pushed, then one sort
    /// and sweep.
    fn union_by_one_sort(arcs: &[Arc]) -> Vec<(u64, u64)> {
        let mut s = ArcSet::empty();
        for &a in arcs {
            s.push_arc(a);
        }
        s.normalize();
        s.intervals
            .iter()
            .map(|&(a, b)| (a.to_bits(), b.to_bits()))
            .collect()
    }

    /// Pieces of curves as the graphs give them: several branches at once,
    /// each a run of pieces sharing ends (up to a rounding), interleaved, with
    /// some jumps, crossings of `2 pi` and points.
    fn curve_pieces() -> impl Strategy<Value = Vec<Arc>> {
        (
            1usize..12,
            prop::collection::vec((-7.0f64..7.0, -0.4f64..0.4, 0u8..10), 1..120),
        )
            .prop_map(|(branches, steps)| {
                let mut at = vec![0.0f64; branches];
                for (b, x) in at.iter_mut().enumerate() {
                    *x = b as f64 * 1.3;
                }
                let mut out = Vec::new();
                for (k, (jump, step, kind)) in steps.into_iter().enumerate() {
                    let b = k % branches;
                    // Gaps around the sweep's tolerance `ANGLE_EPS`: some
                    // pieces start just inside it, some just beyond.
                    let from = match kind {
                        3 => at[b] + 0.9 * ANGLE_EPS,
                        4 => at[b] + 1.1 * ANGLE_EPS,
                        5 => at[b] + 1e-6,
                        _ => at[b],
                    };
                    let to = match kind {
                        0 => jump,
                        1 => from + step + 1e-13,
                        3..=5 => from + step.abs(),
                        _ => from + step,
                    };
                    out.push(if kind == 2 {
                        Arc::point(from)
                    } else {
                        piece_arc(from, to)
                    });
                    at[b] = to;
                }
                out
            })
    }

    #[test]
    fn coalescing_keeps_a_union_of_many_pieces_bit_for_bit() {
        // More runs than open slots, each long, so intervals are closed out
        // of the coalescer and merged again by the sort.
        let mut arcs = Vec::new();
        for k in 0..400 {
            let run = k % 13;
            let x = run as f64 * 0.47 + (k / 13) as f64 * 0.011;
            arcs.push(piece_arc(x, x + 0.011));
        }
        arcs.push(Arc::new(6.2, 6.4));
        arcs.push(Arc::FULL);
        let mut no_full = arcs.clone();
        no_full.pop();
        for a in [&arcs, &no_full] {
            let s = ArcSet::from_arcs(a.iter().copied());
            let bits: Vec<(u64, u64)> = s
                .intervals
                .iter()
                .map(|&(x, y)| (x.to_bits(), y.to_bits()))
                .collect();
            assert_eq!(bits, union_by_one_sort(a));
        }
    }

    proptest! {
        #[test]
        fn coalescing_gives_the_union_of_one_sort_bit_for_bit(arcs in curve_pieces()) {
            let s = ArcSet::from_arcs(arcs.iter().copied());
            let bits: Vec<(u64, u64)> =
                s.intervals.iter().map(|&(a, b)| (a.to_bits(), b.to_bits())).collect();
            prop_assert_eq!(bits, union_by_one_sort(&arcs));
        }

        #[test]
        fn union_matches_brute_force(arcs in prop::collection::vec(arc_strategy(), 0..6)) {
            let s = ArcSet::from_arcs(arcs.iter().copied());
            for t in probes(&arcs) {
                prop_assert_eq!(s.contains(t), in_any(&arcs, t), "t = {}", t);
            }
            // Normal form: sorted, disjoint, inside [0, 2 pi].
            for w in s.intervals().windows(2) {
                prop_assert!(w[0].1 < w[1].0);
            }
            for &(a, b) in s.intervals() {
                prop_assert!(0.0 <= a && a <= b && b <= TAU);
            }
        }

        #[test]
        fn measure_matches_sampling(arcs in prop::collection::vec(arc_strategy(), 0..6)) {
            let s = ArcSet::from_arcs(arcs.iter().copied());
            let n = 20_000;
            let hits = (0..n).filter(|k| in_any(&arcs, (*k as f64 + 0.5) * TAU / n as f64)).count();
            let sampled = hits as f64 * TAU / n as f64;
            prop_assert!((s.measure() - sampled).abs() <= arcs.len() as f64 * 2.0 * TAU / n as f64 + 1e-9);
        }

        #[test]
        fn intersection_matches_brute_force(
            x in prop::collection::vec(arc_strategy(), 0..4),
            y in prop::collection::vec(arc_strategy(), 0..4),
        ) {
            let s = ArcSet::from_arcs(x.iter().copied()).intersection(&ArcSet::from_arcs(y.iter().copied()));
            let all: Vec<Arc> = x.iter().chain(&y).copied().collect();
            for t in probes(&all) {
                prop_assert_eq!(s.contains(t), in_any(&x, t) && in_any(&y, t), "t = {}", t);
            }
        }

        #[test]
        fn containment_matches_brute_force(
            p in prop::collection::vec(arc_strategy(), 0..4),
            a in arc_strategy(),
        ) {
            let set = ArcSet::from_arcs(p.iter().copied());
            // Brute force: every sample of the arc (ends included) is in the set.
            let samples = 2000;
            let brute = (0..=samples).all(|k| set.contains(a.start() + a.width() * k as f64 / samples as f64));
            let exact = set.contains_arc(a);
            // Sampling can only miss a gap narrower than the sample step.
            if exact { prop_assert!(brute); }
            if brute && !exact {
                let gaps_narrow = set.arcs().len() > 1 || set.measure() > TAU - 1e-2;
                prop_assert!(gaps_narrow);
            }
        }

        #[test]
        fn shifts_containing_matches_brute_force(
            p in prop::collection::vec(arc_strategy(), 0..4),
            a in arc_strategy(),
            beta in 0.0..TAU,
        ) {
            let set = ArcSet::from_arcs(p.iter().copied());
            let shifts = set.shifts_containing(a);
            let b_margin = shifts.arcs().iter().map(|s| s.margin(beta).abs()).fold(f64::INFINITY, f64::min);
            prop_assume!(b_margin > 1e-9);
            let moved = Arc::from_start_width(a.start() - beta, a.width());
            prop_assert_eq!(shifts.contains(beta), set.contains_arc(moved));
        }

        #[test]
        fn subtracted_from_matches_brute_force(
            t in prop::collection::vec(arc_strategy(), 0..3),
            a in arc_strategy(),
            x in 0.0..TAU,
        ) {
            let set = ArcSet::from_arcs(t.iter().copied());
            let diff = set.subtracted_from(a);
            let m = diff.arcs().iter().map(|s| s.margin(x).abs()).fold(f64::INFINITY, f64::min);
            prop_assume!(m > 1e-6);
            // x in A - T  iff  the arc A - x meets an arc t of T, and two arcs
            // meet iff one contains the other's start.
            let moved = Arc::from_start_width(a.start() - x, a.width());
            let brute = set.arcs().iter().any(|t| t.contains(moved.start()) || moved.contains(t.start()));
            prop_assert_eq!(diff.contains(x), brute);
        }
    }
}
