//! The dependency rules of ARCHITECTURE.md, enforced: every `crate::` path in `src/` (in
//! `use` items and inline) is an edge from the top-level module of its file to the module
//! it names, and the table "Allowed dependencies" in ARCHITECTURE.md must list exactly
//! those edges, in an order without cycles. A new edge fails here until the table (and so
//! the design) says it is wanted.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

const ROOT: &str = env!("CARGO_MANIFEST_DIR");

/// Files whose `crate::` paths are not edges: the crate root (module declarations and
/// the re-exports that keep moved paths working) and the binary's entry.
const SKIPPED: [&str; 2] = ["lib.rs", "main.rs"];

/// Edges inside a module that the table cannot express: (file, forbidden path, why).
const FILE_RULES: [(&str, &str, &str); 10] = [
    (
        "model/directions.rs",
        "super::infer",
        "the attribute directions know no Model (fit them in latent_fit.rs)",
    ),
    (
        "model/directions.rs",
        "crate::model",
        "the attribute directions know no Model",
    ),
    (
        "model/latent.rs",
        "super::infer",
        "the PCA knows no Model (fit it in latent_fit.rs)",
    ),
    (
        "model/latent.rs",
        "super::io",
        "the PCA knows no model files",
    ),
    (
        "model/latent.rs",
        "super::train",
        "the PCA knows no training",
    ),
    (
        "model/latent.rs",
        "super::latent_fit",
        "fitting depends on the PCA, not back",
    ),
    ("model/latent.rs", "crate::model", "the PCA knows no Model"),
    (
        "model/config.rs",
        "super::train",
        "normalisation lives in config, training uses it",
    ),
    (
        "model/infer.rs",
        "super::train",
        "inference does not reach into training",
    ),
    (
        "trajectory/projection.rs",
        "super::place",
        "the solver knows no recording",
    ),
];

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

/// The text without comments (whole-line `//` comments, which hold the doc links).
/// A file's code without comments and without its unit tests (a trailing `#[cfg(test)]`
/// module): the table is about what the product's code uses.
fn code(text: &str) -> String {
    let lines: Vec<&str> = text.lines().collect();
    let end = lines
        .windows(2)
        .position(|w| w[0].trim() == "#[cfg(test)]" && w[1].starts_with("mod "))
        .unwrap_or(lines.len());
    lines[..end]
        .iter()
        .filter(|l| !l.trim_start().starts_with("//"))
        .copied()
        .collect::<Vec<_>>()
        .join("\n")
}

fn ident(s: &str) -> String {
    s.chars()
        .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
        .collect()
}

/// The first names of the items of a `{a::b, c, d::{e, f}}` group (text after the `{`).
fn group_heads(s: &str) -> Vec<String> {
    let mut out = Vec::new();
    let (mut depth, mut start) = (0usize, 0usize);
    for (i, c) in s.char_indices() {
        match c {
            '{' => depth += 1,
            '}' if depth == 0 => {
                out.push(ident(s[start..i].trim()));
                break;
            }
            '}' => depth -= 1,
            ',' if depth == 0 => {
                out.push(ident(s[start..i].trim()));
                start = i + 1;
            }
            _ => {}
        }
    }
    out.retain(|x| !x.is_empty());
    out
}

/// The top-level modules `text` names through `crate::`.
fn crate_deps(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    for (i, _) in text.match_indices("crate::") {
        let rest = &text[i + "crate::".len()..];
        if let Some(group) = rest.strip_prefix('{') {
            out.extend(group_heads(group));
        } else {
            let id = ident(rest);
            if !id.is_empty() {
                out.insert(id);
            }
        }
    }
    out
}

/// The module a file of `src/` belongs to: its first folder, or its stem.
fn module_of(rel: &Path) -> String {
    let first = rel
        .components()
        .next()
        .unwrap()
        .as_os_str()
        .to_string_lossy();
    first.trim_end_matches(".rs").to_string()
}

/// The "Allowed dependencies" table of ARCHITECTURE.md, in its row order.
fn allowed() -> Vec<(String, BTreeSet<String>)> {
    let doc = std::fs::read_to_string(Path::new(ROOT).join("ARCHITECTURE.md")).unwrap();
    let start = doc
        .find("## Allowed dependencies")
        .expect("ARCHITECTURE.md has a section \"## Allowed dependencies\"");
    let mut rows = Vec::new();
    for line in doc[start..].lines().skip(1) {
        if line.starts_with("## ") {
            break;
        }
        let cells: Vec<&str> = line.trim().trim_matches('|').split('|').collect();
        if !line.trim_start().starts_with('|') || cells.len() < 2 {
            continue;
        }
        let name = cells[0].trim().trim_matches('`');
        if name == "module" || name.starts_with('-') {
            continue;
        }
        let uses = cells[1]
            .split(',')
            .map(|x| x.trim().trim_matches('`').to_string())
            .filter(|x| !x.is_empty() && x != "—")
            .collect();
        rows.push((name.to_string(), uses));
    }
    rows
}

/// Every edge of the code: module → (module it uses → the files that use it).
fn edges() -> BTreeMap<String, BTreeMap<String, BTreeSet<String>>> {
    let src = Path::new(ROOT).join("src");
    let mut files = Vec::new();
    rust_files(&src, &mut files);
    let mut out: BTreeMap<String, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    for f in files {
        let rel = f.strip_prefix(&src).unwrap().to_path_buf();
        let name = rel.to_string_lossy().replace('\\', "/");
        if SKIPPED.contains(&name.as_str()) || name.starts_with("cli/") {
            continue;
        }
        let m = module_of(&rel);
        let entry = out.entry(m.clone()).or_default();
        for d in crate_deps(&code(&std::fs::read_to_string(&f).unwrap())) {
            if d != m {
                entry.entry(d).or_default().insert(name.clone());
            }
        }
    }
    out
}

#[test]
fn every_edge_is_in_the_table_and_every_table_edge_is_used() {
    let table = allowed();
    let code = edges();
    let listed: BTreeMap<_, _> = table.iter().cloned().collect();
    let mut problems = Vec::new();
    for (m, uses) in &code {
        let Some(ok) = listed.get(m) else {
            problems.push(format!(
                "module `{m}` has no row in ARCHITECTURE.md's table"
            ));
            continue;
        };
        for (d, files) in uses {
            if !ok.contains(d) {
                problems.push(format!(
                    "`{m}` uses `{d}` ({}), which the table does not allow",
                    files.iter().cloned().collect::<Vec<_>>().join(", ")
                ));
            }
        }
        for d in ok {
            if !uses.contains_key(d) {
                problems.push(format!(
                    "the table lets `{m}` use `{d}`, but it does not: drop it from the row"
                ));
            }
        }
    }
    for m in listed.keys() {
        if !code.contains_key(m) {
            problems.push(format!(
                "the table lists `{m}`, which is not a module of src/"
            ));
        }
    }
    assert!(problems.is_empty(), "\n{}", problems.join("\n"));
}

#[test]
fn the_table_is_in_pipeline_order_without_cycles() {
    // Each module may use only modules of earlier rows: the table is a topological order,
    // so there is no cycle.
    let table = allowed();
    let mut seen = BTreeSet::new();
    for (m, uses) in &table {
        for d in uses {
            assert!(
                seen.contains(d),
                "`{m}` uses `{d}`, which comes later in the table (or is not in it)"
            );
        }
        seen.insert(m.clone());
    }
    // The check knows no model, the trajectory knows neither.
    let row = |m: &str| &table.iter().find(|(n, _)| n == m).unwrap().1;
    assert!(!row("check").contains("model"));
    assert!(!row("trajectory").contains("model") && !row("trajectory").contains("check"));
}

#[test]
fn file_rules_hold() {
    let src = Path::new(ROOT).join("src");
    for (file, path, why) in FILE_RULES {
        let text = code(&std::fs::read_to_string(src.join(file)).unwrap());
        assert!(
            !text.contains(path),
            "src/{file} names `{path}`: {why} (ARCHITECTURE.md)"
        );
    }
}

#[test]
fn the_parser_reads_groups_and_inline_paths() {
    let d = crate_deps(
        "use crate::{check::{self, Verdict}, dataset::Track};\nlet x = crate::kbm::DT;\n\
         use crate::geometry;",
    );
    let want: BTreeSet<String> = ["check", "dataset", "kbm", "geometry"]
        .map(String::from)
        .into();
    assert_eq!(d, want);
    assert!(code("/// see [`crate::model`]\nfn f() {}")
        .find("crate::")
        .is_none());
}
