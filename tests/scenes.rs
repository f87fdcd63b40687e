//! Shipped scenes, scene validation errors, tessellation and CPVV.

use catoptric::scene::Scene;
use std::path::{Path, PathBuf};

fn shipped() -> Vec<PathBuf> {
    let mut v = Vec::new();
    for dir in ["scenes", "scenes/hard"] {
        for e in std::fs::read_dir(Path::new(env!("CARGO_MANIFEST_DIR")).join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                v.push(p);
            }
        }
    }
    v.sort();
    v
}

#[test]
fn shipped_assets_are_what_the_generator_writes() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/assets");
    if std::env::var_os("CATOPTRIC_REGENERATE").is_some() {
        catoptric::scene::assets::generate(&dir).unwrap();
    }
    let tmp = tempfile::tempdir().unwrap();
    catoptric::scene::assets::generate(tmp.path()).unwrap();
    for e in std::fs::read_dir(tmp.path()).unwrap() {
        let e = e.unwrap();
        let shipped = std::fs::read(dir.join(e.file_name())).unwrap_or_default();
        assert!(
            shipped == std::fs::read(e.path()).unwrap(),
            "scenes/assets/{} differs from the generator (CATOPTRIC_REGENERATE=1 rewrites it)",
            e.file_name().to_string_lossy()
        );
    }
}

#[test]
fn every_shipped_scene_loads_and_tessellates() {
    let all = shipped();
    assert!(all.len() >= 7, "{all:?}");
    for p in all {
        let s = Scene::load(&p).unwrap_or_else(|e| panic!("{e}"));
        let m = catoptric::tessellate::tessellate(&s).unwrap();
        assert!(
            m.vertex_count() > 0 && m.cpvv_count() > 0,
            "{}",
            p.display()
        );
    }
}
