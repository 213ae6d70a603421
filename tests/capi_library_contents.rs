//! `libglints.so` and `libglints.a`, as `cargo test --release` builds them next to this test,
//! hold the library and not the command line: no object of clap, plotters or their font
//! rasteriser in the archive, none of their code (symbols, debug names, panic locations) in
//! the shared object, and no `glints::cli` or `glints::bench` symbol in either. The CLI and
//! its benchmarks live with the binary (`src/bin/glints/`).

use std::path::PathBuf;

/// Crates the `glints` binary links and the library must not.
const BINARY_ONLY_CRATES: [&str; 6] = [
    "clap",
    "clap_builder",
    "clap_lex",
    "plotters",
    "plotters_bitmap",
    "ab_glyph",
];

/// The binary's module paths as both symbol manglings spell them (`_ZN6glints3cli…`,
/// `_R…6glints3cli…`).
const BINARY_MODULES: [&str; 2] = ["6glints3cli", "6glints5bench"];

/// A symbol of the C API, to tell a glints library from anything else at that path.
const C_API_SYMBOL: &str = "glints_material_eval_pndf_points";

/// `<target>/release/deps/<name>`: the libraries cargo built for this test run (the
/// uplifted copies in `<target>/release` are only refreshed by `cargo build`).
fn built(name: &str) -> Vec<u8> {
    let path: PathBuf = std::env::current_exe()
        .unwrap()
        .parent()
        .unwrap()
        .join(name);
    let bytes =
        std::fs::read(&path).unwrap_or_else(|e| panic!("{} not built: {e}", path.display()));
    assert!(
        contains(&bytes, C_API_SYMBOL.as_bytes()),
        "{} does not export the C API",
        path.display()
    );
    bytes
}

fn contains(haystack: &[u8], needle: &[u8]) -> bool {
    haystack.windows(needle.len()).any(|w| w == needle)
}

/// The member names of a System V (GNU) `ar` archive, long names resolved through the `//`
/// table; the symbol tables (`/`, `/SYM64/`) are skipped.
fn archive_members(bytes: &[u8]) -> Vec<String> {
    assert!(bytes.starts_with(b"!<arch>\n"), "not an ar archive");
    let (mut at, mut long_names, mut names) = (8, &[][..], Vec::new());
    while at + 60 <= bytes.len() {
        let header = &bytes[at..at + 60];
        assert_eq!(&header[58..60], b"`\n", "bad ar header at byte {at}");
        let field = |r: std::ops::Range<usize>| std::str::from_utf8(&header[r]).unwrap().trim_end();
        let (name, size) = (field(0..16), field(48..58).parse::<usize>().unwrap());
        let data = &bytes[at + 60..at + 60 + size];
        match name {
            "/" | "/SYM64/" => {}
            "//" => long_names = data,
            _ => {
                let name = match name.strip_prefix('/') {
                    Some(offset) => {
                        let rest = &long_names[offset.parse::<usize>().unwrap()..];
                        let end = rest.iter().position(|&b| b == b'\n').unwrap();
                        std::str::from_utf8(&rest[..end]).unwrap()
                    }
                    None => name,
                };
                names.push(name.trim_end_matches('/').to_string());
            }
        }
        at += 60 + size + size % 2;
    }
    names
}

/// The crate an object of a Rust staticlib belongs to: `<crate>-<hash>.<crate>.<cgu>.o`.
fn member_crate(member: &str) -> &str {
    member.split(['-', '.']).next().unwrap()
}

#[test]
fn the_static_library_holds_no_binary_only_crate_or_module() {
    let archive = built("libglints.a");
    let members = archive_members(&archive);
    assert!(
        members.iter().any(|m| member_crate(m) == "glints"),
        "no glints object among {} members",
        members.len()
    );
    let linked: Vec<&String> = members
        .iter()
        .filter(|m| BINARY_ONLY_CRATES.contains(&member_crate(m)))
        .collect();
    assert!(linked.is_empty(), "libglints.a links {linked:?}");
    for module in BINARY_MODULES {
        assert!(
            !contains(&archive, module.as_bytes()),
            "libglints.a has symbols of `{module}`"
        );
    }
}

#[test]
fn the_shared_library_holds_no_binary_only_code() {
    let object = built("libglints.so");
    for krate in BINARY_ONLY_CRATES {
        // `clap_builder::…` in debug names, `…/clap_builder-4.5.x/src/…` in panic locations,
        // `12clap_builder` in mangled symbols.
        for needle in [
            format!("{krate}::"),
            format!("/{krate}-"),
            format!("{}{krate}", krate.len()),
        ] {
            assert!(
                !contains(&object, needle.as_bytes()),
                "libglints.so has code of `{krate}` (`{needle}`)"
            );
        }
    }
    for module in BINARY_MODULES {
        assert!(
            !contains(&object, module.as_bytes()),
            "libglints.so has symbols of `{module}`"
        );
    }
}
