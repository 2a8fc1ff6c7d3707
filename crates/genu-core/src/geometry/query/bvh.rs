//! The bounding-volume hierarchy over a mesh's triangles, and the per-face tables built on
//! two threads for large meshes.

use crate::geometry::mesh::TriMesh;
use crate::math::Vec3;

#[derive(Debug, Clone)]
pub(super) struct Node {
    pub(super) lo: Vec3,
    pub(super) hi: Vec3,
    /// For leaves: first triangle index into `order`; for inner nodes: the right child.
    pub(super) start: u32,
    /// Leaf: triangle count; inner: 0.
    pub(super) count: u32,
}

pub(super) const LEAF: usize = 4;

/// Meshes of at least this many faces build their per-face tables and their hierarchy on two
/// threads.
pub(super) const TWO_THREADS: usize = 8192;

/// The bounding-volume hierarchy over a mesh's triangles: median splits along the longest
/// axis of each node's box, leaves of at most `LEAF` triangles; (nodes, triangle order).
pub(super) fn build_bvh(mesh: &TriMesh) -> (Vec<Node>, Vec<u32>) {
    hierarchy(mesh, mesh.faces.len() >= TWO_THREADS)
}

/// The hierarchy, its root's two subtrees built on two threads if `two_threads` (the same
/// result either way).
pub(super) fn hierarchy(mesh: &TriMesh, two_threads: bool) -> (Vec<Node>, Vec<u32>) {
    let nf = mesh.faces.len();
    let boxes: Vec<(Vec3, Vec3)> = (0..nf)
        .map(|i| {
            let [a, b, c] = mesh.tri(i);
            (a.inf(&b).inf(&c), a.sup(&b).sup(&c))
        })
        .collect();
    let centroids: Vec<Vec3> = (0..nf)
        .map(|i| {
            let [a, b, c] = mesh.tri(i);
            (a + b + c) / 3.0
        })
        .collect();
    let mut order: Vec<u32> = (0..nf as u32).collect();
    let mut nodes = Vec::new();
    if !two_threads {
        build_node(&boxes, &mut nodes, &mut order, &centroids, 0);
        return (nodes, order);
    }
    // the root's two subtrees on two threads, the right one's nodes appended
    // after the left one's — the same array, in the same depth-first order, as one thread
    // makes
    let Some(mid) = split(&boxes, &mut nodes, &mut order, &centroids, 0) else {
        return (nodes, order);
    };
    let (left, right) = order.split_at_mut(mid);
    let mut right_nodes = Vec::new();
    std::thread::scope(|s| {
        let h = s.spawn(|| build_node(&boxes, &mut right_nodes, right, &centroids, mid));
        build_node(&boxes, &mut nodes, left, &centroids, 0);
        h.join().unwrap_or_else(|e| std::panic::resume_unwind(e));
    });
    let offset = nodes.len() as u32;
    nodes[0].start = offset;
    nodes[0].count = 0;
    nodes.extend(right_nodes.into_iter().map(|mut n| {
        if n.count == 0 {
            n.start += offset;
        }
        n
    }));
    (nodes, order)
}

/// Pushes the node over `order` (the faces from `base` on) and, unless it is a leaf, orders
/// them about the median of their centroids along the node's longest axis; returns the split
/// (within `order`), or `None` for a leaf.
pub(super) fn split(
    boxes: &[(Vec3, Vec3)],
    nodes: &mut Vec<Node>,
    order: &mut [u32],
    cent: &[Vec3],
    base: usize,
) -> Option<usize> {
    let mut lo = Vec3::repeat(f64::INFINITY);
    let mut hi = Vec3::repeat(f64::NEG_INFINITY);
    for &t in order.iter() {
        let (a, b) = &boxes[t as usize];
        lo = lo.inf(a);
        hi = hi.sup(b);
    }
    nodes.push(Node {
        lo,
        hi,
        start: base as u32,
        count: order.len() as u32,
    });
    if order.len() <= LEAF {
        return None;
    }
    let ext = hi - lo;
    let axis = if ext.x >= ext.y && ext.x >= ext.z {
        0
    } else if ext.y >= ext.z {
        1
    } else {
        2
    };
    let mid = order.len() / 2;
    order.select_nth_unstable_by(mid, |&a, &b| {
        cent[a as usize][axis].total_cmp(&cent[b as usize][axis])
    });
    Some(mid)
}

/// Builds the subtree over `order` (the faces from `base` on) into `nodes`; returns its root's
/// index. An inner node's `start` is its right child's index, its `count` 0.
pub(super) fn build_node(
    boxes: &[(Vec3, Vec3)],
    nodes: &mut Vec<Node>,
    order: &mut [u32],
    cent: &[Vec3],
    base: usize,
) -> usize {
    let id = nodes.len();
    let Some(mid) = split(boxes, nodes, order, cent, base) else {
        return id;
    };
    let (left, right) = order.split_at_mut(mid);
    build_node(boxes, nodes, left, cent, base);
    let r = build_node(boxes, nodes, right, cent, base + mid);
    nodes[id].start = r as u32;
    nodes[id].count = 0;
    id
}

/// `(0..n).map(f).collect()`, by two threads (half the indices each) when `n` is large; the
/// same values in the same order either way.
pub(super) fn per_face<T: Send>(n: usize, f: impl Fn(usize) -> T + Sync) -> Vec<T> {
    if n < TWO_THREADS {
        return (0..n).map(f).collect();
    }
    let mid = n / 2;
    let (mut a, b) = std::thread::scope(|s| {
        let h = s.spawn(|| (mid..n).map(&f).collect::<Vec<T>>());
        let a: Vec<T> = (0..mid).map(&f).collect();
        (a, h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
    });
    a.extend(b);
    a
}

#[inline]
pub(super) fn box_dist2(p: &Vec3, lo: &Vec3, hi: &Vec3) -> f64 {
    let mut d = 0.0;
    for k in 0..3 {
        let e = (lo[k] - p[k]).max(0.0).max(p[k] - hi[k]);
        d += e * e;
    }
    d
}
