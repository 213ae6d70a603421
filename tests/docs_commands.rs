//! Every command block (```` ```sh ````) of README.md and docs/*.md, checked so that a
//! stale line fails the suite.
//!
//! What is checked, per logical line (continuations joined, comments dropped):
//! - every block is valid shell (`bash -n`);
//! - a concrete `glints …` line (also `cargo run --release -- …` and
//!   `./target/release/glints …`) is parsed by the real binary with `--help` appended: the
//!   subcommand, every flag and every typed value must parse (clap stops at `--help`
//!   before running anything, so no image is rendered and the check is fast);
//! - a synopsis line (`[OPTIONAL]`, `a|b` alternatives, `...`, `$VAR`) has every flag it
//!   names in that subcommand's `--help`, and each `a|b|c` alternative after a flag parses;
//! - every repository path a line names (`scripts/…`, `scenes/…`, `c_examples/…`) exists.
//!
//! Commands that need root, the network or a nightly toolchain (setup, install, fuzzing,
//! `cc … $(pkg-config …)`) are checked for shell syntax and named paths only. The README's
//! opening block must be exactly the two commands that build and render the demo and run
//! the suite, and the README must name every file of `c_examples/`.

use std::path::PathBuf;
use std::process::Command;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn documents() -> Vec<PathBuf> {
    let mut docs = vec![root().join("README.md")];
    let mut more: Vec<PathBuf> = std::fs::read_dir(root().join("docs"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "md"))
        .collect();
    more.sort();
    docs.extend(more);
    docs.push(root().join("CHANGELOG.md"));
    docs.retain(|p| p.exists());
    docs
}

/// The ```` ```sh ```` blocks of a Markdown text, each as (first line number, text).
fn sh_blocks(text: &str) -> Vec<(usize, String)> {
    let mut blocks = Vec::new();
    let mut current: Option<(usize, String)> = None;
    for (i, line) in text.lines().enumerate() {
        let trimmed = line.trim_start();
        match &mut current {
            None if trimmed.starts_with("```sh") => current = Some((i + 2, String::new())),
            Some(_) if trimmed.starts_with("```") => blocks.push(current.take().unwrap()),
            Some((_, body)) => {
                body.push_str(line);
                body.push('\n');
            }
            None => {}
        }
    }
    blocks
}

/// Logical lines: `\`-continuations joined, `# comments` dropped.
fn logical_lines(block: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut acc = String::new();
    for line in block.lines() {
        let line = strip_comment(line);
        if let Some(head) = line.trim_end().strip_suffix('\\') {
            acc.push_str(head);
            acc.push(' ');
            continue;
        }
        acc.push_str(&line);
        // A synopsis continues on lines indented under the command.
        if !acc.trim().is_empty() {
            out.push(acc.trim().to_string());
        }
        acc.clear();
    }
    // Synopsis continuation lines (indented, starting with `[` or `-`) belong to the line
    // above.
    let mut merged: Vec<String> = Vec::new();
    for l in out {
        if l.starts_with('[') && !merged.is_empty() {
            let last = merged.last_mut().unwrap();
            last.push(' ');
            last.push_str(&l);
        } else {
            merged.push(l);
        }
    }
    merged
}

/// A line without its `# comment` (a `#` at the start or after whitespace, outside quotes).
fn strip_comment(line: &str) -> String {
    let (mut quote, mut prev_space) = (None, true);
    for (i, c) in line.char_indices() {
        match (quote, c) {
            (None, '"' | '\'') => quote = Some(c),
            (Some(q), _) if c == q => quote = None,
            (None, '#') if prev_space => return line[..i].to_string(),
            _ => {}
        }
        prev_space = c.is_whitespace();
    }
    line.to_string()
}

/// Shell-like words (quotes removed, no expansion).
fn words(line: &str) -> Vec<String> {
    let (mut out, mut cur, mut quote, mut any) = (Vec::new(), String::new(), None, false);
    for c in line.chars() {
        match (quote, c) {
            (None, '"' | '\'') => {
                quote = Some(c);
                any = true;
            }
            (Some(q), _) if c == q => quote = None,
            (None, c) if c.is_whitespace() => {
                if any {
                    out.push(std::mem::take(&mut cur));
                    any = false;
                }
            }
            (_, c) => {
                cur.push(c);
                any = true;
            }
        }
    }
    if any {
        out.push(cur);
    }
    out
}

/// The `glints` invocations of a line: the words after `glints` (or `cargo run --release
/// --`) up to `&&`, `;` or `done`.
fn glints_invocations(line: &str) -> Vec<Vec<String>> {
    let w = words(line);
    let mut out = Vec::new();
    let mut i = 0;
    while i < w.len() {
        let start = if w[i] == "glints" || w[i].ends_with("/glints") {
            Some(i + 1)
        } else if w[i..].starts_with(&[
            "cargo".into(),
            "run".into(),
            "--release".into(),
            "--".into(),
        ]) {
            Some(i + 4)
        } else {
            None
        };
        if let Some(s) = start {
            let end = (s..w.len())
                .find(|&j| matches!(w[j].as_str(), "&&" | ";" | "done" | "||"))
                .unwrap_or(w.len());
            out.push(w[s..end].to_vec());
            i = end;
        } else {
            i += 1;
        }
    }
    out
}

fn is_synopsis(args: &[String]) -> bool {
    args.iter().any(|a| {
        a.contains('[')
            || a.contains("...")
            || a.contains('$')
            || (a.contains('|') && !a.contains('/'))
    }) || args.iter().skip(1).any(|a| {
        !a.starts_with('-') && a.chars().any(|c| c.is_ascii_uppercase()) && !a.contains('.')
    })
}

fn glints(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_glints"))
        .args(args)
        .output()
        .unwrap()
}

fn help(sub: &[&str]) -> String {
    let out = glints(&[sub, &["--help"]].concat());
    assert!(out.status.success(), "glints {sub:?} --help failed");
    String::from_utf8(out.stdout).unwrap()
}

/// The subcommand an invocation names (`farm slurm` for `glints farm slurm …`) and its
/// `--help`: words are taken while the help lists them as commands.
fn subcommand_help(args: &[String]) -> (Vec<&str>, String) {
    let mut path = vec![args[0].as_str()];
    let mut text = help(&path);
    while let Some(next) = args.get(path.len()) {
        let listed = text.split_once("Commands:").is_some_and(|(_, cmds)| {
            cmds.lines()
                .any(|l| l.split_whitespace().next() == Some(next))
        });
        if !listed {
            break;
        }
        path.push(next);
        text = help(&path);
    }
    (path, text)
}

/// Checks one invocation; returns a description of what is wrong, if anything.
fn check_invocation(args: &[String]) -> Result<(), String> {
    let Some(sub) = args.first() else {
        return Err("no subcommand".into());
    };
    if sub == "info" && args.len() == 1 {
        let out = glints(&["info"]);
        return out
            .status
            .success()
            .then_some(())
            .ok_or("glints info failed".into());
    }
    if !is_synopsis(args) {
        let mut a: Vec<&str> = args.iter().map(String::as_str).collect();
        // Before a `--`, after which every word goes to the command as it is.
        let end = a.iter().position(|w| *w == "--").unwrap_or(a.len());
        a.insert(end, "--help");
        let out = glints(&a);
        return if out.status.success() {
            Ok(())
        } else {
            Err(String::from_utf8_lossy(&out.stderr).into_owned())
        };
    }
    let (path, text) = subcommand_help(args);
    let sub = path.join(" ");
    let flags: Vec<String> = args
        .iter()
        // Words after `--` are the flags of the command it runs.
        .take_while(|a| *a != "--" && *a != "[--")
        .flat_map(|a| a.split(['[', ']', '|']))
        .filter(|t| t.starts_with('-') && t.len() > 1)
        .map(|t| t.split('=').next().unwrap().to_string())
        .collect();
    for f in &flags {
        let long = f.starts_with("--");
        let known = text.lines().any(|l| {
            l.trim_start()
                .split([',', ' '])
                .any(|t| t == f || (long && t.starts_with(&format!("{f}="))))
        });
        if !known {
            return Err(format!("`glints {sub}` has no flag {f}"));
        }
    }
    // `--flag a|b|c`: every alternative parses.
    for pair in args.windows(2) {
        let (flag, value) = (
            pair[0].trim_start_matches('['),
            pair[1].trim_end_matches(']'),
        );
        if flag.starts_with("--") && value.contains('|') && !value.starts_with('-') {
            for alt in value.split('|') {
                let out = glints(&[&path[..], &[flag, alt, "--help"]].concat());
                if !out.status.success() {
                    return Err(format!("`glints {sub} {flag} {alt}` does not parse"));
                }
            }
        }
    }
    Ok(())
}

/// Repository paths a line names must exist.
fn check_paths(line: &str) -> Result<(), String> {
    for w in words(line) {
        let w = w.trim_end_matches([',', ')', ';']);
        if ["scripts/", "scenes/", "c_examples/"]
            .iter()
            .any(|p| w.starts_with(p))
            && !root().join(w).exists()
        {
            return Err(format!("{w} does not exist"));
        }
    }
    Ok(())
}

#[test]
fn every_command_block_in_the_documents_is_current() {
    let mut failures = Vec::new();
    let mut checked = 0;
    for doc in documents() {
        let name = doc.strip_prefix(root()).unwrap().display().to_string();
        let text = std::fs::read_to_string(&doc).unwrap();
        for (line_no, block) in sh_blocks(&text) {
            let syntax = Command::new("bash")
                .args(["-n", "-c", &block])
                .output()
                .unwrap();
            if !syntax.status.success() {
                failures.push(format!(
                    "{name}:{line_no}: not valid shell: {}",
                    String::from_utf8_lossy(&syntax.stderr)
                ));
            }
            for line in logical_lines(&block) {
                if let Err(e) = check_paths(&line) {
                    failures.push(format!("{name}:{line_no}: {e}\n  {line}"));
                }
                for inv in glints_invocations(&line) {
                    checked += 1;
                    if let Err(e) = check_invocation(&inv) {
                        failures.push(format!("{name}:{line_no}: {e}\n  {line}"));
                    }
                }
            }
        }
    }
    assert!(
        failures.is_empty(),
        "stale command lines:\n{}",
        failures.join("\n")
    );
    // README, PERFORMANCE, mitsuba-import, render-farm: dozens of invocations.
    assert!(checked >= 20, "only {checked} glints invocations found");
}

/// The checker itself: a stale flag, subcommand, value or path is caught.
#[test]
fn the_checker_catches_stale_lines() {
    let inv = |l: &str| glints_invocations(l).into_iter().next().unwrap();
    assert!(check_invocation(&inv("glints render --width 8 --height 6")).is_ok());
    assert!(check_invocation(&inv("glints render --no-such-flag 3")).is_err());
    assert!(check_invocation(&inv("glints rendr --width 8")).is_err());
    assert!(check_invocation(&inv("glints render --tonemap sepia")).is_err());
    assert!(check_invocation(&inv("glints render [--widht W]")).is_err());
    assert!(check_invocation(&inv("glints render [--tonemap clamp|sepia]")).is_err());
    assert!(check_invocation(&inv("cargo run --release -- render --spp 2")).is_ok());
    assert!(check_invocation(&inv("glints farm slurm s.toml --tiles 2 -- --spp 4")).is_ok());
    assert!(check_invocation(&inv("glints farm slurm s.toml --tilez 2")).is_err());
    assert!(check_invocation(&inv("glints farm slurm SCENE [--tiles N] [-- FLAGS]")).is_ok());
    assert!(check_invocation(&inv("glints farm slurm SCENE [--tilez N]")).is_err());
    assert!(check_paths("glints bench --scene scenes/no-such.toml").is_err());
    assert!(check_paths("glints bench --scene scenes/seed-plate.toml").is_ok());
    assert_eq!(
        logical_lines("glints ndf m.exr \\\n  --res 8 # comment\n"),
        vec!["glints ndf m.exr    --res 8".to_string()]
    );
}

/// The README opens with the two commands of a fresh machine — build and render the demo,
/// run the whole suite — and names every file of `c_examples/`.
#[test]
fn readme_opens_with_two_commands_and_names_every_c_example() {
    let readme = std::fs::read_to_string(root().join("README.md")).unwrap();
    let (_, first) = &sh_blocks(&readme)[0];
    let lines = logical_lines(first);
    assert_eq!(
        lines,
        vec![
            "scripts/setup.sh && cargo run --release -- render".to_string(),
            "scripts/setup.sh && cargo test --release".to_string()
        ]
    );
    let first_block_at = readme.find("```sh").unwrap();
    assert!(
        readme[..first_block_at].lines().count() <= 2,
        "the commands come first"
    );
    let mut missing = Vec::new();
    for e in std::fs::read_dir(root().join("c_examples")).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().into_owned();
        if !readme.contains(&format!("`{name}`")) {
            missing.push(name);
        }
    }
    assert!(missing.is_empty(), "README does not name {missing:?}");
}
