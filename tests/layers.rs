//! The layer order of `docs/architecture.md`, over the workspace: every `crate::` or `super::`
//! path in a library file names a module of a lower layer than the file's own module (comments
//! and unit tests aside); the core crate (`crates/catoptric-core`) names nothing of the harness
//! and depends on no crate outside its list; the harness reaches the core's modules (its
//! re-exports `crate::reflect`, …, or `catoptric_core::`) from any layer.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// The core crate's layers, lowest first.
const CORE_LAYERS: &[&[&str]] = &[
    &["double_double", "error"],
    &["real"],
    &["roots"],
    &["quadric"],
    &["reflect"],
];

/// The core's modules as the harness re-exports them (`pub use catoptric_core::…` in lib.rs):
/// below every harness layer.
const CORE_REEXPORTS: &[&str] = &["double_double", "quadric", "real", "reflect", "roots"];

/// The crates the core may depend on: glam, the numeric crates, serde, thiserror, rayon.
const CORE_DEPENDENCIES: &[&str] = &[
    "arrayvec",
    "glam",
    "num-traits",
    "rayon",
    "serde",
    "thiserror",
    "twofloat",
    "wide",
];

/// The harness's layers, lowest first (as in docs/architecture.md).
const LAYERS: &[&[&str]] = &[
    &["budget", "error", "files", "parallel", "stats"],
    &["project", "stability", "gpu"],
    &["scene"],
    &["tessellate", "shade"],
    &["limits", "frame"],
    &["reference", "compare"],
    &["forward"],
    &["export", "bench"],
    &["report"],
    &["viewer"],
];

fn layer_in(layers: &[&[&str]], module: &str) -> Option<usize> {
    layers.iter().position(|l| l.contains(&module))
}

/// The code of a source file: `//` comments removed, and everything from `#[cfg(test)]` on.
fn code(text: &str) -> String {
    let text = text.split("#[cfg(test)]").next().unwrap_or("");
    text.lines()
        .map(|l| match l.find("//") {
            Some(k) => &l[..k],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The top-level modules a file's code names: `crate::<module>`, and `super::` paths resolved
/// from the file's module path `own` (`["forward", "render"]` for `src/forward/render.rs`; a
/// `super::` that leaves the top module names the next segment). Paths inside the file's own
/// top module are left out.
fn used_modules(code: &str, own: &[String]) -> Vec<String> {
    let ident = |s: &str| -> String {
        s.chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect()
    };
    let mut out = Vec::new();
    for (k, _) in code.match_indices("crate::") {
        // `catoptric_core::` and `$crate::` are not this crate's paths.
        if code[..k].ends_with(|c: char| c.is_ascii_alphanumeric() || c == '_' || c == '$') {
            continue;
        }
        let name = ident(&code[k + "crate::".len()..]);
        if !name.is_empty() && own.first() != Some(&name) {
            out.push(name);
        }
    }
    for (k, _) in code.match_indices("super::") {
        let before = &code[..k];
        if before.ends_with("super::")
            || before.ends_with(|c: char| c.is_ascii_alphanumeric() || c == '_')
        {
            continue; // the rest of a chain, counted from its first `super::`
        }
        let mut rest = &code[k..];
        let mut up = 0;
        while let Some(r) = rest.strip_prefix("super::") {
            up += 1;
            rest = r;
        }
        // `super` from module path `own` (length n) is `own[..n-1]`; `up` of them `own[..n-up]`.
        if up >= own.len() {
            let name = ident(rest);
            if !name.is_empty() && name != "*" {
                out.push(name);
            }
        }
    }
    out
}

fn walk(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            walk(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a file under a crate's `src/` (`forward/render.rs` → `[forward, render]`,
/// `forward/mod.rs` → `[forward]`).
fn module_path(rel: &str) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .trim_end_matches(".rs")
        .split('/')
        .map(str::to_string)
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// Every wrong path of the crate rooted at `src`: `(file, module it names)`, and how many
/// paths were checked. `below` names the modules allowed from every layer.
fn wrong_paths(
    src: &Path,
    layers: &[&[&str]],
    below: &[&str],
) -> (BTreeMap<String, Vec<String>>, usize) {
    let mut files = Vec::new();
    walk(src, &mut files);
    let mut wrong: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut checked = 0;
    for f in &files {
        let rel = f.strip_prefix(src).unwrap().to_string_lossy().into_owned();
        let own = module_path(&rel);
        let top = own[0].clone();
        if top == "main" || top == "cli" || top == "lib" {
            continue; // the binary sits above every layer; lib.rs only declares
        }
        let layer =
            layer_in(layers, &top).unwrap_or_else(|| panic!("{rel}: module `{top}` has no layer"));
        for m in used_modules(&code(&std::fs::read_to_string(f).unwrap()), &own) {
            checked += 1;
            match layer_in(layers, &m) {
                Some(l) if l < layer => {}
                None if below.contains(&m.as_str()) => {}
                _ => wrong.entry(rel.clone()).or_default().push(m),
            }
        }
    }
    (wrong, checked)
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn no_module_uses_one_of_its_own_or_a_higher_layer() {
    let (wrong, checked) = wrong_paths(&root().join("src"), LAYERS, CORE_REEXPORTS);
    assert!(checked > 100, "only {checked} harness paths checked");
    assert!(
        wrong.is_empty(),
        "harness paths to the same or a higher layer: {wrong:#?}"
    );
    let core = root().join("crates/catoptric-core/src");
    let (wrong, checked) = wrong_paths(&core, CORE_LAYERS, &[]);
    assert!(checked >= 20, "only {checked} core paths checked");
    assert!(
        wrong.is_empty(),
        "core paths to the same or a higher layer: {wrong:#?}"
    );
}

#[test]
fn the_core_names_nothing_of_the_harness_and_depends_on_its_list_only() {
    let core = root().join("crates/catoptric-core");
    let mut files = Vec::new();
    walk(&core.join("src"), &mut files);
    for f in &files {
        let c = code(&std::fs::read_to_string(f).unwrap());
        assert!(
            !c.match_indices("catoptric::")
                .any(|(k, _)| !c[..k].ends_with('_')),
            "{}: names the harness (`catoptric::`)",
            f.display()
        );
    }
    let manifest: toml::Table =
        toml::from_str(&std::fs::read_to_string(core.join("Cargo.toml")).unwrap()).unwrap();
    let deps = manifest["dependencies"].as_table().unwrap();
    let outside: Vec<&String> = deps
        .keys()
        .filter(|d| !CORE_DEPENDENCIES.contains(&d.as_str()))
        .collect();
    assert!(outside.is_empty(), "the core depends on {outside:?}");
}

#[test]
fn the_checker_sees_a_path_upward() {
    let own = module_path("forward/render.rs");
    let c = code("use crate::report::run; // crate::bench\n#[cfg(test)]\nuse crate::forward;");
    assert_eq!(used_modules(&c, &own), vec!["report".to_string()]);
    // `super::` inside the top module is its own; one more level up names a top module.
    let c = code("use super::raster; use super::super::viewer::Key; use catoptric_core::reflect;");
    assert_eq!(used_modules(&c, &own), vec!["viewer".to_string()]);
    let top = module_path("project.rs");
    assert_eq!(
        used_modules("use super::report;", &top),
        vec!["report".to_string()]
    );
}

/// The reflection solvers' shared problem (`reflect/problem.rs` and its files) is a leaf of
/// `reflect`: the solvers and the batched kernels import it, it imports none of them, and no
/// code in the core reaches a type by a run-time downcast.
#[test]
fn the_solvers_problem_names_no_solver_and_the_core_downcasts_nothing() {
    const SOLVERS: &[&str] = &[
        "batch",
        "degenerate",
        "driver",
        "fast",
        "polynomial",
        "quadric_intersection",
        "reference",
    ];
    let core = root().join("crates/catoptric-core/src");
    let mut files = Vec::new();
    walk(&core, &mut files);
    let mut problem_files = 0;
    for f in &files {
        let rel = f
            .strip_prefix(&core)
            .unwrap()
            .to_string_lossy()
            .into_owned();
        let c = code(&std::fs::read_to_string(f).unwrap());
        assert!(
            !c.contains("dyn Any") && !c.contains("downcast"),
            "{rel}: a run-time downcast"
        );
        if rel == "reflect/problem.rs" || rel.starts_with("reflect/problem/") {
            problem_files += 1;
            for s in SOLVERS {
                for prefix in ["super::", "reflect::", "crate::"] {
                    assert!(
                        !c.contains(&format!("{prefix}{s}")),
                        "{rel} names the solver module `{s}`"
                    );
                }
            }
        }
    }
    assert!(
        problem_files >= 2,
        "only {problem_files} problem files seen"
    );
}
