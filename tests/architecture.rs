//! `docs/architecture.md` stays true: its crate graph lists exactly the workspace's members,
//! each with exactly the monocle crates its `Cargo.toml` depends on.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

fn repo() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// The workspace's member folders, from the root manifest.
fn members() -> Vec<std::path::PathBuf> {
    let root: toml::Table = std::fs::read_to_string(repo().join("Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap();
    // The excluded crates (built only through a feature) are crates of the project too.
    let listed = |key: &str| {
        root["workspace"]
            .get(key)
            .and_then(|v| v.as_array())
            .cloned()
            .unwrap_or_default()
    };
    listed("members")
        .iter()
        .chain(listed("exclude").iter())
        .map(|m| repo().join(m.as_str().unwrap()))
        .collect()
}

/// Package name → the monocle crates it depends on (short names), from the manifests.
fn from_manifests() -> BTreeMap<String, BTreeSet<String>> {
    members()
        .iter()
        .map(|m| {
            let manifest: toml::Table = std::fs::read_to_string(m.join("Cargo.toml"))
                .unwrap()
                .parse()
                .unwrap();
            let name = manifest["package"]["name"].as_str().unwrap().to_string();
            let deps = manifest
                .get("dependencies")
                .and_then(|d| d.as_table())
                .map(|d| {
                    d.keys()
                        .filter_map(|k| k.strip_prefix("monocle-"))
                        .map(str::to_string)
                        .collect()
                })
                .unwrap_or_default();
            (name, deps)
        })
        .collect()
}

/// The same, from the graph in `docs/architecture.md` (`monocle-NAME ──▶ a, b` lines).
fn from_docs() -> BTreeMap<String, BTreeSet<String>> {
    let text = std::fs::read_to_string(repo().join("docs/architecture.md")).unwrap();
    text.lines()
        .filter(|l| l.starts_with("monocle"))
        .filter_map(|l| l.split_once("──▶"))
        .map(|(name, deps)| {
            let name = name.split_whitespace().next().unwrap().to_string();
            let deps = if deps.trim().starts_with('(') {
                BTreeSet::new()
            } else {
                deps.split(',').map(|d| d.trim().to_string()).collect()
            };
            (name, deps)
        })
        .collect()
}

#[test]
fn the_documented_crate_graph_is_the_workspace() {
    assert_eq!(from_docs(), from_manifests());
}

/// The `src/` folder of every workspace member, and the Python binding's.
fn source_dirs() -> Vec<std::path::PathBuf> {
    let mut dirs: Vec<_> = members().iter().map(|m| m.join("src")).collect();
    dirs.push(repo().join("python/src"));
    dirs
}

fn rust_files(dir: &Path, out: &mut Vec<std::path::PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            rust_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "rs") {
            out.push(path);
        }
    }
}

/// A file's module path inside its crate (`calibration/kalibr.rs` → `calibration::kalibr`,
/// `lib.rs` → the root, `output/mod.rs` → `output`).
fn module_of(src: &Path, file: &Path) -> Vec<String> {
    let rel = file.strip_prefix(src).unwrap().with_extension("");
    let mut parts: Vec<String> = rel
        .components()
        .map(|c| c.as_os_str().to_string_lossy().into_owned())
        .collect();
    if matches!(
        parts.last().map(String::as_str),
        Some("mod" | "lib" | "main")
    ) {
        parts.pop();
    }
    parts
}

/// The `crate::…` and `super::…` paths a source names (before its tests), resolved from
/// `module`, as segment lists; grouped imports (`crate::{a::X, b}`) give one path each.
fn named_paths(text: &str, module: &[String]) -> Vec<Vec<String>> {
    let code = text.split("#[cfg(test)]").next().unwrap_or("");
    let ident = |s: &str| -> Vec<String> {
        s.split("::")
            .map(|seg| {
                seg.chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect::<String>()
            })
            .take_while(|seg| !seg.is_empty())
            .collect()
    };
    let mut out = Vec::new();
    // `super` is the parent of the module the file is, for `foo.rs` and `foo/mod.rs` alike.
    let parent = module[..module.len().saturating_sub(1)].to_vec();
    for (prefix, base) in [("crate::", Vec::new()), ("super::", parent)] {
        for (at, _) in code.match_indices(prefix) {
            let before = code[..at].chars().last();
            if before.is_some_and(|c| c.is_alphanumeric() || c == '_' || c == ':') {
                continue;
            }
            let rest = &code[at + prefix.len()..];
            let groups: Vec<String> = if let Some(inner) = rest.strip_prefix('{') {
                let end = inner.find('}').unwrap_or(inner.len());
                inner[..end]
                    .split(',')
                    .map(|s| s.trim().to_string())
                    .collect()
            } else {
                vec![rest.to_string()]
            };
            for g in groups {
                let mut path = base.clone();
                path.extend(ident(&g));
                out.push(path);
            }
        }
    }
    out
}

#[test]
fn no_module_imports_one_that_imports_it_back() {
    // A module's use of its ancestors' items is the module tree, not a cycle; a cycle is
    // between modules neither of which contains the other.
    let mut cycles = Vec::new();
    for src in source_dirs() {
        let mut files = Vec::new();
        rust_files(&src, &mut files);
        let modules: BTreeMap<Vec<String>, &std::path::PathBuf> =
            files.iter().map(|f| (module_of(&src, f), f)).collect();
        let mut edges: BTreeMap<Vec<String>, BTreeSet<Vec<String>>> = BTreeMap::new();
        for (module, file) in &modules {
            let text = std::fs::read_to_string(file).unwrap();
            for path in named_paths(&text, module) {
                // The longest prefix of the path that is a module.
                let target = (0..=path.len())
                    .rev()
                    .map(|n| path[..n].to_vec())
                    .find(|p| modules.contains_key(p))
                    .unwrap_or_default();
                let ancestor_or_self = module.starts_with(&target);
                let descendant = target.starts_with(module);
                if !ancestor_or_self && !descendant {
                    edges.entry(module.clone()).or_default().insert(target);
                }
            }
        }
        for (a, targets) in &edges {
            for b in targets {
                if edges.get(b).is_some_and(|t| reaches(&edges, b, a, t)) {
                    cycles.push(format!(
                        "{}: {} ↔ {}",
                        src.display(),
                        a.join("::"),
                        b.join("::")
                    ));
                }
            }
        }
    }
    assert!(cycles.is_empty(), "module cycles:\n{}", cycles.join("\n"));
}

/// Whether `from` (whose targets are `first`) reaches `to` along `edges`.
fn reaches(
    edges: &BTreeMap<Vec<String>, BTreeSet<Vec<String>>>,
    from: &[String],
    to: &[String],
    first: &BTreeSet<Vec<String>>,
) -> bool {
    let mut seen = BTreeSet::from([from.to_vec()]);
    let mut stack: Vec<Vec<String>> = first.iter().cloned().collect();
    while let Some(m) = stack.pop() {
        if m == to {
            return true;
        }
        if seen.insert(m.clone()) {
            stack.extend(edges.get(&m).into_iter().flatten().cloned());
        }
    }
    false
}

#[test]
fn no_source_file_is_over_600_lines_and_no_crate_over_5000() {
    let mut too_big = Vec::new();
    for src in source_dirs() {
        let mut files = Vec::new();
        rust_files(&src, &mut files);
        let mut total = 0;
        for f in &files {
            let lines = std::fs::read_to_string(f).unwrap().lines().count();
            total += lines;
            if lines > 600 {
                too_big.push(format!("{}: {lines} lines", f.display()));
            }
        }
        if total > 5000 {
            too_big.push(format!("{}: {total} lines in all", src.display()));
        }
    }
    assert!(too_big.is_empty(), "{}", too_big.join("\n"));
}
