//! Every repository file that the code and the documentation cite exists, and every section
//! of `docs/design.md` they cite by number exists.
//!
//! **What is scanned.** Every file under `src/`, `include/`, `c_examples/`, `tests/`,
//! `benches/` and `scripts/` whose syntax is known (Rust, C and C++, Python, shell, TOML,
//! Makefiles, Markdown), and every `*.md` file of the repository outside `target/` and
//! hidden directories, except `CHANGELOG.md`: history names files as they were when it
//! was written.
//!
//! **Where citations are looked for.** In Rust, C and C++ only in comments (`//`, `///`,
//! `//!`, `/* … */`); in Python in `#` comments and triple-quoted strings (docstrings); in
//! shell, TOML and Makefiles in `#` comments; in Markdown everywhere, code blocks included.
//! String literals in code are not read: tests write scene files and name missing files
//! there on purpose.
//!
//! **What counts as a citation.** URLs (`scheme://…`) are removed first. Then, in the words
//! made of letters, digits and `_ - . /`:
//! - a *repository path*: a word whose first component is a top-level directory of the
//!   repository (`src`, `docs`, `tests`, `benches`, `scripts`, `scenes`, `include`,
//!   `c_examples`, `fuzz`, `packaging`) and that ends in a file extension or in `/` (a
//!   directory); `./` and `../` prefixes are resolved from the citing file's directory, and
//!   a trailing `.` (the end of a sentence) is dropped. Words without an extension
//!   (`fuzz/pndf_query`, a fuzz target) and absolute paths are not citations; nor are bare
//!   file names such as an example's `out.exr`, `render.png` or `scene.toml`, and example
//!   directories such as `maps/` (not top-level directories);
//! - a *bare document name*: a word without `/` ending in `.md`, found beside the citing
//!   file, at the top of the repository or in `docs/` (so `PERFORMANCE.md` in a comment
//!   resolves to `docs/PERFORMANCE.md`);
//! - in Markdown, a *link target* `[text](target)` that is not a URL or an anchor: resolved
//!   from the Markdown file's directory, its `#anchor` dropped;
//! - a *section of the design document*: `§N` or `§N.M` right after a citation of
//!   `docs/design.md` (or `design.md`), also as lists and ranges (`§2, §3`, `§2–§5`), and
//!   any `§N` inside `docs/design.md` itself. The section must be a numbered heading there
//!   (`## N. Title`, `### N.M Title`).
//!
//! A citation fails when no candidate exists; the failure names the citing file, its line,
//! the word as written and what was missing.

use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Top-level directories a repository path starts with.
const TOP_DIRS: [&str; 10] = [
    "src",
    "docs",
    "tests",
    "benches",
    "scripts",
    "scenes",
    "include",
    "c_examples",
    "fuzz",
    "packaging",
];

/// Directories whose source files are scanned (besides every Markdown file).
const SCANNED_DIRS: [&str; 6] = [
    "src",
    "include",
    "c_examples",
    "tests",
    "benches",
    "scripts",
];

/// The design document whose sections code cites as `docs/design.md §N`.
const DESIGN: &str = "docs/design.md";

/// How a file's citations are found.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Syntax {
    /// Rust, C, C++: comments only.
    CLike,
    /// Python: `#` comments and triple-quoted strings.
    Python,
    /// Shell, TOML, Makefiles: `#` comments.
    Hash,
    /// Markdown: the whole text.
    Markdown,
}

fn syntax_of(path: &str) -> Option<Syntax> {
    let name = path.rsplit('/').next().unwrap_or(path);
    if name == "Makefile" {
        return Some(Syntax::Hash);
    }
    let ext = name.rsplit_once('.').map(|(_, e)| e)?;
    Some(match ext {
        "rs" | "c" | "h" | "cpp" | "hpp" | "cc" => Syntax::CLike,
        "py" => Syntax::Python,
        "sh" | "toml" | "in" | "cmake" => Syntax::Hash,
        "md" => Syntax::Markdown,
        _ => return None,
    })
}

/// The parts of `text` where citations are looked for, everything else blanked (newlines
/// kept, so line numbers stay).
fn cited_text(syntax: Syntax, text: &str) -> String {
    match syntax {
        Syntax::Markdown => text.to_string(),
        Syntax::CLike => c_comments(text),
        Syntax::Python => python_comments(text),
        Syntax::Hash => hash_comments(text),
    }
}

/// Blanks one char (newlines stay).
fn blank(c: char) -> char {
    if c == '\n' {
        '\n'
    } else {
        ' '
    }
}

/// The comments of Rust, C or C++ source: string, raw-string and char literals and code
/// blanked.
fn c_comments(text: &str) -> String {
    let s: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    let ident = |c: char| c.is_alphanumeric() || c == '_';
    while i < s.len() {
        let c = s[i];
        let next = s.get(i + 1).copied();
        if c == '/' && next == Some('/') {
            while i < s.len() && s[i] != '\n' {
                out.push(s[i]);
                i += 1;
            }
            continue;
        }
        if c == '/' && next == Some('*') {
            let mut depth = 0;
            while i < s.len() {
                if s[i] == '/' && s.get(i + 1) == Some(&'*') {
                    depth += 1;
                    out.push_str("  ");
                    i += 2;
                } else if s[i] == '*' && s.get(i + 1) == Some(&'/') {
                    depth -= 1;
                    out.push_str("  ");
                    i += 2;
                    if depth == 0 {
                        break;
                    }
                } else {
                    out.push(s[i]);
                    i += 1;
                }
            }
            continue;
        }
        // Raw strings: r"…", r#"…"#, br"…" (the `r` not ending an identifier).
        if c == 'r'
            && (i == 0 || !ident(s[i - 1]) || (s[i - 1] == 'b' && (i < 2 || !ident(s[i - 2]))))
        {
            let mut j = i + 1;
            while s.get(j) == Some(&'#') {
                j += 1;
            }
            if s.get(j) == Some(&'"') {
                let hashes = j - i - 1;
                for &ch in &s[i..=j] {
                    out.push(blank(ch));
                }
                i = j + 1;
                while i < s.len() {
                    if s[i] == '"' && (0..hashes).all(|h| s.get(i + 1 + h) == Some(&'#')) {
                        for _ in 0..=hashes {
                            out.push(' ');
                        }
                        i += 1 + hashes;
                        break;
                    }
                    out.push(blank(s[i]));
                    i += 1;
                }
                continue;
            }
        }
        if c == '"' {
            out.push(' ');
            i += 1;
            while i < s.len() {
                let ch = s[i];
                if ch == '\\' {
                    out.push(' ');
                    if let Some(&e) = s.get(i + 1) {
                        out.push(blank(e));
                    }
                    i += 2;
                    continue;
                }
                out.push(blank(ch));
                i += 1;
                if ch == '"' {
                    break;
                }
            }
            continue;
        }
        if c == '\'' {
            // A char literal ('x', '\n', '\u{…}', '"'); otherwise a lifetime.
            let end = if next == Some('\\') {
                (i + 2..(i + 12).min(s.len())).find(|&j| s[j] == '\'')
            } else if s.get(i + 2) == Some(&'\'') {
                Some(i + 2)
            } else {
                None
            };
            if let Some(end) = end {
                for &ch in &s[i..=end] {
                    out.push(blank(ch));
                }
                i = end + 1;
                continue;
            }
        }
        out.push(blank(c));
        i += 1;
    }
    out
}

/// Python: `#` comments and triple-quoted strings kept; other strings and code blanked.
fn python_comments(text: &str) -> String {
    let s: Vec<char> = text.chars().collect();
    let mut out = String::with_capacity(text.len());
    let mut i = 0;
    while i < s.len() {
        let c = s[i];
        if c == '#' {
            while i < s.len() && s[i] != '\n' {
                out.push(s[i]);
                i += 1;
            }
            continue;
        }
        if (c == '"' || c == '\'') && s.get(i + 1) == Some(&c) && s.get(i + 2) == Some(&c) {
            out.push_str("   ");
            i += 3;
            while i < s.len()
                && !(s[i] == c && s.get(i + 1) == Some(&c) && s.get(i + 2) == Some(&c))
            {
                out.push(s[i]);
                i += 1;
            }
            out.push_str("   ");
            i += 3;
            continue;
        }
        if c == '"' || c == '\'' {
            out.push(' ');
            i += 1;
            while i < s.len() && s[i] != c && s[i] != '\n' {
                if s[i] == '\\' {
                    out.push(' ');
                    i += 1;
                }
                if i < s.len() {
                    out.push(blank(s[i]));
                    i += 1;
                }
            }
            if i < s.len() && s[i] == c {
                out.push(' ');
                i += 1;
            }
            continue;
        }
        out.push(blank(c));
        i += 1;
    }
    out
}

/// Shell, TOML, Makefiles: from a `#` outside quotes (at the line start or after a space)
/// to the end of the line.
fn hash_comments(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    for line in text.split_inclusive('\n') {
        let chars: Vec<char> = line.chars().collect();
        let mut quote: Option<char> = None;
        let mut start = None;
        for (k, &c) in chars.iter().enumerate() {
            match quote {
                Some(q) if c == q => quote = None,
                Some(_) => {}
                None if c == '"' || c == '\'' => quote = Some(c),
                None if c == '#' && (k == 0 || chars[k - 1].is_whitespace()) => {
                    start = Some(k);
                    break;
                }
                None => {}
            }
        }
        for (k, &c) in chars.iter().enumerate() {
            out.push(if start.is_some_and(|s| k >= s) {
                c
            } else {
                blank(c)
            });
        }
    }
    out
}

/// `text` with every URL (`scheme://…`) blanked.
fn without_urls(text: &str) -> String {
    let s: Vec<char> = text.chars().collect();
    let mut out: Vec<char> = s.clone();
    let mut i = 0;
    while i + 2 < s.len() {
        if s[i] == ':' && s[i + 1] == '/' && s[i + 2] == '/' {
            let mut a = i;
            while a > 0 && (s[a - 1].is_ascii_alphanumeric() || "+.-".contains(s[a - 1])) {
                a -= 1;
            }
            let mut b = i + 3;
            while b < s.len() && !s[b].is_whitespace() && !"<>\"'`)]".contains(s[b]) {
                b += 1;
            }
            if a < i {
                for c in &mut out[a..b] {
                    *c = ' ';
                }
            }
            i = b;
        } else {
            i += 1;
        }
    }
    out.into_iter().collect()
}

/// One citation: where it is, the word as written, the repository paths (files or, ending in
/// `/`, directories) any one of which satisfies it, and the design sections it names.
#[derive(Clone, Debug, PartialEq)]
struct Citation {
    line: usize,
    word: String,
    candidates: Vec<String>,
    sections: Vec<String>,
}

/// The directory part of a repository-relative path (`""` at the top).
fn parent(path: &str) -> &str {
    path.rsplit_once('/').map_or("", |(d, _)| d)
}

/// `rel` resolved against directory `base`: `.` and `..` components applied; `None` when it
/// climbs out of the repository. A trailing `/` is kept.
fn join(base: &str, rel: &str) -> Option<String> {
    let mut parts: Vec<&str> = base.split('/').filter(|p| !p.is_empty()).collect();
    let dir = rel.ends_with('/');
    for p in rel.split('/') {
        match p {
            "" | "." => {}
            ".." => {
                parts.pop()?;
            }
            p => parts.push(p),
        }
    }
    let mut out = parts.join("/");
    if dir && !out.is_empty() {
        out.push('/');
    }
    Some(out)
}

/// Whether the last component of `word` ends in a file extension (`.` and 1–8 letters or
/// digits, not all digits).
fn has_extension(word: &str) -> bool {
    let name = word.rsplit('/').next().unwrap_or(word);
    match name.rsplit_once('.') {
        Some((stem, ext)) => {
            !stem.is_empty()
                && (1..=8).contains(&ext.len())
                && ext.chars().all(|c| c.is_ascii_alphanumeric())
                && !ext.chars().all(|c| c.is_ascii_digit())
        }
        None => false,
    }
}

/// The candidates a word of `file` (repository-relative) stands for, or `None` when the
/// word is not a citation.
fn resolve_word(file: &str, word: &str) -> Option<Vec<String>> {
    let dir = parent(file);
    if word.starts_with('/') || word.contains("//") {
        return None;
    }
    // A directory component in capitals (`fuzz/artifacts/TARGET/`) is a placeholder.
    let components: Vec<&str> = word.split('/').collect();
    let placeholder = components[..components.len() - 1].iter().any(|c| {
        c.chars().any(|ch| ch.is_ascii_uppercase())
            && c.chars()
                .all(|ch| ch.is_ascii_uppercase() || ch.is_ascii_digit() || ch == '_')
    });
    if placeholder {
        return None;
    }
    let relative = word.starts_with("./") || word.starts_with("../");
    if relative {
        // Only Markdown cites relative to itself; in code `./x` is an example argument.
        if syntax_of(file) != Some(Syntax::Markdown) {
            return None;
        }
        let path = join(dir, word)?;
        let first = path.split('/').next().unwrap_or("");
        let file_like = has_extension(&path) || path.ends_with('/');
        return (file_like
            && !path.is_empty()
            && (TOP_DIRS.contains(&first) || path.ends_with(".md")))
        .then(|| vec![path]);
    }
    let first = word.split('/').next().unwrap_or("");
    if word.contains('/') {
        if TOP_DIRS.contains(&first) && (has_extension(word) || word.ends_with('/')) {
            return Some(vec![join("", word)?]);
        }
        return None;
    }
    if word.ends_with(".md") && has_extension(word) {
        let mut c = vec![join(dir, word)?, word.to_string(), format!("docs/{word}")];
        c.dedup();
        return Some(c);
    }
    None
}

/// Parses `§N(.M)*` lists and ranges at the start of `rest` (after a design-document
/// citation): the section numbers named.
fn section_list(rest: &[char]) -> Vec<String> {
    let mut out = Vec::new();
    let mut i = 0;
    let skip_spaces = |i: &mut usize| {
        while *i < rest.len() && rest[*i] == ' ' {
            *i += 1;
        }
    };
    skip_spaces(&mut i);
    if rest.get(i) == Some(&',') {
        i += 1;
        skip_spaces(&mut i);
    }
    let mut first = true;
    loop {
        // After a range dash the `§` may be left out (`§2–5`); after `,`, `and`, `or` not.
        let mut range = false;
        if !first {
            skip_spaces(&mut i);
            let sep: String = rest[i..].iter().take(4).collect();
            if sep.starts_with('–') || sep.starts_with('-') {
                range = true;
                i += 1;
            } else if sep.starts_with(',') {
                i += 1;
            } else if sep.starts_with("and ") {
                i += 3;
            } else if sep.starts_with("or ") {
                i += 2;
            } else {
                break;
            }
            skip_spaces(&mut i);
        }
        let had_mark = rest.get(i) == Some(&'§');
        if had_mark {
            i += 1;
        } else if !range || !rest.get(i).is_some_and(|c| c.is_ascii_digit()) {
            break;
        }
        let start = i;
        while i < rest.len() && (rest[i].is_ascii_digit() || rest[i] == '.') {
            i += 1;
        }
        let number: String = rest[start..i].iter().collect();
        let number = number.trim_end_matches('.').to_string();
        if number.is_empty() {
            break;
        }
        out.push(number);
        first = false;
    }
    out
}

fn word_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || "_-./".contains(c)
}

/// Every citation in `text`, the contents of repository file `file`.
fn citations(file: &str, text: &str) -> Vec<Citation> {
    let Some(syntax) = syntax_of(file) else {
        return Vec::new();
    };
    let text: Vec<char> = without_urls(&cited_text(syntax, text)).chars().collect();
    let mut line_of = Vec::with_capacity(text.len());
    let mut line = 1;
    for &c in &text {
        line_of.push(line);
        if c == '\n' {
            line += 1;
        }
    }
    let mut out = Vec::new();
    let mut links = BTreeSet::new();
    if syntax == Syntax::Markdown {
        // [text](target): the target from `](` to the closing `)`.
        let mut i = 0;
        while i + 1 < text.len() {
            if text[i] == ']' && text[i + 1] == '(' {
                let start = i + 2;
                let end = (start..text.len()).find(|&j| text[j] == ')' || text[j] == '\n');
                if let Some(end) = end.filter(|&e| text[e] == ')') {
                    let target: String = text[start..end].iter().collect();
                    let target = target.split_whitespace().next().unwrap_or("");
                    let path = target.split('#').next().unwrap_or("");
                    if !path.is_empty() && !target.contains(':') && !path.starts_with('/') {
                        if let Some(p) = join(parent(file), path) {
                            links.insert(start);
                            out.push(Citation {
                                line: line_of[start],
                                word: target.to_string(),
                                candidates: vec![p],
                                sections: Vec::new(),
                            });
                        }
                    }
                }
            }
            i += 1;
        }
    }
    let mut i = 0;
    while i < text.len() {
        if !word_char(text[i]) || (i > 0 && word_char(text[i - 1])) {
            i += 1;
            continue;
        }
        let start = i;
        while i < text.len() && word_char(text[i]) {
            i += 1;
        }
        if links.contains(&start) {
            continue;
        }
        let mut word: String = text[start..i].iter().collect();
        while word.ends_with('.') {
            word.pop();
        }
        let end = start + word.chars().count();
        let Some(candidates) = resolve_word(file, &word) else {
            continue;
        };
        let sections = if candidates.iter().any(|c| c == DESIGN) {
            section_list(&text[end..])
        } else {
            Vec::new()
        };
        out.push(Citation {
            line: line_of[start],
            word,
            candidates,
            sections,
        });
    }
    if file == DESIGN {
        for (k, &c) in text.iter().enumerate() {
            if c == '§' {
                let sections = section_list(&text[k..]);
                if !sections.is_empty() {
                    out.push(Citation {
                        line: line_of[k],
                        word: format!("§{}", sections[0]),
                        candidates: vec![DESIGN.to_string()],
                        sections,
                    });
                }
            }
        }
    }
    out.sort_by_key(|c| c.line);
    out
}

/// The numbered sections of a design document: `## N. Title` gives `N`, `### N.M Title`
/// gives `N.M`.
fn design_sections(text: &str) -> BTreeSet<String> {
    let mut out = BTreeSet::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
        }
        if fenced || !line.starts_with('#') {
            continue;
        }
        let rest = line.trim_start_matches('#');
        let Some(number) = rest.split_whitespace().next() else {
            continue;
        };
        let number = number.trim_end_matches('.');
        if !number.is_empty() && number.chars().all(|c| c.is_ascii_digit() || c == '.') {
            out.insert(number.to_string());
        }
    }
    out
}

/// The failures of `file`'s citations: `exists(path)` says whether a repository path exists
/// (a directory when it ends in `/`), `sections` are the design document's.
fn problems(
    file: &str,
    text: &str,
    exists: &dyn Fn(&str) -> bool,
    sections: &BTreeSet<String>,
) -> Vec<String> {
    let mut out = Vec::new();
    for c in citations(file, text) {
        if !c.candidates.iter().any(|p| exists(p)) {
            out.push(format!(
                "{file}:{}: cites `{}`, which is not in the repository (looked for {})",
                c.line,
                c.word,
                c.candidates.join(", ")
            ));
            continue;
        }
        for s in &c.sections {
            if c.candidates.iter().any(|p| p == DESIGN && exists(p)) && !sections.contains(s) {
                out.push(format!(
                    "{file}:{}: cites {DESIGN} §{s}, which has no section {s}",
                    c.line
                ));
            }
        }
    }
    out
}

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// Repository-relative paths of the files below `dir` (relative), sorted; hidden
/// directories and `target/` skipped.
fn walk(root: &Path, dir: &str, out: &mut Vec<String>) {
    let Ok(entries) = std::fs::read_dir(root.join(dir)) else {
        return;
    };
    let mut entries: Vec<_> = entries.filter_map(Result::ok).collect();
    entries.sort_by_key(|e| e.file_name());
    for e in entries {
        let name = e.file_name().to_string_lossy().into_owned();
        if name.starts_with('.') || name == "target" {
            continue;
        }
        let rel = if dir.is_empty() {
            name
        } else {
            format!("{dir}/{name}")
        };
        let Ok(kind) = e.file_type() else { continue };
        if kind.is_dir() {
            walk(root, &rel, out);
        } else if kind.is_file() {
            out.push(rel);
        }
    }
}

/// The files the check reads (see the module docs).
fn scanned_files(root: &Path) -> Vec<String> {
    let mut all = Vec::new();
    walk(root, "", &mut all);
    let mut files: Vec<String> = all
        .into_iter()
        .filter(|f| {
            let scanned_dir = SCANNED_DIRS.iter().any(|d| f.starts_with(&format!("{d}/")));
            let markdown = f.ends_with(".md") && f != "CHANGELOG.md";
            (scanned_dir && syntax_of(f).is_some()) || markdown
        })
        .collect();
    files.sort();
    files.dedup();
    files
}

fn repo_exists(root: &Path) -> impl Fn(&str) -> bool + '_ {
    move |p: &str| {
        let path = root.join(p.trim_end_matches('/'));
        if p.ends_with('/') {
            path.is_dir()
        } else {
            path.is_file()
        }
    }
}

#[test]
fn every_cited_file_and_design_section_exists() {
    let root = root();
    let sections = std::fs::read_to_string(root.join(DESIGN))
        .map(|t| design_sections(&t))
        .unwrap_or_default();
    let exists = repo_exists(&root);
    let files = scanned_files(&root);
    assert!(
        files.len() > 100 && files.iter().any(|f| f == "README.md"),
        "the walk found {} files",
        files.len()
    );
    let mut failures = Vec::new();
    let mut cited = 0;
    for f in &files {
        let Ok(text) = std::fs::read_to_string(root.join(f)) else {
            continue;
        };
        cited += citations(f, &text).len();
        failures.extend(problems(f, &text, &exists, &sections));
    }
    assert!(
        cited > 200,
        "only {cited} citations found: is the scanner reading?"
    );
    assert!(
        failures.is_empty(),
        "{} citation(s) of missing files or sections:\n{}",
        failures.len(),
        failures.join("\n")
    );
}

/// The scanner on fabricated texts: it finds what is missing, names file and line, and
/// leaves alone what is not a citation.
#[test]
fn scanner_reports_missing_files_and_sections() {
    let present: BTreeSet<&str> = [
        "docs/design.md",
        "docs/PERFORMANCE.md",
        "docs/",
        "src/ndf/",
        "src/ndf/mod.rs",
        "tests/ndf_exact.rs",
        "README.md",
    ]
    .into_iter()
    .collect();
    let exists = |p: &str| present.contains(p);
    let sections: BTreeSet<String> = ["1", "2", "2.1", "3"]
        .iter()
        .map(|s| s.to_string())
        .collect();

    let rust = "\
//! The exact method (docs/design.md §2.1; see tests/ndf_exact.rs and PERFORMANCE.md).
//! Gone: tests/no_such_test.rs, and DESIGN.md §4.
/// Sections: docs/design.md §2–§3, docs/design.md §2, §7 and docs/design.md §9.
fn f() {
    let _ = \"scenes/not-here.toml\"; // a string: not a citation
    let _ = r#\"docs/also-not-here.md\"#;
    let _ = '\"'; // src/ndf/mod.rs is fine, src/ndf/ too; src/gone/ is not
    // https://example.com/docs/remote.md, out.exr, maps/plate.exr and fuzz/pndf_query are fine.
}
";
    let got = problems("src/ndf/methods/x.rs", rust, &exists, &sections);
    let want = [
        "src/ndf/methods/x.rs:2: cites `tests/no_such_test.rs`",
        "src/ndf/methods/x.rs:2: cites `DESIGN.md`",
        "src/ndf/methods/x.rs:3: cites docs/design.md §7, which has no section 7",
        "src/ndf/methods/x.rs:3: cites docs/design.md §9, which has no section 9",
        "src/ndf/methods/x.rs:7: cites `src/gone/`",
    ];
    assert_eq!(got.len(), want.len(), "{got:#?}");
    for (g, w) in got.iter().zip(want) {
        assert!(g.starts_with(w), "{g} should start with {w}");
    }

    let markdown = "\
# Title
See [the design](design.md#3-x), [numbers](PERFORMANCE.md) and [gone](missing.md).
![img](images/nothing.png) `glints render -o out.exr --png render.png scene.toml`
Text that cites docs/design.md §3, and [a site](https://example.com/x.md).
";
    let got = problems("docs/guide.md", markdown, &exists, &sections);
    assert_eq!(got.len(), 2, "{got:#?}");
    assert!(
        got[0].starts_with("docs/guide.md:2: cites `missing.md`"),
        "{}",
        got[0]
    );
    assert!(
        got[1].starts_with("docs/guide.md:3: cites `images/nothing.png`"),
        "{}",
        got[1]
    );

    let chars = |t: &str| t.chars().collect::<Vec<char>>();
    assert_eq!(
        section_list(&chars(" §2–5, §7 and §8.1. Then")),
        ["2", "5", "7", "8.1"]
    );
    assert_eq!(section_list(&chars(", §4.5, 16 periods")), ["4.5"]);
    assert!(section_list(&chars(" has 3 parts")).is_empty());

    // Inside the design document, a bare §N is a cross-reference.
    let design = "## 1. One\nAs §2.1 says (and §5).\n### 2.1 Two\n";
    let got = problems("docs/design.md", design, &exists, &sections);
    assert_eq!(got.len(), 1, "{got:#?}");
    assert!(got[0].contains("§5"), "{}", got[0]);
    assert_eq!(
        design_sections(design),
        ["1", "2.1"].iter().map(|s| s.to_string()).collect()
    );

    // Python and shell: comments (and docstrings) only.
    let py = "\"\"\"Writes docs/gone.md.\"\"\"\nx = \"docs/fine-in-a-string.md\"  # reads tests/ndf_exact.rs\n";
    let got = problems("scripts/x.py", py, &exists, &sections);
    assert_eq!(got.len(), 1, "{got:#?}");
    assert!(
        got[0].starts_with("scripts/x.py:1: cites `docs/gone.md`"),
        "{}",
        got[0]
    );
    let sh = "cp \"docs/quoted.md\" x # see docs/gone.md\n";
    let got = problems("scripts/x.sh", sh, &exists, &sections);
    assert_eq!(got.len(), 1, "{got:#?}");
}
