//! The layer order of `docs/architecture.md`: every `crate::` path in a library file names a
//! module of a lower layer than the file's own module (comments and unit tests aside).

use std::collections::BTreeMap;
use std::path::Path;

/// The layers, lowest first (as in docs/architecture.md).
const LAYERS: &[&[&str]] = &[
    &[
        "budget",
        "double_double",
        "error",
        "files",
        "parallel",
        "stats",
    ],
    &["real"],
    &["roots"],
    &["quadric"],
    &["reflect"],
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

fn layer_of(module: &str) -> Option<usize> {
    LAYERS.iter().position(|l| l.contains(&module))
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

/// The modules a file's code names as `crate::<module>`.
fn used_modules(code: &str) -> Vec<String> {
    let mut out = Vec::new();
    for (k, _) in code.match_indices("crate::") {
        let rest = &code[k + "crate::".len()..];
        let name: String = rest
            .chars()
            .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
            .collect();
        if !name.is_empty() {
            out.push(name);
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

#[test]
fn no_module_uses_one_of_its_own_or_a_higher_layer() {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let mut files = Vec::new();
    walk(&src, &mut files);
    let mut wrong: BTreeMap<String, Vec<String>> = BTreeMap::new();
    let mut checked = 0;
    for f in &files {
        let rel = f.strip_prefix(&src).unwrap().to_string_lossy().into_owned();
        let top = rel
            .split('/')
            .next()
            .unwrap()
            .trim_end_matches(".rs")
            .to_string();
        if top == "main" || top == "cli" || top == "lib" {
            continue; // the binary sits above every layer; lib.rs only declares
        }
        let own = layer_of(&top).unwrap_or_else(|| panic!("{rel}: module `{top}` has no layer"));
        for m in used_modules(&code(&std::fs::read_to_string(f).unwrap())) {
            if m == top {
                continue;
            }
            checked += 1;
            match layer_of(&m) {
                Some(l) if l < own => {}
                _ => wrong.entry(rel.clone()).or_default().push(m),
            }
        }
    }
    assert!(checked > 100, "only {checked} paths checked");
    assert!(
        wrong.is_empty(),
        "paths to the same or a higher layer: {wrong:#?}"
    );
}

#[test]
fn the_checker_sees_a_path_upward() {
    let c = code("use crate::report::run; // crate::bench\n#[cfg(test)]\nuse crate::forward;");
    assert_eq!(used_modules(&c), vec!["report".to_string()]);
}
