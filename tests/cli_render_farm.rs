//! Render farms: `--crop`, `--tiles`/`--tile-index`, `glints stitch` and
//! `--frames` of an `[animation]`, through the `glints` binary as docs/render-farm.md shows;
//! crops, tiles and frames bit-identical to the whole render. Also the PNG previews'
//! `--exposure` and `--tonemap` (the EXR unchanged by them).

mod farm_support;

use farm_support::{plate_scene, PLATE_ANIMATION};
use glints::io::{read_exr_rgb_window, Tonemap};
use std::path::Path;
use std::process::{Command, Output};

fn write_scene(dir: &Path, spp: u32, extra: &str) {
    let text = plate_scene(20, 14, spp) + extra;
    std::fs::write(dir.join("s.toml"), text).unwrap();
}

fn glints(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_glints"))
        .current_dir(dir)
        .args(args)
        .output()
        .expect("run glints")
}

fn ok(dir: &Path, args: &[&str]) {
    let o = glints(dir, args);
    assert!(
        o.status.success(),
        "{args:?}: {}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn fails(dir: &Path, args: &[&str]) -> String {
    let o = glints(dir, args);
    assert!(!o.status.success(), "{args:?} succeeded");
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// An EXR's data window `(x0, y0, w, h)`, display size and RGB bit patterns.
type Bits = ((usize, usize, usize, usize), (usize, usize), Vec<u32>);

/// [`Bits`] of the EXR at `path`.
fn bits(path: &Path) -> Bits {
    let img = read_exr_rgb_window(path).unwrap();
    let w = img.window;
    (
        (w.x0, w.y0, img.width, img.height),
        (w.display_width, w.display_height),
        img.rgb.iter().map(|v| v.to_bits()).collect(),
    )
}

/// Pixels `x0..x1` of rows `y0..y1` of a `width`-wide interleaved RGB image.
fn window_of(
    full: &[u32],
    width: usize,
    (x0, y0, x1, y1): (usize, usize, usize, usize),
) -> Vec<u32> {
    (y0..y1)
        .flat_map(|y| full[3 * (y * width + x0)..3 * (y * width + x1)].to_vec())
        .collect()
}

#[test]
fn crops_and_tiles_are_bit_identical_to_the_whole_render_and_stitch_back() {
    for spp in [1, 4] {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        write_scene(d, spp, "");
        ok(d, &["render", "s.toml", "-q", "-o", "full.exr"]);
        let (win, display, full) = bits(&d.join("full.exr"));
        assert_eq!((win, display), ((0, 0, 20, 14), (20, 14)));
        assert!(
            full.iter().any(|&b| f32::from_bits(b) > 0.0),
            "black render"
        );

        ok(
            d,
            &[
                "render", "s.toml", "-q", "--crop", "3,2,11,9", "-o", "crop.exr",
            ],
        );
        let (win, display, crop) = bits(&d.join("crop.exr"));
        assert_eq!((win, display), ((3, 2, 8, 7), (20, 14)), "spp {spp}");
        assert_eq!(crop, window_of(&full, 20, (3, 2, 11, 9)), "spp {spp}");
        // The crop's PNG shows the crop.
        let png = glints::io::read_image(&d.join("crop.png")).unwrap();
        assert_eq!((png.width, png.height), (8, 7));

        // Three bands of rows 0..4, 4..9, 9..14, stitched back in any order.
        let mut parts = Vec::new();
        for i in 0..3 {
            let name = format!("tile{i}.exr");
            ok(
                d,
                &[
                    "render",
                    "s.toml",
                    "-q",
                    "--tiles",
                    "3",
                    "--tile-index",
                    &i.to_string(),
                    "-o",
                    &name,
                ],
            );
            let (win, display, px) = bits(&d.join(&name));
            let (y0, y1) = [(0, 4), (4, 9), (9, 14)][i];
            assert_eq!((win, display), ((0, y0, 20, y1 - y0), (20, 14)));
            assert_eq!(px, window_of(&full, 20, (0, y0, 20, y1)));
            parts.push(name);
        }
        ok(d, &["stitch", "whole.exr", &parts[2], &parts[0], &parts[1]]);
        assert_eq!(bits(&d.join("whole.exr")).2, full, "spp {spp}");
        // The stitched file is the whole render's, byte for byte.
        assert_eq!(
            std::fs::read(d.join("whole.exr")).unwrap(),
            std::fs::read(d.join("full.exr")).unwrap()
        );

        // Crops of any shape stitch too: the crop plus the rest of the film.
        for (name, c) in [
            ("a.exr", "0,0,20,2"),
            ("b.exr", "0,2,3,9"),
            ("c.exr", "11,2,20,9"),
            ("e.exr", "0,9,20,14"),
        ] {
            ok(d, &["render", "s.toml", "-q", "--crop", c, "-o", name]);
        }
        ok(
            d,
            &[
                "stitch",
                "mosaic.exr",
                "a.exr",
                "b.exr",
                "crop.exr",
                "c.exr",
                "e.exr",
            ],
        );
        assert_eq!(bits(&d.join("mosaic.exr")).2, full);
        if spp == 1 {
            // Negative controls: a missing part, an overlap, another image's part.
            let e = fails(
                d,
                &["stitch", "bad.exr", "a.exr", "b.exr", "c.exr", "e.exr"],
            );
            assert!(e.contains("in no input") && e.contains("(3, 2)"), "{e}");
            let e = fails(
                d,
                &[
                    "stitch",
                    "bad.exr",
                    "tile0.exr",
                    "crop.exr",
                    "tile1.exr",
                    "tile2.exr",
                ],
            );
            assert!(e.contains("overlap"), "{e}");
            ok(
                d,
                &[
                    "render",
                    "s.toml",
                    "-q",
                    "--width",
                    "10",
                    "--height",
                    "7",
                    "--crop",
                    "0,0,2,2",
                    "-o",
                    "small.exr",
                ],
            );
            let e = fails(d, &["stitch", "bad.exr", "tile0.exr", "small.exr"]);
            assert!(e.contains("display window") && e.contains("10×7"), "{e}");
            assert!(!d.join("bad.exr").exists());
        }
    }
}

#[test]
fn bad_crops_and_tiles_are_refused_naming_the_flag() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, 1, "");
    let e = fails(d, &["render", "s.toml", "-q", "--crop", "0,0,21,5"]);
    assert!(e.contains("--crop") && e.contains("20×14"), "{e}");
    let e = fails(d, &["render", "s.toml", "-q", "--crop", "5,0,5,5"]);
    assert!(e.contains("--crop"), "{e}");
    let e = fails(d, &["render", "s.toml", "-q", "--crop", "1,2,3"]);
    assert!(e.contains("--crop") && e.contains("X0,Y0,X1,Y1"), "{e}");
    let e = fails(
        d,
        &[
            "render",
            "s.toml",
            "-q",
            "--tiles",
            "15",
            "--tile-index",
            "0",
        ],
    );
    assert!(e.contains("--tiles"), "{e}");
    let e = fails(
        d,
        &[
            "render",
            "s.toml",
            "-q",
            "--tiles",
            "3",
            "--tile-index",
            "3",
        ],
    );
    assert!(e.contains("--tile-index"), "{e}");
    let e = fails(d, &["render", "s.toml", "-q", "--tiles", "3"]);
    assert!(e.contains("--tile-index"), "{e}");
    let e = fails(
        d,
        &[
            "render",
            "s.toml",
            "-q",
            "--crop",
            "0,0,2,2",
            "--compare-smooth",
        ],
    );
    assert!(e.contains("--compare-smooth"), "{e}");
    assert!(!d.join("render.exr").exists());
}

#[test]
fn frames_are_deterministic_and_follow_the_keys() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, 2, PLATE_ANIMATION);
    std::fs::create_dir(d.join("seq")).unwrap();
    ok(
        d,
        &[
            "render",
            "s.toml",
            "-q",
            "--frames",
            "0..5",
            "-o",
            "seq/shot.exr",
        ],
    );
    for k in 0..5 {
        assert!(
            d.join(format!("seq/shot.{k:04}.png")).exists(),
            "frame {k} PNG"
        );
    }
    // Frame 2 alone, and as a one-frame range, equals frame 2 of the sequence.
    ok(
        d,
        &["render", "s.toml", "-q", "--frames", "2", "-o", "one.exr"],
    );
    ok(
        d,
        &[
            "render",
            "s.toml",
            "-q",
            "--frames",
            "2..3",
            "-o",
            "f.%04d.exr",
        ],
    );
    let frame2 = bits(&d.join("seq/shot.0002.exr")).2;
    assert_eq!(bits(&d.join("one.0002.exr")).2, frame2);
    assert_eq!(bits(&d.join("f.0002.exr")).2, frame2);
    // Frame 0 is the scene as written (its keys repeat it); later frames move.
    ok(d, &["render", "s.toml", "-q", "-o", "still.exr"]);
    write_scene(d, 2, "");
    ok(d, &["render", "s.toml", "-q", "-o", "static.exr"]);
    let frame0 = bits(&d.join("seq/shot.0000.exr")).2;
    assert_eq!(bits(&d.join("static.exr")).2, frame0);
    assert_eq!(bits(&d.join("still.exr")).2, frame0);
    assert_ne!(frame2, frame0);
    assert_ne!(bits(&d.join("seq/shot.0004.exr")).2, frame2);
    // A crop of a frame is that frame's pixels.
    write_scene(d, 2, PLATE_ANIMATION);
    ok(
        d,
        &[
            "render", "s.toml", "-q", "--frames", "3", "--crop", "4,4,9,8", "-o", "c.exr",
        ],
    );
    let full3 = bits(&d.join("seq/shot.0003.exr")).2;
    assert_eq!(
        bits(&d.join("c.0003.exr")).2,
        window_of(&full3, 20, (4, 4, 9, 8))
    );

    // Inclusive ranges; tiles of one frame stitched back to that frame.
    ok(
        d,
        &[
            "render", "s.toml", "-q", "--frames", "3..=4", "-o", "inc.exr",
        ],
    );
    assert_eq!(bits(&d.join("inc.0003.exr")).2, full3);
    assert!(d.join("inc.0004.exr").exists() && !d.join("inc.0005.exr").exists());
    for i in ["0", "1"] {
        let name = format!("shot_tile{i}.exr");
        ok(
            d,
            &[
                "render",
                "s.toml",
                "-q",
                "--frames",
                "3",
                "--tiles",
                "2",
                "--tile-index",
                i,
                "-o",
                &name,
            ],
        );
    }
    ok(
        d,
        &[
            "stitch",
            "shot.0003.exr",
            "shot_tile0.0003.exr",
            "shot_tile1.0003.exr",
        ],
    );
    assert_eq!(bits(&d.join("shot.0003.exr")).2, full3);

    let e = fails(d, &["render", "s.toml", "-q", "--frames", "3..9"]);
    assert!(e.contains("--frames") && e.contains("5 frames"), "{e}");
    let e = fails(d, &["render", "s.toml", "-q", "--frames", "3..3"]);
    assert!(e.contains("--frames"), "{e}");
    write_scene(d, 2, "");
    let e = fails(d, &["render", "s.toml", "-q", "--frames", "0..2"]);
    assert!(e.contains("[animation]"), "{e}");
}

#[test]
fn bad_animation_tables_are_refused_with_their_line() {
    let dir = tempfile::tempdir().unwrap();
    let cases = [
        ("[animation]\nframes = 0\n", "frames must be in"),
        ("[animation]\nframes = 3\n[[animation.keys]]\nframe = 3\ncamera_position = [0, 1, 3]\n", "not below frames"),
        ("[animation]\nframes = 3\n[[animation.keys]]\nframe = 0\nlight = 5\nlight_position = [0, 1, 3]\n", "no lights[5]"),
        ("[animation]\nframes = 3\n[[animation.keys]]\nframe = 0\nlight = 0\n", "light_position"),
        ("[animation]\nframes = 3\n[[animation.keys]]\nframe = 1\ncamera_look_at = [0, 0, 0]\n[[animation.keys]]\nframe = 1\ncamera_look_at = [0, 1, 0]\n", "already sets"),
        ("[animation]\nframes = 3\nspeed = 2\n", "speed"),
    ];
    for (extra, want) in cases {
        let text = plate_scene(20, 14, 1) + extra;
        let err = glints::scene::file::parse(&text, dir.path()).err().unwrap();
        assert!(err.contains(want), "{extra}: {err}");
        assert!(
            err.split(':')
                .next()
                .unwrap()
                .trim()
                .parse::<usize>()
                .is_ok(),
            "no line: {err}"
        );
    }
}

#[test]
fn exposure_and_tonemap_change_the_png_only() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // A diffuse plane lit head-on: the centre pixel is bright enough to clip.
    write_scene(d, 1, "");
    ok(d, &["render", "s.toml", "-q", "-o", "plain.exr"]);
    let plain_exr = std::fs::read(d.join("plain.exr")).unwrap();
    let plain_png = std::fs::read(d.join("plain.png")).unwrap();
    // The defaults, spelled out, give the same bytes.
    ok(
        d,
        &[
            "render",
            "s.toml",
            "-q",
            "-o",
            "dflt.exr",
            "--exposure",
            "0",
            "--tonemap",
            "clamp",
        ],
    );
    assert_eq!(std::fs::read(d.join("dflt.png")).unwrap(), plain_png);
    let linear = read_exr_rgb_window(&d.join("plain.exr")).unwrap().rgb;
    let srgb8 = |v: f32| (glints::io::output::linear_to_srgb(v) * 255.0).round() as u8;
    for (name, ev, tonemap) in [
        ("aces", "1.5", Tonemap::Aces),
        ("reinhard", "-1", Tonemap::Reinhard),
        ("bright", "2", Tonemap::Clamp),
    ] {
        let exr = format!("{name}.exr");
        ok(
            d,
            &[
                "render",
                "s.toml",
                "-q",
                "-o",
                &exr,
                "--exposure",
                ev,
                "--tonemap",
                name_of(tonemap),
            ],
        );
        assert_eq!(
            std::fs::read(d.join(&exr)).unwrap(),
            plain_exr,
            "{name}: the EXR stays linear"
        );
        let png = glints::io::read_image(&d.join(format!("{name}.png"))).unwrap();
        let scale = 2f32.powf(ev.parse().unwrap());
        let mut tested = 0;
        for (k, &v) in linear.iter().enumerate() {
            let x = v * scale;
            let want = match tonemap {
                // Narkowicz 2015.
                Tonemap::Aces => {
                    ((x * (2.51 * x + 0.03)) / (x * (2.43 * x + 0.59) + 0.14)).clamp(0.0, 1.0)
                }
                Tonemap::Reinhard => x / (1.0 + x),
                Tonemap::Clamp => x.clamp(0.0, 1.0),
            };
            let got = (png.pixels[k] * 255.0).round() as u8;
            assert!(
                got.abs_diff(srgb8(want)) <= 1,
                "{name} value {k}: {got} vs {}",
                srgb8(want)
            );
            tested += usize::from(x > 1.0);
        }
        assert!(
            tested > 0 || name == "reinhard",
            "{name}: no value above 1 was tested"
        );
    }
    let e = fails(d, &["render", "s.toml", "-q", "--tonemap", "filmic"]);
    assert!(e.contains("--tonemap") && e.contains("aces"), "{e}");
    let e = fails(d, &["render", "s.toml", "-q", "--exposure", "100"]);
    assert!(e.contains("--exposure"), "{e}");
}

fn name_of(t: Tonemap) -> &'static str {
    match t {
        Tonemap::Clamp => "clamp",
        Tonemap::Aces => "aces",
        Tonemap::Reinhard => "reinhard",
    }
}
