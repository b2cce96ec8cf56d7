//! The imports run one way (issue 29): the `crate::` and `super::` references of the
//! library's non-test code, read from `src/`, make
//! - among the top-level modules, a graph whose every edge goes down the layers drawn in
//!   docs/design/architecture.md (the fenced `layers` block: one layer a line, top
//!   first), which therefore has no cycle, and which names every module once;
//! - inside every folder, a graph of its files (siblings) without a cycle.
//!
//! Test code (`#[cfg(test)]` modules and files) is left out: a test may use what is
//! above it. The binary (`main.rs`, `cli/`) sits above everything and is not read.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// A library source file: its module path and its non-test text, comments removed.
struct Source {
    rel: String,
    module: Vec<String>,
    text: String,
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).to_path_buf()
}

fn walk(dir: &Path, out: &mut Vec<PathBuf>) {
    let mut entries: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    entries.sort();
    for p in entries {
        if p.is_dir() {
            walk(&p, out);
        } else if p.extension().is_some_and(|e| e == "rs") {
            out.push(p);
        }
    }
}

/// The module path of a file relative to `src/` (`sim/turb/mod.rs` → [sim, turb]).
fn module_of(rel: &str) -> Vec<String> {
    let mut parts: Vec<String> = rel
        .trim_end_matches(".rs")
        .split('/')
        .map(String::from)
        .collect();
    if parts.last().is_some_and(|p| p == "mod") {
        parts.pop();
    }
    parts
}

/// Drop `//` comments (doc comments included) line by line.
fn strip_comments(text: &str) -> String {
    text.lines()
        .map(|l| match l.find("//") {
            Some(i) => &l[..i],
            None => l,
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// `text` without its `#[cfg(test)]` items: a `mod name { … }` (to its matching
/// brace) or a single item up to its `;`.
fn without_test_modules(text: &str) -> String {
    let mut out = String::new();
    let mut rest = text;
    while let Some(i) = rest.find("#[cfg(test)]") {
        out.push_str(&rest[..i]);
        rest = &rest[i..];
        let (brace, semi) = (rest.find('{'), rest.find(';'));
        match (brace, semi) {
            (Some(b), s) if s.is_none_or(|s| b < s) => {
                let mut depth = 0usize;
                let mut end = rest.len();
                for (k, c) in rest[b..].char_indices() {
                    match c {
                        '{' => depth += 1,
                        '}' => {
                            depth -= 1;
                            if depth == 0 {
                                end = b + k + 1;
                                break;
                            }
                        }
                        _ => {}
                    }
                }
                rest = &rest[end..];
            }
            (_, Some(s)) => rest = &rest[s + 1..],
            _ => rest = "",
        }
    }
    out.push_str(rest);
    out
}

fn sources() -> Vec<Source> {
    let src = root().join("src");
    let mut files = vec![];
    walk(&src, &mut files);
    let texts: Vec<(String, String)> = files
        .iter()
        .map(|p| {
            let rel = p
                .strip_prefix(&src)
                .unwrap()
                .to_string_lossy()
                .replace('\\', "/");
            (rel, std::fs::read_to_string(p).unwrap())
        })
        .collect();
    // Files of `#[cfg(test)] mod name;` declarations are test code.
    let mut test_files = BTreeSet::new();
    for (rel, text) in &texts {
        let t = strip_comments(text);
        let mut rest = t.as_str();
        while let Some(i) = rest.find("#[cfg(test)]") {
            rest = &rest[i + "#[cfg(test)]".len()..];
            let decl = rest.trim_start().trim_start_matches("pub ").trim_start();
            if let Some(name) = decl.strip_prefix("mod ") {
                let name: String = name
                    .chars()
                    .take_while(|c| c.is_alphanumeric() || *c == '_')
                    .collect();
                if name.chars().count() > 0
                    && name.len() < decl.len()
                    && decl[4 + name.len()..].trim_start().starts_with(';')
                {
                    let base = module_of(rel).join("/");
                    let prefix = if base.is_empty() {
                        String::new()
                    } else {
                        format!("{base}/")
                    };
                    test_files.insert(format!("{prefix}{name}.rs"));
                    test_files.insert(format!("{prefix}{name}/mod.rs"));
                }
            }
        }
    }
    texts
        .into_iter()
        .filter(|(rel, _)| {
            !test_files.contains(rel)
                && rel != "main.rs"
                && rel != "lib.rs"
                && !rel.starts_with("cli/")
        })
        .map(|(rel, text)| {
            let text = without_test_modules(&strip_comments(&text));
            Source {
                module: module_of(&rel),
                rel,
                text,
            }
        })
        .collect()
}

fn ident(s: &str) -> &str {
    let n = s
        .find(|c: char| !(c.is_alphanumeric() || c == '_'))
        .unwrap_or(s.len());
    &s[..n]
}

/// The first segments named after every `prefix` in `text`: `prefix::a::…` gives `a`,
/// `prefix::{a::…, b}` gives `a` and `b`.
fn heads_after(text: &str, prefix: &str) -> Vec<String> {
    let mut out = vec![];
    let mut rest = text;
    while let Some(i) = rest.find(prefix) {
        let before = rest[..i].chars().last();
        rest = &rest[i + prefix.len()..];
        // `$crate::` counts; `foo_crate::` or `x.crate::` does not exist.
        if before.is_some_and(|c| c.is_alphanumeric() || c == '_') {
            continue;
        }
        if let Some(group) = rest.strip_prefix('{') {
            let mut depth = 1;
            let mut item_start = true;
            for (k, c) in group.char_indices() {
                match c {
                    '{' => depth += 1,
                    '}' => {
                        depth -= 1;
                        if depth == 0 {
                            break;
                        }
                    }
                    ',' if depth == 1 => {
                        item_start = true;
                        continue;
                    }
                    c if c.is_whitespace() => continue,
                    _ => {}
                }
                if item_start && depth == 1 && (c.is_alphanumeric() || c == '_') {
                    out.push(ident(&group[k..]).to_string());
                }
                item_start = false;
            }
        } else {
            let id = ident(rest);
            if !id.is_empty() {
                out.push(id.to_string());
            }
        }
    }
    out
}

/// Every module path a source refers to, absolute from the crate root.
fn references(s: &Source) -> BTreeSet<Vec<String>> {
    let mut refs = BTreeSet::new();
    for h in heads_after(&s.text, "crate::") {
        refs.insert(vec![h]);
    }
    // Longer `crate::a::b` paths for the folder graphs.
    let mut rest = s.text.as_str();
    while let Some(i) = rest.find("crate::") {
        rest = &rest[i + "crate::".len()..];
        let path: Vec<String> = rest
            .split("::")
            .map(ident)
            .take_while(|p| !p.is_empty())
            .map(String::from)
            .collect();
        if path.len() >= 2 {
            refs.insert(path[..2].to_vec());
            if path.len() >= 3 {
                refs.insert(path[..3].to_vec());
            }
        }
    }
    // `super::` of a file is its folder's module (of `mod.rs`, the folder's parent).
    let is_mod = s.rel.ends_with("mod.rs");
    let parent: Vec<String> = if is_mod {
        s.module[..s.module.len().saturating_sub(1)].to_vec()
    } else {
        s.module[..s.module.len() - 1].to_vec()
    };
    for h in heads_after(&s.text, "super::") {
        if h == "super" {
            continue;
        }
        let mut p = parent.clone();
        p.push(h);
        refs.insert(p);
    }
    refs
}

fn is_module(files: &BTreeSet<String>, path: &[String]) -> bool {
    let p = path.join("/");
    files.contains(&format!("{p}.rs")) || files.contains(&format!("{p}/mod.rs"))
}

/// A cycle of `edges`, if any (as the nodes along it).
fn find_cycle(edges: &BTreeMap<String, BTreeSet<String>>) -> Option<Vec<String>> {
    fn visit(
        n: &str,
        edges: &BTreeMap<String, BTreeSet<String>>,
        state: &mut BTreeMap<String, u8>,
        stack: &mut Vec<String>,
    ) -> Option<Vec<String>> {
        state.insert(n.to_string(), 1);
        stack.push(n.to_string());
        for m in edges.get(n).into_iter().flatten() {
            match state.get(m.as_str()).copied().unwrap_or(0) {
                1 => {
                    let at = stack.iter().position(|x| x == m).unwrap();
                    let mut c = stack[at..].to_vec();
                    c.push(m.clone());
                    return Some(c);
                }
                0 => {
                    if let Some(c) = visit(m, edges, state, stack) {
                        return Some(c);
                    }
                }
                _ => {}
            }
        }
        stack.pop();
        state.insert(n.to_string(), 2);
        None
    }
    let mut state = BTreeMap::new();
    for n in edges.keys() {
        if state.get(n.as_str()).copied().unwrap_or(0) == 0 {
            if let Some(c) = visit(n, edges, &mut state, &mut vec![]) {
                return Some(c);
            }
        }
    }
    None
}

/// The layers of docs/design/architecture.md, top first.
fn layers() -> Vec<Vec<String>> {
    let doc = std::fs::read_to_string(root().join("docs/design/architecture.md")).unwrap();
    let start = doc
        .find("```layers\n")
        .expect("a ```layers block in architecture.md");
    let body = &doc[start + "```layers\n".len()..];
    let end = body.find("```").expect("the layers block ends");
    body[..end]
        .lines()
        .map(|l| {
            l.split('#')
                .next()
                .unwrap()
                .split_whitespace()
                .map(String::from)
                .collect::<Vec<_>>()
        })
        .filter(|l| !l.is_empty())
        .collect()
}

/// (top-level edges, per-folder sibling edges, the edges' witnesses).
type Graphs = (
    BTreeMap<String, BTreeSet<String>>,
    BTreeMap<String, BTreeMap<String, BTreeSet<String>>>,
    BTreeMap<(String, String), String>,
);

fn graphs(srcs: &[Source]) -> Graphs {
    let files: BTreeSet<String> = {
        let src = root().join("src");
        let mut all = vec![];
        walk(&src, &mut all);
        all.iter()
            .map(|p| {
                p.strip_prefix(&src)
                    .unwrap()
                    .to_string_lossy()
                    .replace('\\', "/")
            })
            .collect()
    };
    let mut top: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    let mut folders: BTreeMap<String, BTreeMap<String, BTreeSet<String>>> = BTreeMap::new();
    let mut why = BTreeMap::new();
    for s in srcs {
        let me = &s.module;
        top.entry(me[0].clone()).or_default();
        for r in references(s) {
            if r[0] != me[0] && is_module(&files, &r[..1]) {
                top.entry(me[0].clone()).or_default().insert(r[0].clone());
                why.entry((me[0].clone(), r[0].clone()))
                    .or_insert_with(|| s.rel.clone());
            }
            let k = me.iter().zip(&r).take_while(|(a, b)| a == b).count();
            if k >= 1 && k < me.len() && k < r.len() && is_module(&files, &r[..=k]) {
                let folder = me[..k].join("/");
                let (a, b) = (me[k].clone(), r[k].clone());
                why.entry((format!("{folder}/{a}"), format!("{folder}/{b}")))
                    .or_insert_with(|| s.rel.clone());
                folders
                    .entry(folder)
                    .or_default()
                    .entry(a)
                    .or_default()
                    .insert(b);
            }
        }
    }
    (top, folders, why)
}

/// Every top-level module's imports go down the documented layers, and every module is
/// drawn once.
#[test]
fn top_level_modules_follow_the_documented_layers() {
    let srcs = sources();
    assert!(srcs.len() > 50, "read {} files", srcs.len());
    let (top, _, why) = graphs(&srcs);
    let layers = layers();
    let mut layer_of = BTreeMap::new();
    for (i, l) in layers.iter().enumerate() {
        for m in l {
            assert!(
                layer_of.insert(m.clone(), i).is_none(),
                "{m} drawn twice in architecture.md"
            );
        }
    }
    let modules: BTreeSet<&String> = top.keys().collect();
    let drawn: BTreeSet<&String> = layer_of.keys().collect();
    assert_eq!(
        modules, drawn,
        "architecture.md's layers and src/'s top-level modules"
    );
    let mut wrong = vec![];
    for (a, bs) in &top {
        for b in bs {
            if layer_of[b] <= layer_of[a] {
                wrong.push(format!("{a} -> {b} ({})", why[&(a.clone(), b.clone())]));
            }
        }
    }
    assert!(wrong.is_empty(), "imports against the layers: {wrong:#?}");
    assert_eq!(find_cycle(&top), None);
}

/// Inside every folder the files import one another one way.
#[test]
fn folders_have_no_import_cycle() {
    let (_, folders, why) = graphs(&sources());
    assert!(folders.len() >= 8, "{} folders", folders.len());
    for (folder, edges) in &folders {
        if let Some(c) = find_cycle(edges) {
            let hops: Vec<String> = c
                .windows(2)
                .map(|w| {
                    let key = (format!("{folder}/{}", w[0]), format!("{folder}/{}", w[1]));
                    format!("{} -> {} ({})", w[0], w[1], why[&key])
                })
                .collect();
            panic!("import cycle in src/{folder}: {hops:#?}");
        }
    }
}

/// The reader of the graph sees what it must: grouped imports, `$crate::` in macros,
/// `super::` of files and of `mod.rs`, and a made-up cycle.
#[test]
fn import_graph_reader_sees_groups_and_cycles() {
    assert_eq!(
        heads_after("use crate::{a::X, b, c::{d, e}};", "crate::"),
        ["a", "b", "c"]
    );
    assert_eq!(heads_after("$crate::names::Named", "crate::"), ["names"]);
    assert_eq!(heads_after("foo_crate::x", "crate::"), Vec::<String>::new());
    let s = Source {
        rel: "sim/driver.rs".into(),
        module: vec!["sim".into(), "driver".into()],
        text: "use super::spec::RunSpec; use super::{turb::X, NZ};".into(),
    };
    let r = references(&s);
    assert!(
        r.contains(&vec!["sim".to_string(), "spec".to_string()]),
        "{r:?}"
    );
    assert!(
        r.contains(&vec!["sim".to_string(), "turb".to_string()]),
        "{r:?}"
    );
    let mut e: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    e.entry("a".into()).or_default().insert("b".into());
    e.entry("b".into()).or_default().insert("c".into());
    assert_eq!(find_cycle(&e), None);
    e.entry("c".into()).or_default().insert("a".into());
    assert_eq!(find_cycle(&e).map(|c| c.len()), Some(4));
    // Test modules are left out, the code after them is not.
    let t = "use crate::a::X;\n#[cfg(test)]\nmod tests { use crate::b::Y; fn f() { g(); } }\nuse crate::c::Z;";
    assert_eq!(heads_after(&without_test_modules(t), "crate::"), ["a", "c"]);
}
