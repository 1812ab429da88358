//! A world-space grid over one object's box whose cells hold the object's tape pruned to what
//! the cell requires (see [`crate::prune`]): a sample inside a cell runs only the operands that
//! can change the field there, and gets the full tape's value and gradient bit for bit.
//!
//! Cells are pruned the first time a sample lands in them, from any thread, and keep their
//! tape for the scene's life: every frame and the collision queries share them. Cells that prune
//! alike share one compiled tape (their pruning keys are equal); a cell where nothing can be
//! dropped shares the full tape. Which cell's tape a sample gets never changes a value, so the
//! images do not depend on which thread built a cell first.
//!
//! Only objects with enough structure to prune get a grid ([`MIN_NODES`]), and only where a
//! sample of cells shows pruning cuts most of the shape ([`Cells::pays`]): finding a sample's cell
//! costs about what a few primitives do. The colonnade's stone (columns, beams and arches in one
//! smooth blend) keeps 98 % of its nodes in the average cell, since its parts are near each other
//! all through the hall, and with a grid it took 1.4 % more instructions per frame; so it gets
//! none. A blend of 121 spheres over a 40 m square keeps 45 of its 361 nodes in the average cell.
//!
//! Reach trees (how far along a ray the field stays positive) look beyond the cell, so they run
//! the whole tape; in a cone march most samples are reaches, which is what limits the gain today
//! (see `docs/performance.md`). Clamping a pruned reach to the cell's ball would be exact too.
//! So would a cell's reach where its pruning only dropped cuts and intersected operands (the
//! pruned field is then nowhere above the full one, so its reach holds for it): that was tried
//! on `proc:1 --carves 500` and dropped, since the reach samples that land in one cell are few:
//! of 171,605 reach samples of objects with a grid in a 640x360 frame, 1,532 had all their
//! lanes in one cell (with three coarser levels of cells as well, not many more), the others
//! being outside the object's box (a scan runs every object whose box is within the best
//! distance or reach) or spanning cells; images were identical and instructions per frame
//! 545.34M → 549.01M (553.65M with the coarser levels).
//!
//! **Edits.** Since a cell's tape depends only on the object's shape and the cell's ball, an
//! edit that changes an object (a moved part, a carved hole) invalidates exactly the cells whose
//! balls its box reaches: clearing those slots (and the variants no cell uses any more) makes
//! them prune again on their next sample; every other cell keeps its tape.

use crate::bounds::Aabb;
use crate::field::FieldLane;
use crate::primitive::V3;
use crate::prune::prune;
use crate::shape::Shape;
use crate::tape::{self, Tape};
use glam::{DVec3, Vec3};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, OnceLock};

/// Fewest nodes an object's shape has for it to get a grid.
pub const MIN_NODES: usize = 8;

/// Cells sampled to decide whether a grid pays, and the share of the shape's nodes its pruned
/// shapes may keep on average for it to (see [`Cells::pays`]).
pub const SAMPLES: usize = 64;
pub const KEEP_AT_MOST: f64 = 0.7;

/// Cells along the grid's longest axis.
pub const CELLS_ALONG: u32 = 32;

/// The grid of one object.
pub struct Cells {
    /// The grid's low corner relative to the object's anchor, the cells' side and its inverse.
    lo: Vec3,
    side: f64,
    inv: f32,
    dims: [u32; 3],
    /// The object's shape in world coordinates, its anchor and its full tape.
    shape: Shape,
    anchor: DVec3,
    full: Arc<Tape>,
    /// Each cell's tape, once a sample has landed in it.
    slots: Vec<OnceLock<Arc<Tape>>>,
    /// The distinct prunings compiled so far, by key.
    variants: Mutex<HashMap<Vec<u64>, Arc<Tape>>>,
}

impl std::fmt::Debug for Cells {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Cells")
            .field("dims", &self.dims)
            .field("side", &self.side)
            .finish()
    }
}

/// What a grid has built so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CellStats {
    /// Grids (one per object that has one).
    pub grids: usize,
    pub cells: usize,
    /// Cells whose tape has been pruned.
    pub built: usize,
    /// Distinct pruned tapes compiled (cells that drop nothing share the full tape).
    pub variants: usize,
}

impl Cells {
    /// A grid over `bounds` (the object's world box) for `shape` compiled as `full` relative to
    /// `anchor`, or `None` where a grid would not pay (a small or unbounded shape).
    pub fn new(shape: &Shape, bounds: &Aabb, anchor: DVec3, full: Arc<Tape>) -> Option<Cells> {
        if !bounds.is_finite() || shape.node_count() < MIN_NODES {
            return None;
        }
        let size = bounds.hi - bounds.lo;
        let side = size.max_element() / CELLS_ALONG as f64;
        if side <= 0.0 || !side.is_finite() {
            return None;
        }
        let dims = (size / side).ceil().max(DVec3::ONE).as_uvec3().to_array();
        let count = dims.iter().map(|&d| d as usize).product();
        let cells = Cells {
            lo: (bounds.lo - anchor).as_vec3(),
            side,
            inv: (1.0 / side) as f32,
            dims,
            shape: shape.clone(),
            anchor,
            full,
            slots: (0..count).map(|_| OnceLock::new()).collect(),
            variants: Mutex::new(HashMap::new()),
        };
        cells.pays().then_some(cells)
    }

    /// Does pruning cut enough, judged on [`SAMPLES`] cells spread evenly through the grid? Finding
    /// a sample's cell costs about what a few primitives do, so the pruned shapes must keep at most
    /// [`KEEP_AT_MOST`] of the shape's nodes on average (the colonnade's stone keeps 98 % of its
    /// nodes, and its grid cost 1.4 % more instructions per frame than its whole tape).
    fn pays(&self) -> bool {
        let n = self.slots.len();
        let full = self.shape.node_count() as f64;
        let samples = SAMPLES.min(n);
        let kept: f64 = (0..samples)
            .map(|k| {
                let (centre, r) = self.ball(k * n / samples);
                prune(&self.shape, centre, r).shape.node_count() as f64
            })
            .sum();
        kept / samples as f64 <= KEEP_AT_MOST * full
    }

    /// The cell that holds every lane of `q` (relative to the anchor), if one does.
    #[inline(always)]
    pub(crate) fn locate<L: FieldLane>(&self, q: V3<L>) -> Option<usize> {
        let inv = L::splat(self.inv);
        let g = V3::new(
            (q.x - L::splat(self.lo.x)) * inv,
            (q.y - L::splat(self.lo.y)) * inv,
            (q.z - L::splat(self.lo.z)) * inv,
        );
        let c = [L::first(g.x), L::first(g.y), L::first(g.z)].map(f32::floor);
        let [dx, dy, dz] = self.dims;
        if !(c[0] >= 0.0
            && c[1] >= 0.0
            && c[2] >= 0.0
            && c[0] < dx as f32
            && c[1] < dy as f32
            && c[2] < dz as f32)
        {
            return None;
        }
        let inside = g.x.cmp_ge(L::splat(c[0]))
            & g.y.cmp_ge(L::splat(c[1]))
            & g.z.cmp_ge(L::splat(c[2]))
            & g.x.cmp_lt(L::splat(c[0] + 1.0))
            & g.y.cmp_lt(L::splat(c[1] + 1.0))
            & g.z.cmp_lt(L::splat(c[2] + 1.0));
        if !L::all(inside) {
            return None;
        }
        Some(c[0] as usize + dx as usize * (c[1] as usize + dy as usize * c[2] as usize))
    }

    /// The tape of cell `i` (pruned on first use).
    #[inline(always)]
    pub(crate) fn tape(&self, i: usize) -> &Tape {
        self.slots[i].get_or_init(|| self.build(i))
    }

    /// The tape for the lanes of `q` (relative to the anchor): their cell's, or the full one
    /// where they are not all in one cell.
    #[inline(always)]
    pub(crate) fn pick<L: FieldLane>(&self, q: V3<L>) -> &Tape {
        match self.locate(q) {
            Some(i) => self.tape(i),
            None => &self.full,
        }
    }

    /// Cell `i`'s centre in world coordinates, and the radius of the ball around it that holds
    /// the cell.
    pub fn ball(&self, i: usize) -> (DVec3, f64) {
        let [dx, dy, _] = self.dims.map(|d| d as usize);
        let c = DVec3::new(
            (i % dx) as f64,
            ((i / dx) % dy) as f64,
            (i / (dx * dy)) as f64,
        );
        let centre = self.anchor + self.lo.as_dvec3() + (c + 0.5) * self.side;
        (centre, self.side * 3f64.sqrt() * 0.5)
    }

    fn build(&self, i: usize) -> Arc<Tape> {
        let (centre, r) = self.ball(i);
        let pruned = prune(&self.shape, centre, r);
        if pruned.dropped == 0 {
            return self.full.clone();
        }
        let mut variants = self.variants.lock().unwrap_or_else(|e| e.into_inner());
        variants
            .entry(pruned.key)
            .or_insert_with(|| {
                // A pruned shape is a part of one that compiled, so it compiles too.
                Arc::new(
                    tape::compile(&pruned.shape, self.anchor)
                        .unwrap_or_else(|_| (*self.full).clone()),
                )
            })
            .clone()
    }

    /// This grid for the object edited into `shape` (compiled as `full`, relative to the same
    /// anchor and over the same box): the cells whose balls come within `reach` of `centre`
    /// (world) start empty (they prune again on their next sample), every other cell keeps its
    /// tape. The caller vouches that the edit leaves the field unchanged, bit for bit, farther
    /// than `reach` from `centre`. Cleared are the cells in the box around that ball grown by a
    /// cell's ball (a few more than the ball itself reaches), found by index, so an edit costs a
    /// copy of the slots (shared tapes) and not a test per cell. Returns the grid and how many
    /// cells were cleared.
    pub fn edited(
        &self,
        shape: &Shape,
        full: Arc<Tape>,
        centre: DVec3,
        reach: f64,
    ) -> (Cells, usize) {
        let mut slots = self.slots.clone();
        let grow = reach + self.side * 3f64.sqrt() * 0.5;
        let lo = self.anchor + self.lo.as_dvec3();
        let range = |axis: usize| {
            let a = ((centre[axis] - grow - lo[axis]) / self.side).floor();
            let b = ((centre[axis] + grow - lo[axis]) / self.side).floor();
            let d = self.dims[axis] as f64;
            (a.clamp(0.0, d) as usize, (b + 1.0).clamp(0.0, d) as usize)
        };
        let ([x0, y0, z0], [x1, y1, z1]) = {
            let (r0, r1, r2) = (range(0), range(1), range(2));
            ([r0.0, r1.0, r2.0], [r0.1, r1.1, r2.1])
        };
        let [dx, dy, _] = self.dims.map(|d| d as usize);
        let mut cleared = 0;
        for z in z0..z1 {
            for y in y0..y1 {
                for x in x0..x1 {
                    slots[x + dx * (y + dy * z)] = OnceLock::new();
                    cleared += 1;
                }
            }
        }
        let cells = Cells {
            lo: self.lo,
            side: self.side,
            inv: self.inv,
            dims: self.dims,
            shape: shape.clone(),
            anchor: self.anchor,
            full,
            slots,
            variants: Mutex::new(HashMap::new()),
        };
        (cells, cleared)
    }

    /// Cell `i`'s tape, if it has been built (to check which cells an edit kept).
    pub fn built(&self, i: usize) -> Option<&Arc<Tape>> {
        self.slots[i].get()
    }

    /// Cells in the grid.
    pub fn len(&self) -> usize {
        self.slots.len()
    }

    /// A grid always has a cell; for symmetry with [`Cells::len`].
    pub fn is_empty(&self) -> bool {
        self.slots.is_empty()
    }

    /// How much of the grid has been built.
    pub fn stats(&self) -> CellStats {
        CellStats {
            grids: 1,
            cells: self.slots.len(),
            built: self.slots.iter().filter(|s| s.get().is_some()).count(),
            variants: self.variants.lock().map(|v| v.len()).unwrap_or(0),
        }
    }
}
