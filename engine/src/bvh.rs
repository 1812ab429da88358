//! A bounding-volume hierarchy over the scene's top-level object boxes.
//!
//! Built once per scene (median split on the longest axis of the centroids). Unbounded objects (planes,
//! infinite cylinders) are kept aside and are returned by every query. Queries take a predicate on boxes
//! and return the indices of the objects whose box passes, pruning whole subtrees whose box fails.
//!
//! Moving objects are kept aside too, as a short list whose boxes every query tests: a mover
//! changes its box every tick, and a tree built around where it was would soon bound it badly. An
//! edit that grows a still object's box refits the tree's boxes bottom-up ([`Bvh::set_box`]),
//! which keeps every query's answer what a tree built anew would give (an answer is the set of
//! objects whose own box passes, whatever the tree's shape).

use crate::bounds::Aabb;

#[derive(Clone, Debug)]
struct BvhNode {
    bounds: Aabb,
    /// Leaf: `items[first..first + count]`; inner: children at `first` and `first + 1`.
    first: u32,
    count: u32,
}

/// The hierarchy.
#[derive(Clone, Debug, Default)]
pub struct Bvh {
    nodes: Vec<BvhNode>,
    items: Vec<u32>,
    unbounded: Vec<u32>,
    /// Objects outside the tree, tested one by one (moving objects), ascending.
    dynamic: Vec<u32>,
    /// Each object's own box, by id.
    boxes: Vec<Aabb>,
}

const LEAF_SIZE: usize = 4;

impl Bvh {
    /// Build over `boxes` (index = object id).
    pub fn build(boxes: &[Aabb]) -> Bvh {
        Bvh::build_with(boxes, &[])
    }

    /// Build over `boxes`, keeping the objects `dynamic` (ascending ids) out of the tree.
    pub fn build_with(boxes: &[Aabb], dynamic: &[u32]) -> Bvh {
        let mut bvh = Bvh {
            boxes: boxes.to_vec(),
            dynamic: dynamic.to_vec(),
            ..Bvh::default()
        };
        let mut finite: Vec<u32> = Vec::new();
        for (i, b) in boxes.iter().enumerate() {
            if dynamic.binary_search(&(i as u32)).is_ok() {
                continue;
            }
            if b.is_finite() {
                finite.push(i as u32);
            } else {
                bvh.unbounded.push(i as u32);
            }
        }
        if !finite.is_empty() {
            bvh.nodes.push(BvhNode {
                bounds: Aabb::EMPTY,
                first: 0,
                count: 0,
            });
            bvh.split(0, &mut finite, boxes);
        }
        bvh
    }

    fn split(&mut self, node: usize, items: &mut [u32], boxes: &[Aabb]) {
        let bounds = items
            .iter()
            .fold(Aabb::EMPTY, |a, &i| a.union(&boxes[i as usize]));
        self.nodes[node].bounds = bounds;
        if items.len() <= LEAF_SIZE {
            self.nodes[node].first = self.items.len() as u32;
            self.nodes[node].count = items.len() as u32;
            self.items.extend_from_slice(items);
            return;
        }
        let cb = items.iter().fold(Aabb::EMPTY, |a, &i| {
            let c = boxes[i as usize].center();
            a.union(&Aabb { lo: c, hi: c })
        });
        let ext = cb.hi - cb.lo;
        let axis = if ext.x >= ext.y && ext.x >= ext.z {
            0
        } else if ext.y >= ext.z {
            1
        } else {
            2
        };
        let mid = items.len() / 2;
        items.select_nth_unstable_by(mid, |&a, &b| {
            boxes[a as usize].center()[axis].total_cmp(&boxes[b as usize].center()[axis])
        });
        let left = self.nodes.len();
        self.nodes[node].first = left as u32;
        self.nodes[node].count = 0;
        for _ in 0..2 {
            self.nodes.push(BvhNode {
                bounds: Aabb::EMPTY,
                first: 0,
                count: 0,
            });
        }
        let (a, b) = items.split_at_mut(mid);
        self.split(left, a, boxes);
        self.split(left + 1, b, boxes);
    }

    /// Ids of the unbounded objects, ascending.
    pub fn unbounded(&self) -> &[u32] {
        &self.unbounded
    }

    /// Replace object `id`'s box: a moving object's is only stored; a still object's box is
    /// stored and the tree's boxes refit around it (children follow their parent in the node
    /// list, so one backward pass does it). A still object may not become unbounded.
    pub fn set_box(&mut self, id: u32, b: Aabb) {
        self.boxes[id as usize] = b;
        if self.dynamic.binary_search(&id).is_ok() {
            return;
        }
        for n in (0..self.nodes.len()).rev() {
            let node = &self.nodes[n];
            let bounds = if node.count > 0 {
                let range = node.first as usize..(node.first + node.count) as usize;
                self.items[range]
                    .iter()
                    .fold(Aabb::EMPTY, |a, &i| a.union(&self.boxes[i as usize]))
            } else {
                let f = node.first as usize;
                self.nodes[f].bounds.union(&self.nodes[f + 1].bounds)
            };
            self.nodes[n].bounds = bounds;
        }
    }

    /// Ids of all objects whose box passes `keep` (unbounded objects always), in ascending order.
    pub fn query(&self, mut keep: impl FnMut(&Aabb) -> bool, out: &mut Vec<u32>) {
        out.clear();
        out.extend_from_slice(&self.unbounded);
        for &i in &self.dynamic {
            if keep(&self.boxes[i as usize]) {
                out.push(i);
            }
        }
        if self.nodes.is_empty() {
            out.sort_unstable();
            return;
        }
        let mut stack = vec![0usize];
        while let Some(n) = stack.pop() {
            let node = &self.nodes[n];
            if !keep(&node.bounds) {
                continue;
            }
            if node.count > 0 {
                let range = node.first as usize..(node.first + node.count) as usize;
                for &i in &self.items[range] {
                    if node.count == 1 || keep(&self.boxes[i as usize]) {
                        out.push(i);
                    }
                }
            } else {
                stack.push(node.first as usize);
                stack.push(node.first as usize + 1);
            }
        }
        out.sort_unstable();
    }
}
