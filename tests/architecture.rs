//! `docs/architecture.md` stays true: its crate graph lists exactly the workspace's members,
//! each with exactly the monocle crates its `Cargo.toml` depends on.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

fn repo() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/.."))
}

/// Package name → the monocle crates it depends on (short names), from the manifests.
fn from_manifests() -> BTreeMap<String, BTreeSet<String>> {
    let root: toml::Table = std::fs::read_to_string(repo().join("Cargo.toml"))
        .unwrap()
        .parse()
        .unwrap();
    let members = root["workspace"]["members"].as_array().unwrap();
    members
        .iter()
        .map(|m| {
            let manifest: toml::Table =
                std::fs::read_to_string(repo().join(m.as_str().unwrap()).join("Cargo.toml"))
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
