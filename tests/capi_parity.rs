//! Every scene key has a C twin, or says why not: each key that `docs/scene-format.md`'s
//! examples give a glint material, the camera, the film and the integrator — and each field
//! the scene file's reader takes for a glint material (`src/scene/file/material.rs`) — has a
//! row in `docs/c-api.md`'s tables ("From a scene file to C"), and every C name a row gives
//! (a `Struct.field`, a `glints_` function, a `GLINTS_` constant) exists in
//! `include/glints.h`; a row whose C cell is "none" gives its reason. The checks are run on
//! fabricated documents too, to show they fail.

use std::collections::BTreeMap;
use std::path::Path;

/// The sections checked: the scene example's table header, and the heading of its table in
/// `docs/c-api.md`.
const SECTIONS: [(&str, &str); 4] = [
    (
        "[materials.plate]",
        "`[materials.NAME]` with `type = \"glint\"`",
    ),
    ("[camera]", "`[camera]`"),
    ("[film]", "`[film]`"),
    ("[integrator]", "`[integrator]`"),
];

/// The keys that the ```toml blocks of `scene_format` give table `section` (e.g.
/// `[materials.plate]`): every `key = ` line up to the next table header, commented-out ones
/// (`# normal_map = ...`) included, and every `key=` inside the lines' comments (`eta=[r,g,b]`).
fn example_keys(scene_format: &str, section: &str) -> Vec<String> {
    let mut keys = Vec::new();
    let mut in_toml = false;
    let mut in_section = false;
    for line in scene_format.lines() {
        let t = line.trim();
        if t.starts_with("```") {
            in_toml = t == "```toml";
            in_section = false;
            continue;
        }
        if !in_toml {
            continue;
        }
        if t.starts_with('[') {
            in_section = t.split_whitespace().next() == Some(section);
            continue;
        }
        if !in_section {
            continue;
        }
        // Every `name =` or `name=` on the line, in the value or its comment.
        let bytes = t.as_bytes();
        for (i, _) in t.match_indices('=') {
            let before = t[..i].trim_end();
            let start = before
                .rfind(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
                .map_or(0, |j| j + 1);
            let name = &before[start..];
            let is_key = !name.is_empty()
                && name.starts_with(|c: char| c.is_ascii_lowercase())
                && bytes.get(i + 1) != Some(&b'=');
            // Keys of inline tables (`procedural = { kind = ... }`) are not the section's.
            let nested = t[..i].contains('{');
            if is_key && !nested && !keys.iter().any(|k| k == name) {
                keys.push(name.to_string());
            }
        }
    }
    keys
}

/// The fields the scene file's reader takes for a glint material: the `Glint { .. }` variant
/// of `MaterialFile` in `material_rs`, with the flattened `MetalFile`'s.
fn reader_glint_keys(material_rs: &str) -> Vec<String> {
    let fields = |body: &str| -> Vec<String> {
        body.lines()
            .filter_map(|l| {
                let l = l.trim();
                let (name, _) = l.split_once(':')?;
                let name = name.trim().trim_start_matches("pub ").trim();
                let ok = !name.is_empty()
                    && !l.starts_with("//")
                    && !l.starts_with('#')
                    && name
                        .chars()
                        .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '_');
                ok.then(|| name.to_string())
            })
            .collect()
    };
    let block = |start: &str| -> &str {
        let at = material_rs
            .find(start)
            .unwrap_or_else(|| panic!("{start} in material.rs"));
        let body = &material_rs[at + start.len()..];
        // The variant ends at its `    },`, the struct at its `}`: whichever comes first.
        let end = ["\n    }", "\n}"]
            .iter()
            .filter_map(|e| body.find(e))
            .min()
            .unwrap();
        &body[..end]
    };
    let mut keys = Vec::new();
    for name in fields(block("    Glint {")) {
        if name == "metal" {
            keys.extend(fields(block("pub(super) struct MetalFile {")));
        } else {
            keys.push(name);
        }
    }
    keys.insert(0, "type".into());
    keys
}

/// A row of a table: its cells, trimmed.
fn cells(line: &str) -> Vec<String> {
    line.trim()
        .trim_matches('|')
        .split('|')
        .map(|c| c.trim().to_string())
        .collect()
}

/// The text between backticks in `cell`.
fn ticked(cell: &str) -> Vec<&str> {
    cell.split('`').skip(1).step_by(2).collect()
}

/// The rows of the table after the heading holding `heading` in `c_api`'s section "From a
/// scene file to C": per scene key of a row's first cell, that row's cells.
fn table(c_api: &str, heading: &str) -> Result<BTreeMap<String, Vec<String>>, String> {
    let section = c_api
        .split("\n## ")
        .find(|s| s.starts_with("From a scene file to C"))
        .ok_or("docs/c-api.md has no section \"From a scene file to C\"")?;
    let at = section
        .lines()
        .position(|l| l.starts_with("### ") && l.contains(heading))
        .ok_or_else(|| format!("no table headed {heading}"))?;
    let mut rows = BTreeMap::new();
    for line in section
        .lines()
        .skip(at + 1)
        .skip_while(|l| !l.starts_with('|'))
        .take_while(|l| l.starts_with('|'))
        .skip(2)
    {
        let row = cells(line);
        if row.len() != 4 {
            return Err(format!("{heading}: a row of {} cells: {line}", row.len()));
        }
        for key in ticked(&row[0]) {
            rows.insert(key.to_string(), row.clone());
        }
    }
    Ok(rows)
}

/// The fields of `typedef struct NAME { ... } NAME;` in `header`.
fn struct_fields(header: &str, name: &str) -> Option<Vec<String>> {
    let start = header.find(&format!("typedef struct {name} {{"))?;
    let body = &header[start..start + header[start..].find(&format!("}} {name};"))?];
    Some(
        body.lines()
            .skip(1)
            .map(str::trim)
            .filter(|l| l.ends_with(';') && !l.starts_with('*') && !l.starts_with("/*"))
            .filter_map(|l| {
                let decl = l.trim_end_matches(';');
                let decl = decl.split('[').next()?;
                decl.split_whitespace()
                    .last()
                    .map(|f| f.trim_start_matches('*').to_string())
            })
            .collect(),
    )
}

/// Whether the C name `name` exists in `header`: a `Struct.field`, a function, a constant.
fn declared(header: &str, name: &str) -> Result<(), String> {
    if let Some((ty, field)) = name.split_once('.') {
        let fields = struct_fields(header, ty).ok_or_else(|| format!("no struct {ty}"))?;
        return match fields.iter().any(|f| f == field) {
            true => Ok(()),
            false => Err(format!(
                "struct {ty} has no field {field} (fields: {fields:?})"
            )),
        };
    }
    let found = if name.starts_with("glints_") {
        header.contains(&format!(" {name}("))
    } else {
        header.contains(&format!("{name} ")) || header.contains(&format!("{name},"))
    };
    found
        .then_some(())
        .ok_or_else(|| format!("{name} is not declared"))
}

/// Whether `name` reads as a C name the header must declare.
fn is_c_name(name: &str) -> bool {
    let ident = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    match name.split_once('.') {
        Some((ty, field)) => ty.starts_with("Glints") && ident(ty) && ident(field),
        None => (name.starts_with("glints_") || name.starts_with("GLINTS_")) && ident(name),
    }
}

/// What is wrong: a key of `keys` without a row in `rows`, a row naming no C twin without a
/// reason, or a C name the header does not declare.
fn check_rows(
    section: &str,
    keys: &[String],
    rows: &BTreeMap<String, Vec<String>>,
    header: &str,
) -> Vec<String> {
    let mut problems = Vec::new();
    for key in keys {
        let Some(row) = rows.get(key) else {
            problems.push(format!("{section} {key}: no row in docs/c-api.md"));
            continue;
        };
        let (c, notes) = (&row[1], &row[3]);
        let names: Vec<&str> = ticked(c).into_iter().filter(|n| is_c_name(n)).collect();
        if c.starts_with("none") {
            if notes.is_empty() || notes == "—" {
                problems.push(format!("{section} {key}: no C twin and no reason given"));
            }
        } else if names.is_empty() {
            problems.push(format!(
                "{section} {key}: the C cell {c:?} names no C field or call"
            ));
        }
        for name in names {
            if let Err(e) = declared(header, name) {
                problems.push(format!("{section} {key}: {e} in include/glints.h"));
            }
        }
    }
    problems
}

/// Every problem of the documents: each section's example keys (and, for glint materials,
/// the reader's fields) checked against its table and the header.
fn problems(scene_format: &str, material_rs: &str, c_api: &str, header: &str) -> Vec<String> {
    let mut problems = Vec::new();
    for (section, heading) in SECTIONS {
        let mut keys = example_keys(scene_format, section);
        if keys.is_empty() {
            problems.push(format!(
                "{section}: docs/scene-format.md's examples give no keys"
            ));
        }
        if section == "[materials.plate]" {
            for key in reader_glint_keys(material_rs) {
                if !keys.contains(&key) {
                    problems.push(format!(
                        "{section} {key}: the reader takes it but the example does not show it"
                    ));
                    keys.push(key);
                }
            }
        }
        match table(c_api, heading) {
            Ok(rows) => problems.extend(check_rows(section, &keys, &rows, header)),
            Err(e) => problems.push(e),
        }
    }
    problems
}

fn read(path: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join(path))
        .unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// The real documents: no problem.
#[test]
fn every_documented_scene_key_has_a_c_twin() {
    let scene_format = read("docs/scene-format.md");
    let material_rs = read("src/scene/file/material.rs");
    let glint = example_keys(&scene_format, "[materials.plate]");
    for key in [
        "metal",
        "eta",
        "k",
        "procedural",
        "normal_map",
        "uv_transform",
        "prefilter",
        "half_vector",
        "base",
    ] {
        assert!(
            glint.iter().any(|k| k == key),
            "{key} not parsed: {glint:?}"
        );
    }
    assert!(
        !glint.iter().any(|k| k == "kind" || k == "seed"),
        "inline-table keys: {glint:?}"
    );
    assert_eq!(
        example_keys(&scene_format, "[camera]"),
        [
            "position",
            "look_at",
            "up",
            "fov",
            "aperture",
            "focus_distance"
        ]
    );
    assert_eq!(
        example_keys(&scene_format, "[integrator]"),
        ["type", "max_depth"]
    );
    let reader = reader_glint_keys(&material_rs);
    assert!(
        reader.len() >= 20 && reader.iter().any(|k| k == "eta"),
        "{reader:?}"
    );
    let found = problems(
        &scene_format,
        &material_rs,
        &read("docs/c-api.md"),
        &read("include/glints.h"),
    );
    assert!(found.is_empty(), "{}", found.join("\n"));
}

/// The checks fail where they should: a key the tables lack, a key the example lacks but
/// the reader takes, a C name the header lacks, a missing reason, a missing table.
#[test]
fn the_checks_fail_on_fabricated_documents() {
    let material_rs = "enum MaterialFile {\n    Glint {\n        #[serde(flatten)]\n        metal: MetalFile,\n        \
                       /// Doc: not a field.\n        sigma_r: f64,\n        sparkle: bool,\n    },\n}\n\
                       pub(super) struct MetalFile {\n    metal: Option<String>,\n}\n";
    let scene_format = "```toml\n[camera]\nposition = [0, 1, 2]   # where=there\n\
                        [film]\nwidth = 8\n[integrator]\ntype = \"path\"\n\
                        [materials.plate]\ntype = \"glint\"\nmetal = \"gold\"\n\
                        procedural = { kind = \"bumps\", seed = 1 }\n# sigma_r = 0.1\n\
                        glitter = 2\n```\n";
    let header = "typedef struct GlintsMaterialDesc {\n    /**\n     * Doc.\n     */\n    \
                  double sigma_r;\n    double uv[2][3];\n} GlintsMaterialDesc;\n\
                  GlintsError glints_scene_set_camera(void);\n#define GLINTS_X 1\n";
    let c_api = "# C\n\n## From a scene file to C\n\n\
                 ### `[materials.NAME]` with `type = \"glint\"`\n\n\
                 | scene key | C | flag | notes |\n| --- | --- | --- | --- |\n\
                 | `type` | `glints_scene_set_camera` | — | |\n\
                 | `metal` | `GlintsMaterialDesc.fresnel` | — | |\n\
                 | `sigma_r` | `GlintsMaterialDesc.sigma_r` | — | |\n\
                 | `glitter` | none | — | |\n\
                 | `sparkle` | a flag, somewhere | — | why |\n\
                 | `procedural` | none | — | the host generates its own |\n\n\
                 ### `[camera]`\n\n| scene key | C | flag | notes |\n| --- | --- | --- | --- |\n\
                 | `position`, `where` | `glints_scene_set_camera`, `GLINTS_X` | — | |\n\n\
                 ### `[film]`\n\n| a | b | c | d |\n| --- | --- | --- | --- |\n\
                 | `width` | `GlintsRenderSettings.width` | — | |\n\n## Rules\n";
    let found = problems(scene_format, material_rs, c_api, header);
    let expect = [
        "[materials.plate] metal: struct GlintsMaterialDesc has no field fresnel",
        "[materials.plate] glitter: no C twin and no reason given",
        "[materials.plate] sparkle: the reader takes it but the example does not show it",
        "[materials.plate] sparkle: the C cell \"a flag, somewhere\" names no C field or call",
        "[film] width: no struct GlintsRenderSettings",
        "no table headed `[integrator]`",
    ];
    for e in expect {
        assert!(
            found.iter().any(|p| p.starts_with(e)),
            "{e:?} not among {found:#?}"
        );
    }
    assert_eq!(found.len(), expect.len(), "{found:#?}");
    // The commented-out key, the comment's key and the inline table's are read as they should be.
    assert_eq!(
        example_keys(scene_format, "[materials.plate]"),
        ["type", "metal", "procedural", "sigma_r", "glitter"]
    );
    assert_eq!(
        example_keys(scene_format, "[camera]"),
        ["position", "where"]
    );
    assert_eq!(
        reader_glint_keys(material_rs),
        ["type", "metal", "sigma_r", "sparkle"]
    );
    assert_eq!(
        struct_fields(header, "GlintsMaterialDesc").unwrap(),
        ["sigma_r", "uv"]
    );

    // A row the real table lacks: removing the prefilter row is caught.
    let real = read("docs/c-api.md");
    let without: String = real
        .lines()
        .filter(|l| !l.starts_with("| `prefilter` |"))
        .map(|l| format!("{l}\n"))
        .collect();
    let found = problems(
        &read("docs/scene-format.md"),
        &read("src/scene/file/material.rs"),
        &without,
        &read("include/glints.h"),
    );
    assert_eq!(
        found,
        ["[materials.plate] prefilter: no row in docs/c-api.md"]
    );
}
