//! Virtual objects (distance rule, exact planar pieces) and the CPVV labels and schedule.

use catoptric::scene::Scene;
use catoptric::tessellate::{level_for_distance, tessellate, CpvvSchedule, TessellationParams};
use glam::DVec3;
use std::path::Path;

/// A unit sphere mirror at the origin, a camera at x = 6 and the given objects.
fn scene(objects: &str, extra: &str) -> Scene {
    let text = format!(
        "[camera]\neye = [6.0, 0.0, 0.5]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nresolution = [64, 48]\n\n[mirror]\nshape = \"sphere\"\nradius = 1.0\n\n{objects}\n{extra}"
    );
    Scene::from_str(&text, Path::new("test.toml")).unwrap_or_else(|e| panic!("{e}"))
}

fn quad_at(x: f64) -> String {
    format!("[[objects]]\nkind = \"quad\"\nsize = [2.0, 2.0]\nposition = [{x}, 0.0, 0.0]\nrotation_deg = [0.0, 90.0, 0.0]\n")
}

#[test]
fn the_papers_far_plane_is_a_4x4_grid_with_25_vertices_and_32_triangles() {
    // Nearest point of the plane 10 units from the mirror's bounding sphere: beyond the falloff.
    let far = tessellate(&scene(&quad_at(-11.0), "")).unwrap();
    assert_eq!((far.vertex_count(), far.triangles.len()), (25, 32));
    assert_eq!(far.pieces[0].cells, (4, 4));
    let near = tessellate(&scene(&quad_at(-1.5), "")).unwrap();
    assert!(near.vertex_count() > 25 && near.triangles.len() > 32);
}

#[test]
fn vertex_count_grows_with_the_level_and_toward_the_mirror() {
    let mut last = 0;
    for base in [1, 2, 4, 8, 16] {
        let n = tessellate(&scene(
            &quad_at(-3.0),
            &format!("[tessellation]\nbase_level = {base}\n"),
        ))
        .unwrap()
        .vertex_count();
        assert!(n > last, "base {base}: {n} ≤ {last}");
        last = n;
    }
    let mut last = 0;
    for x in [-12.0, -4.0, -2.5, -1.6, -1.2, -1.05] {
        let n = tessellate(&scene(&quad_at(x), "")).unwrap().vertex_count();
        assert!(n >= last, "x = {x}: {n} < {last}");
        last = n;
    }
    assert!(last > 25 * 16);
}

#[test]
fn the_distance_rule_sets_each_pieces_level() {
    let p = TessellationParams {
        base_level: 4,
        falloff_distance: 2.0,
        max_level: 64,
        vertex_cap: u64::MAX,
        ..TessellationParams::default()
    };
    // n = clamp(⌈base · max(1, falloff/d)⌉, base, max)
    assert_eq!(level_for_distance(&p, 5.0), 4);
    assert_eq!(level_for_distance(&p, 2.0), 4);
    assert_eq!(level_for_distance(&p, 1.0), 8);
    assert_eq!(level_for_distance(&p, 0.3), 27);
    assert_eq!(level_for_distance(&p, 0.0), 64);
    // In a scene: every piece got the level of its distance (a box: six faces at different
    // distances).
    let s = scene(
        "[[objects]]\nkind = \"box\"\nsize = [1.0, 1.0, 1.0]\nposition = [-2.0, 0.5, 0.0]\n",
        "",
    );
    let m = tessellate(&s).unwrap();
    assert_eq!(m.pieces.len(), 6);
    let levels: Vec<u32> = m.pieces.iter().map(|pc| pc.level).collect();
    for pc in &m.pieces {
        assert_eq!(pc.level, level_for_distance(&s.tessellation, pc.distance));
    }
    assert!(levels.iter().max() > levels.iter().min(), "{levels:?}");
}

#[test]
fn planar_pieces_reproduce_the_surface_exactly_and_curved_ones_lie_on_it() {
    let s = scene(
        "[[objects]]\nkind = \"box\"\nsize = [1.0, 2.0, 0.5]\nposition = [-3.0, 0.0, 0.0]\n\n[[objects]]\nkind = \"sphere\"\nradius = 0.7\nposition = [0.0, -3.0, 0.0]\n\n[[objects]]\nkind = \"cylinder\"\nradius = 0.3\nheight = 0.8\nposition = [0.0, 3.0, 0.0]\n",
        "",
    );
    let m = tessellate(&s).unwrap();
    let mut box_area = 0.0;
    for t in &m.triangles {
        let o = m.object[t[0] as usize];
        let p = t.map(|k| m.positions[k as usize]);
        let area = 0.5 * (p[1] - p[0]).cross(p[2] - p[0]).length();
        // Geometric normal agrees with the surface normal (outward winding).
        let n = (p[1] - p[0]).cross(p[2] - p[0]);
        let vn = m.normals[t[0] as usize] + m.normals[t[1] as usize] + m.normals[t[2] as usize];
        assert!(n.dot(vn) > 0.0, "object {o}: inward triangle");
        if o == 0 {
            box_area += area;
        }
    }
    let box_exact = 2.0 * (1.0 * 2.0 + 1.0 * 0.5 + 2.0 * 0.5);
    assert!(
        (box_area - box_exact).abs() < 1e-12,
        "{box_area} vs {box_exact}"
    );
    for (k, p) in m.positions.iter().enumerate() {
        match m.object[k] {
            0 => {
                let h = DVec3::new(0.5, 1.0, 0.25);
                let on_face = (0..3).any(|i| (p[i].abs() - h[i]).abs() < 1e-15);
                let inside = (0..3).all(|i| p[i].abs() <= h[i] + 1e-15);
                assert!(on_face && inside, "{p}");
            }
            1 => assert!((p.length() - 0.7).abs() < 1e-15),
            _ => {
                let rho = p.truncate().length();
                let on_side = (rho - 0.3).abs() < 1e-15 && (-1e-15..=0.8 + 1e-15).contains(&p.z);
                let on_cap = rho <= 0.3 + 1e-15 && (p.z.abs() < 1e-15 || (p.z - 0.8).abs() < 1e-15);
                assert!(on_side || on_cap, "{p}");
            }
        }
    }
}

#[test]
fn cpvv_labels_the_borders_of_every_grid() {
    for n in [1u32, 2, 4, 7, 16] {
        let s = scene(
            "[[objects]]\nkind = \"quad\"\nsize = [2.0, 2.0]\nposition = [-4.0, 0.0, 0.0]\n",
            &format!("[tessellation]\nbase_level = {n}\nmax_level = {n}\n"),
        );
        let m = tessellate(&s).unwrap();
        // (n + 1)² vertices, of which (n − 1)² are interior: 4n on the border.
        assert_eq!(m.vertex_count() as u32, (n + 1) * (n + 1));
        assert_eq!(m.cpvv_count() as u32, 4 * n, "n = {n}");
        let four = m.neighbours.iter().filter(|&&k| k == 4).count() as u32;
        assert_eq!(four, (n - 1) * (n - 1));
    }
    // A rectangle 4 × 1 at level 4: cells 8 × 2, border 2 (8 + 2).
    let s = scene(
        "[[objects]]\nkind = \"quad\"\nsize = [4.0, 1.0]\nposition = [-6.0, 0.0, 0.0]\n",
        "",
    );
    let m = tessellate(&s).unwrap();
    assert_eq!(m.pieces[0].cells, (8, 2));
    assert_eq!(m.cpvv_count(), 20);
    // A mesh triangle at level n: the 3n lattice points on its edges.
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("t.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    let text = "[camera]\neye = [6.0, 0.0, 0.5]\ntarget = [0.0, 0.0, 0.0]\nfov_y_deg = 40.0\nresolution = [64, 48]\n[mirror]\nshape = \"sphere\"\nradius = 1.0\n[[objects]]\nkind = \"mesh\"\npath = \"t.obj\"\nposition = [-5.0, 0.0, 0.0]\ntessellation = 6\n";
    let s = Scene::from_str(text, &dir.path().join("s.toml")).unwrap();
    let m = tessellate(&s).unwrap();
    assert_eq!(m.vertex_count(), 7 * 8 / 2);
    assert_eq!(m.triangles.len(), 36);
    assert_eq!(m.cpvv_count(), 18);
}

#[test]
fn animated_objects_are_constantly_projected() {
    let s = scene(
        "[[objects]]\nkind = \"quad\"\nsize = [2.0, 2.0]\nposition = [-4.0, 0.0, 0.0]\nanimation = { spin_deg_per_frame = 3.0 }\n",
        "",
    );
    let m = tessellate(&s).unwrap();
    assert_eq!(m.cpvv_count(), m.vertex_count());
}

#[test]
fn the_schedule_honours_the_refresh_policy() {
    let s = scene(&quad_at(-4.0), "[cpvv]\nrefresh_every = 3\n");
    let m = tessellate(&s).unwrap();
    let (total, constant) = (m.vertex_count(), m.cpvv_count());
    let mut sched = CpvvSchedule::new(&m, s.cpvv);
    let counts: Vec<usize> = (0..7)
        .map(|f| sched.vertices_for_frame(f, DVec3::new(6.0, 0.0, 0.5)).len())
        .collect();
    // Everything at frame 0, then the constant vertices, everything again every 3 frames.
    let (a, c) = (total, constant);
    assert_eq!(counts, vec![a, c, c, a, c, c, a]);
    assert_eq!(sched.counts(6, a).constant, c);

    // A camera move beyond the threshold re-projects everything at once.
    let s = scene(
        &quad_at(-4.0),
        "[cpvv]\nrefresh_every = 100\nmove_threshold = 0.5\n",
    );
    let mut sched = CpvvSchedule::new(&m, s.cpvv);
    let eye = |x: f64| DVec3::new(x, 0.0, 0.5);
    assert_eq!(sched.vertices_for_frame(0, eye(6.0)).len(), a);
    assert_eq!(sched.vertices_for_frame(1, eye(6.3)).len(), c);
    assert_eq!(sched.vertices_for_frame(2, eye(6.6)).len(), a);
    assert_eq!(sched.vertices_for_frame(3, eye(6.6)).len(), c);

    // Disabled: every vertex every frame.
    let s = scene(&quad_at(-4.0), "[cpvv]\nenabled = false\n");
    let mut sched = CpvvSchedule::new(&m, s.cpvv);
    for f in 0..4 {
        assert_eq!(sched.vertices_for_frame(f, eye(6.0)).len(), a);
    }
}

#[test]
fn the_vertex_cap_is_refused_before_allocating() {
    let s = scene(
        &quad_at(-1.1),
        "[tessellation]\nbase_level = 64\nmax_level = 2048\nvertex_cap = 100000\n",
    );
    let e = tessellate(&s).unwrap_err().to_string();
    assert!(e.starts_with("the virtual objects would have "), "{e}");
    assert!(e.contains("above tessellation.vertex_cap = 100000"), "{e}");
}

#[test]
fn particles_are_deterministic_and_live_their_lifetime() {
    let s = scene(
        "",
        "[particles]\nposition = [0.0, 0.0, 2.0]\ndirection = [0.0, 0.0, 1.0]\nspread_deg = 20.0\nspeed = 0.1\nrate_per_frame = 2.0\nlifetime_frames = 5.0\nsize = 0.05\ncolor = [1.0, 1.0, 1.0]\nseed = 9\n",
    );
    let e = s.emitter.as_ref().unwrap();
    // Born at frames i/2; alive while age < 5: at frame 10, particles 11..=20.
    let at10 = e.particles_at(10);
    assert_eq!(
        at10.iter().map(|p| p.index).collect::<Vec<_>>(),
        (11..=20).collect::<Vec<_>>()
    );
    assert_eq!(at10, e.particles_at(10));
    let same: Vec<_> = e
        .particles_at(11)
        .into_iter()
        .filter(|p| p.index == 20)
        .collect();
    assert!(same[0].center.z > at10.last().unwrap().center.z);
}

/// Twice the vector area of the triangles `tris` of `mesh` (the sum of their cross products: for
/// a flat piece, twice its area along its normal).
fn vector_area(mesh: &catoptric::tessellate::VirtualMesh, tris: &[[u32; 3]]) -> DVec3 {
    tris.iter()
        .map(|t| {
            let p = t.map(|k| mesh.positions[k as usize]);
            (p[1] - p[0]).cross(p[2] - p[0])
        })
        .sum()
}

#[test]
fn the_direct_triangles_tile_each_piece_as_its_lattice_does() {
    use catoptric::tessellate::PieceShape;
    let objects = format!(
        "{}[[objects]]\nkind = \"box\"\nsize = [0.5, 0.7, 0.3]\nposition = [0.0, -2.0, 0.0]\n\
         [[objects]]\nkind = \"cylinder\"\nradius = 0.3\nheight = 0.5\nposition = [0.0, 2.0, 0.0]\n\
         [[objects]]\nkind = \"mesh\"\npath = \"{}\"\ntessellation = 3\n",
        quad_at(-1.5),
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes/assets/top.obj")
            .display()
    );
    let mesh = tessellate(&scene(&objects, "")).unwrap();
    let lattice: std::collections::HashSet<[u32; 3]> = mesh.triangles.iter().copied().collect();
    let mut totals = Vec::new();
    // Corners refused on one side of a plane through the scene (as the camera plane refuses the
    // vertices behind it), and everywhere.
    for (name, refuse) in [
        (
            "none refused",
            Box::new(|_: DVec3| false) as Box<dyn Fn(DVec3) -> bool>,
        ),
        ("y > 0.1 refused", Box::new(|p: DVec3| p.y > 0.1)),
        ("z < 0.05 refused", Box::new(|p: DVec3| p.z < 0.05)),
        ("all refused", Box::new(|_: DVec3| true)),
    ] {
        let ok = |k: u32| !refuse(mesh.positions[k as usize]);
        let mut by_piece = vec![Vec::new(); mesh.pieces.len()];
        let mut piece = 0;
        mesh.direct_triangles(ok, |t| {
            // Pieces are emitted in order and own consecutive vertex ranges.
            while t[0] >= mesh.pieces[piece].first_vertex + mesh.pieces[piece].vertex_count {
                piece += 1;
            }
            by_piece[piece].push(t);
        });
        for (pc, tris) in mesh.pieces.iter().zip(&by_piece) {
            let own = &mesh.triangles[pc.first_triangle as usize..][..pc.triangle_count as usize];
            let in_piece =
                |k: u32| (pc.first_vertex..pc.first_vertex + pc.vertex_count).contains(&k);
            assert!(
                tris.iter().flatten().all(|&k| in_piece(k)),
                "{name}: {pc:?}"
            );
            // The same surface: equal vector areas (flat pieces), the same triangles (curved).
            let (a, b) = (vector_area(&mesh, tris), vector_area(&mesh, own));
            assert!(
                (a - b).length() <= 1e-12 * b.length(),
                "{name}: {a} vs {b}, {pc:?}"
            );
            match pc.shape {
                // A curved piece, or a mesh (its faces in many planes): its own lattice.
                PieceShape::Curved | PieceShape::AffineMesh => {
                    assert!(tris.as_slice() == own, "{name}: {pc:?}")
                }
                _ => {
                    // Every triangle is the lattice's own or has only accepted corners, wound as
                    // the lattice (the same normal direction).
                    for t in tris {
                        assert!(
                            lattice.contains(t) || t.iter().all(|&k| ok(k)),
                            "{name}: {t:?}"
                        );
                        let p = t.map(|k| mesh.positions[k as usize]);
                        assert!(
                            (p[1] - p[0]).cross(p[2] - p[0]).dot(b) > 0.0,
                            "{name}: {t:?}"
                        );
                    }
                    if name == "none refused" {
                        let corners = if pc.shape == PieceShape::AffineQuad {
                            2
                        } else {
                            1
                        };
                        assert_eq!(tris.len(), corners, "{pc:?}");
                    }
                    if name == "all refused" {
                        // Split down to the lattice's cells: its own triangles, each once.
                        let (mut a, mut b) = (tris.clone(), own.to_vec());
                        a.sort_unstable();
                        b.sort_unstable();
                        assert!(a == b, "{pc:?}: {} vs {} triangles", a.len(), b.len());
                    }
                }
            }
        }
        totals.push(by_piece.iter().map(Vec::len).sum::<usize>());
    }
    // Refusing more corners splits more: 6 700, 16 340, 22 100, 26 970 triangles here.
    assert!(totals.windows(2).all(|w| w[0] < w[1]), "{totals:?}");
    assert_eq!(totals[3], mesh.triangles.len());
}

fn torus_scene(level: u32) -> Scene {
    let objects = format!(
        "[[objects]]\nkind = \"mesh\"\npath = \"{}\"\nposition = [0.0, 2.5, 0.0]\ntessellation = {level}\n",
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("scenes/assets/torus.obj")
            .display()
    );
    scene(&objects, "")
}

/// Each edge of `tris` (by its ends) and the number of triangles on it.
fn edge_uses(tris: &[[u32; 3]]) -> std::collections::HashMap<(u32, u32), u32> {
    let mut uses = std::collections::HashMap::new();
    for t in tris {
        for (i, j) in [(0, 1), (1, 2), (2, 0)] {
            *uses.entry((t[i].min(t[j]), t[i].max(t[j]))).or_insert(0) += 1;
        }
    }
    uses
}

/// An OBJ mesh is one piece whose triangles share their vertices: the 64 × 32 torus at level 1
/// is its 2 048 vertices and 4 096 triangles, closed (every edge on two triangles, so no border
/// vertex is constantly projected); at level 3 each of its 6 144 edges gets 2 points and each
/// face 1, shared by the faces on both sides (still closed), every point on its face's plane.
#[test]
fn an_obj_mesh_is_one_piece_whose_triangles_share_their_vertices() {
    for (level, vertices) in [(1u32, 2048usize), (3, 2048 + 2 * 6144 + 4096)] {
        let mesh = tessellate(&torus_scene(level)).unwrap();
        assert_eq!(mesh.pieces.len(), 1, "level {level}");
        assert_eq!(mesh.vertex_count(), vertices, "level {level}");
        assert_eq!(mesh.triangles.len(), 4096 * (level * level) as usize);
        assert!(edge_uses(&mesh.triangles).values().all(|&n| n == 2));
        assert_eq!(mesh.cpvv_count(), 0, "level {level}");
        // Each triangle of the lattice lies in the plane of the face it came from: its
        // normal is along the face's (the faces' lattices follow one another, n² each).
        let obj = match &torus_scene(level).objects[0].shape {
            catoptric::scene::Shape::Mesh(m) => m.clone(),
            _ => unreachable!(),
        };
        for (k, t) in mesh.triangles.iter().enumerate() {
            let face = obj.positions[k / (level * level) as usize];
            let n = (face[1] - face[0]).cross(face[2] - face[0]).normalize();
            for &v in t {
                let off = (mesh.positions[v as usize] - face[0]).dot(n);
                assert!(off.abs() < 1e-12, "triangle {k}: {off}");
            }
        }
    }
}

/// Welding keeps apart what the OBJ keeps apart: corners at one place with different uvs (the
/// spinning top's seam) stay two vertices, and a third triangle on an edge (a non-manifold fan)
/// gets corners of its own, so that no edge has more than two triangles.
#[test]
fn welding_keeps_uv_seams_and_leaves_no_edge_with_three_triangles() {
    use catoptric::scene::TriangleMesh;
    use catoptric::tessellate::Welded;
    let (o, x, y, z) = (DVec3::ZERO, DVec3::X, DVec3::Y, DVec3::Z);
    let fan = TriangleMesh {
        positions: vec![[o, x, y], [x, o, z], [o, x, -y], [o, x, -z]],
        uvs: vec![[[0.0; 2]; 3]; 4],
        material: vec![0; 4],
        materials: Vec::new(),
    };
    let w = Welded::of(&fan);
    // Faces 0 and 1 share o and x; face 2 shares them too (the edge's second side is face
    // 1, so face 2 is the third: its own corners), as is face 3.
    assert_eq!(w.corners[0][0], w.corners[1][1]);
    assert_eq!(w.corners[0][1], w.corners[1][0]);
    assert_eq!(w.vertex_count(), 4 + 3 + 3);
    assert!(w.edges.iter().all(|&(_, n)| n <= 2));
    assert_eq!(w.edges.iter().filter(|&&(_, n)| n == 2).count(), 1);
    let mut seam = fan.clone();
    seam.uvs[1] = [[1.0, 0.0], [0.0; 2], [0.0; 2]]; // x seen by face 1 at another uv
    let w = Welded::of(&seam);
    assert_ne!(w.corners[0][1], w.corners[1][0]);
    assert_eq!(w.corners[0][0], w.corners[1][1]);
}
