//! Virtual objects (paper \[MNG13\] §3.1, §4.2): every object split into simple pieces (a box into
//! six faces, a sphere into six cube-map patches, a cylinder into four side quarters and two caps;
//! a mesh stays one piece, its triangles sharing their vertices, [`weld`]), each tessellated into
//! a grid that is finer the closer the piece is to the mirror; per-vertex neighbour counts; and
//! the CPVV labels and schedule.
//!
//! **Distance rule.** A piece at distance `d` from the mirror's bounding sphere gets
//! `n = clamp(⌈base · max(1, falloff/d)⌉, base, max)` cells per side (rectangular pieces split `n`
//! by their aspect ratio so that cells stay near square; a mesh's triangles get `n` segments per
//! edge, `d` its nearest triangle's distance). A
//! far square quad at the default `base = 4` is the paper's 4 × 4 grid: 25 vertices, 32 triangles.
//!
//! **Neighbours and CPVV.** A vertex's neighbours are the grid vertices next to it in the piece's
//! parameter lattice (±1 in either index): 4 inside a piece, fewer on its border. Vertices with
//! fewer than four neighbours (borders) and the vertices of animated objects are the Constantly
//! Projected Virtual Vertices; the others are re-projected on the [`CpvvParams`] policy.
//!
//! Positions, normals and uvs are in the object's frame; `world_from_object(frame)` places them.

pub mod follow;
mod mesh;
mod patch;
pub mod refine;
mod schedule;
mod size;
mod summary;
mod triangles;
pub mod weld;

pub use mesh::*;
pub use patch::*;
pub use schedule::*;
pub use size::*;
pub use summary::*;
pub use triangles::*;
use weld::append_mesh;
pub use weld::Welded;

use crate::scene::{Object, Scene, Shape, TriangleMesh};
use glam::{DAffine3, DVec3};
use serde::Serialize;
use std::f64::consts::FRAC_PI_2;
use std::sync::Arc;

pub use crate::scene::params::{CpvvParams, Rule, TessellationParams, MAX_LEVEL, MAX_VERTEX_CAP};

/// Errors of the tessellation stage.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum TessellateError {
    #[error("the virtual objects would have {estimate} vertices, above tessellation.vertex_cap = {cap}: lower tessellation.base_level, max_level or falloff_distance (or an object's own `tessellation`), or raise tessellation.vertex_cap (at most 16000000)")]
    VertexCap { estimate: u64, cap: u64 },
}
