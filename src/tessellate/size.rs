//! How large a forward renderer's mesh will be, found before the renderer is made: what the
//! memory budget counts ([`crate::limits`]).
//!
//! Under the distance rule the mesh is the plan's lattice, counted without building it. Under
//! the error rule it is whatever the refinement makes of the coarse lattice for the views
//! rendered, which no formula of the scene's numbers predicts: a few hundred vertices for a
//! sphere far away, tens of thousands for a concave mirror's folds. So the size is measured:
//! the coarse lattice is refined for a few of the frames the command renders
//! ([`sampled_frames`]) as the renderer refines it (with the default solver), and the largest mesh is
//! counted with a margin for the path ([`PATH_MARGIN`]). The trial stops at the vertices the
//! budget could hold; a trial stopped there counts the refinement cap instead, and a lattice
//! already past them counts itself with the refinement's state (both of which the budget then
//! refuses).

use super::mesh::{plan, plan_counts};
use super::refine::{refine_for_view_within, refinement_cap};
use super::*;
use crate::reflect::Solver;

/// The sizes of a virtual mesh that a forward renderer holds.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct MeshSize {
    pub vertices: u64,
    pub triangles: u64,
    /// Made by the error rule's refinement, whose state each vertex carries too.
    pub refined: bool,
}

/// Along a camera path the followed mesh keeps splits a refinement from scratch would not make
/// (its hysteresis, [`refine::MERGE_FRACTION`]) and meets views between the sampled ones: what
/// the sampled refinements added to the lattice is counted this many times over (the toy
/// room's path holds about 10 % more than a refinement from scratch).
pub const PATH_MARGIN: f64 = 1.5;

/// The frames of `frames` (rendered in order from its start) whose views a trial refinement
/// measures: the first, the middle and the last.
pub fn sampled_frames(frames: std::ops::Range<u32>) -> Vec<u32> {
    let (a, b) = (frames.start, frames.end.max(frames.start + 1));
    let mut f = vec![a, a + (b - 1 - a) / 2, b - 1];
    f.dedup();
    f
}

/// The coarse lattice of `scene` as planned (counted without building it): the distance
/// rule's mesh, the error rule's start.
pub fn lattice_size(scene: &Scene) -> MeshSize {
    let (vertices, triangles) = plan_counts(&plan(scene));
    MeshSize {
        vertices,
        triangles,
        refined: false,
    }
}

/// The least mesh the forward renderer of `scene` holds, whatever the view: its lattice, under
/// the error rule with the refinement's state (a refinement only adds to it). A command whose
/// floor is past the budget is refused without trial refinements.
pub fn mesh_floor(scene: &Scene) -> MeshSize {
    MeshSize {
        refined: scene.tessellation.rule == Rule::Error,
        ..lattice_size(scene)
    }
}

/// The largest mesh the forward renderer of `scene` can hold, whatever the view: the lattice,
/// or under the error rule its refinement cap ([`refinement_cap`]; a conforming triangle mesh
/// has about two triangles a vertex).
pub fn mesh_bound(scene: &Scene) -> MeshSize {
    let lattice = lattice_size(scene);
    if scene.tessellation.rule == Rule::Distance {
        return lattice;
    }
    let cap = refinement_cap(&scene.tessellation, lattice.vertices);
    MeshSize {
        vertices: cap,
        triangles: cap.saturating_mul(2).max(lattice.triangles),
        refined: true,
    }
}

/// The mesh the forward renderer of `scene` holds while it renders `frames` (indices of the
/// scene's camera path, [`sampled_frames`]), trial refinements holding at most `most` vertices
/// ([`mesh_bound`] where one would pass them).
pub fn mesh_size(scene: &Scene, frames: &[u32], most: u64) -> MeshSize {
    let bound = mesh_bound(scene);
    if !bound.refined {
        return bound;
    }
    let (lattice, cap) = (lattice_size(scene), bound.vertices);
    let limit = cap.min(most);
    if lattice.vertices > limit {
        // Refining it would hold at least its lattice with the refinement's state: what the
        // budget then refuses, sized closer to the truth than the cap.
        return MeshSize {
            vertices: lattice.vertices,
            triangles: lattice.triangles.max(lattice.vertices.saturating_mul(2)),
            refined: true,
        };
    }
    if frames.is_empty() {
        return bound;
    }
    let Ok(coarse) = tessellate(scene) else {
        return bound;
    };
    let mut largest = (0u64, 0u64);
    for &frame in frames {
        let mut mesh = coarse.clone();
        let stats = refine_for_view_within(scene, &mut mesh, (frame, Solver::Fast), limit);
        if stats.capped && limit < cap {
            return bound;
        }
        largest.0 = largest.0.max(mesh.vertex_count() as u64);
        largest.1 = largest.1.max(mesh.triangles.len() as u64);
    }
    // The margin is on what the refinement added to the lattice.
    let margin = |n: u64, of: u64| match frames.len() {
        1 => n,
        _ => of + (n.saturating_sub(of) as f64 * PATH_MARGIN).ceil() as u64,
    };
    MeshSize {
        vertices: margin(largest.0, lattice.vertices).min(cap),
        triangles: margin(largest.1, lattice.triangles).min(bound.triangles),
        refined: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_sampled_frames_are_the_first_middle_and_last() {
        assert_eq!(sampled_frames(0..1), vec![0]);
        assert_eq!(sampled_frames(0..2), vec![0, 1]);
        assert_eq!(sampled_frames(0..24), vec![0, 11, 23]);
        assert_eq!(sampled_frames(5..5), vec![5]);
    }
}
