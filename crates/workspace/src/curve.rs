//! Pieces shared by the pre-image graphs of `spatial.rs`, `pose.rs` and
//! `pose_general.rs`: angle differences along a curve piece, the arcs a joint
//! sweeps over the graph's pieces, and the graph's connected components
//! (the self-motion manifolds).

use crate::arc::{rem_tau, wrap_positive, Arc, ArcSet};
use crate::spatial::Joints;
use std::f64::consts::{PI, TAU};

/// Circular distance between two angles, in `[0, pi]`.
pub(crate) fn circ_dist(a: f64, b: f64) -> f64 {
    let d = wrap_positive(a - b);
    d.min(TAU - d)
}

/// `b - a` wrapped into `(-pi, pi]`.
pub(crate) fn signed_diff(a: f64, b: f64) -> f64 {
    let mut d = rem_tau(b - a);
    if d > PI {
        d -= TAU;
    }
    d
}

/// The arc swept by a joint along a short curve piece from `a` to `b` (the
/// shorter way round).
pub(crate) fn piece_arc(a: f64, b: f64) -> Arc {
    let d = signed_diff(a, b);
    if d >= 0.0 {
        Arc::from_start_width(a, d)
    } else {
        Arc::from_start_width(b, -d)
    }
}

/// Arcs of joint `i` over the curve pieces `edges` between `vertices` whose
/// ends satisfy `margin >= 0`, with the partial pieces where the margin
/// changes sign (linear interpolation of the margin along the piece), and the
/// isolated vertices (a zero-width sample row, a lone root) that satisfy it.
/// Without `margin` every piece and vertex counts.
pub(crate) fn joint_arcs(
    vertices: &[Joints],
    edges: &[(usize, usize)],
    i: usize,
    margin: Option<&dyn Fn(&Joints) -> f64>,
) -> ArcSet {
    let mut arcs = Vec::with_capacity(edges.len());
    let mut degree = vec![0usize; vertices.len()];
    for &(a, b) in edges {
        degree[a] += 1;
        degree[b] += 1;
        let (va, vb) = (&vertices[a], &vertices[b]);
        let (ma, mb) = margin.map_or((1.0, 1.0), |m| (m(va), m(vb)));
        if ma >= 0.0 && mb >= 0.0 {
            arcs.push(piece_arc(va[i], vb[i]));
        } else if ma >= 0.0 || mb >= 0.0 {
            let t = ma / (ma - mb);
            let cut = va[i] + t * signed_diff(va[i], vb[i]);
            arcs.push(if ma >= 0.0 {
                piece_arc(va[i], cut)
            } else {
                piece_arc(cut, vb[i])
            });
        }
    }
    for (v, cfg) in vertices.iter().enumerate() {
        if degree[v] == 0 && margin.is_none_or(|m| m(cfg) >= 0.0) {
            arcs.push(Arc::point(cfg[i]));
        }
    }
    ArcSet::from_arcs(arcs)
}

/// Connected components of the graph on `n` vertices with `edges`
/// (union-find): the component of each vertex, numbered in order of first
/// appearance, and their number.
pub(crate) fn connected_components(n: usize, edges: &[(usize, usize)]) -> (Vec<usize>, usize) {
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut x: usize) -> usize {
        while p[x] != x {
            p[x] = p[p[x]];
            x = p[x];
        }
        x
    }
    for &(a, b) in edges {
        let (ra, rb) = (find(&mut parent, a), find(&mut parent, b));
        if ra != rb {
            parent[ra] = rb;
        }
    }
    let mut label = vec![usize::MAX; n];
    let mut count = 0;
    let component = (0..n)
        .map(|v| {
            let r = find(&mut parent, v);
            if label[r] == usize::MAX {
                label[r] = count;
                count += 1;
            }
            label[r]
        })
        .collect();
    (component, count)
}
