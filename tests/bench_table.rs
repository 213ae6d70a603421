//! `glints bench --quick --csv F` as docs/PERFORMANCE.md shows it: the P-NDF table (every
//! method on the four 128² maps, errors against the converged Monte Carlo reference) on
//! stdout, the same rows in the CSV, and errors that tell the methods apart. Speeds are
//! printed, never asserted.

use std::process::Command;

/// The fields of one CSV line (RFC 4180: quoted fields, quotes doubled).
fn csv_fields(line: &str) -> Vec<String> {
    let (mut fields, mut field, mut quoted, mut chars) =
        (Vec::new(), String::new(), false, line.chars().peekable());
    while let Some(c) = chars.next() {
        match (c, quoted) {
            ('"', true) if chars.peek() == Some(&'"') => {
                field.push('"');
                chars.next();
            }
            ('"', _) => quoted = !quoted,
            (',', false) => fields.push(std::mem::take(&mut field)),
            _ => field.push(c),
        }
    }
    fields.push(field);
    fields
}

#[test]
fn quick_bench_prints_every_method_and_writes_the_same_rows_as_csv() {
    let dir = tempfile::tempdir().unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_glints"))
        .current_dir(dir.path())
        .args(["bench", "--quick", "--csv", "t.csv", "--cache", "cache"])
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{stderr}");
    let table: Vec<Vec<String>> = String::from_utf8_lossy(&o.stdout)
        .lines()
        .skip(2)
        .filter(|l| l.starts_with('|'))
        .map(|l| {
            l.trim_matches('|')
                .split('|')
                .map(|f| f.trim().to_string())
                .collect()
        })
        .collect();
    let csv_text = std::fs::read_to_string(dir.path().join("t.csv")).unwrap();
    let mut lines = csv_text.lines();
    assert_eq!(
        lines.next(),
        Some(
            "map,method,param,queries,secs_per_query,err_mean,err_max,memory_bytes,\
             smooth_fraction,setup_secs,capped"
        )
    );
    let csv: Vec<Vec<String>> = lines.map(csv_fields).collect();
    assert_eq!(table.len(), csv.len());
    let maps = ["scratches 128", "brushed 128", "bumps 128", "flakes 128"];
    for (t, c) in table.iter().zip(&csv) {
        assert_eq!(c.len(), 11, "{c:?}");
        assert_eq!(t[..3], c[..3], "table and CSV rows differ");
        assert!(maps.contains(&c[0].as_str()), "{c:?}");
        let queries: u64 = c[3].parse().unwrap();
        let secs: f64 = c[4].parse().unwrap();
        let (mean, max): (f64, f64) = (c[5].parse().unwrap(), c[6].parse().unwrap());
        assert!(queries > 0 && secs > 0.0 && secs.is_finite(), "{c:?}");
        assert!(mean.is_finite() && mean >= 0.0 && max >= mean, "{c:?}");
    }
    let row = |map: &str, method: &str, param: &str| -> (f64, f64) {
        let r = csv
            .iter()
            .find(|r| r[0] == map && r[1] == method && r[2] == param)
            .unwrap_or_else(|| panic!("no row {map} {method} {param}"));
        (r[5].parse().unwrap(), r[6].parse().unwrap())
    };
    for map in maps {
        // Measured on this map set: exact ≤ 6.1e-3, auto ≤ 6.0e-3, yan14 ≤ 1.6e-2, the
        // 1e5-sample reference 2.0e-2–4.3e-2 (its noise against the 1e7-sample one), smooth
        // ≥ 0.7.
        assert!(row(map, "exact", "κ=5").1 < 0.01, "{map}");
        assert!(row(map, "auto", "tol=0.01").1 < 0.02, "{map}");
        assert!(row(map, "yan14", "κ=5").1 < 0.03, "{map}");
        assert!(row(map, "lod", "θ=0.001").1 < 0.03, "{map}");
        let reference = row(map, "reference", "N=100000").1;
        assert!((0.005..0.1).contains(&reference), "{map}: {reference}");
        assert!(row(map, "smooth", "-").1 > 0.3, "{map}");
        row(map, "yan16", "rate=4");
        for param in ["σr=0", "σr=0 θ=0.004", "G_r 5×5"] {
            row(map, "wu25", param);
        }
    }
}

#[test]
fn peers_table_does_not_combine_with_quick() {
    // `--peers` itself runs for about 20 minutes (docs/PERFORMANCE.md); its rows are the
    // yan16 and wu25 rows above at 512² and 2048².
    let o = Command::new(env!("CARGO_BIN_EXE_glints"))
        .args(["bench", "--peers", "--quick"])
        .output()
        .unwrap();
    assert!(!o.status.success());
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(
        stderr.contains("--peers") && stderr.contains("--quick"),
        "{stderr}"
    );
}
