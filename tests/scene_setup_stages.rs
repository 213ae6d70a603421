//! A scene's setup stages (docs/PERFORMANCE.md, "Setup"): `scenes/mitsuba/still-life.xml`
//! loaded as `glints render` loads it lists the scene file first, then every mesh with its
//! file's size, every rough plastic's coating tables (computed for each of the three
//! parameter sets, shared by the other three plastics, and shared by all six on a second
//! load), the glint material's map and evaluators and the environment map's read and
//! sampling structures, the stages adding up to the load (its images are EXRs, read without
//! OpenImageIO). The coating tables are cached per process, so this binary's first load of
//! it is the only one that computes them. A scene with a PNG map lists OpenImageIO's load
//! as a stage of its own, before the map's.

use glints::import::{load_any, LoadOptions};
use glints::scene::{SetupTimes, StageKind};
use std::path::Path;

fn load(path: &Path) -> SetupTimes {
    let start = std::time::Instant::now();
    let setup = load_any(path, &LoadOptions::default()).unwrap().scene.setup;
    let wall = start.elapsed().as_secs_f64();
    // The stages add up to the whole load (what they leave is the scene-file stage).
    assert!(
        (setup.total() - wall).abs() < 0.01,
        "{} vs {wall}",
        setup.total()
    );
    assert!(setup
        .0
        .iter()
        .all(|s| s.seconds >= 0.0 && s.seconds.is_finite()));
    setup
}

fn whats(setup: &SetupTimes, kind: StageKind) -> Vec<&str> {
    let of_kind = setup.0.iter().filter(|s| s.kind == kind);
    of_kind.map(|s| s.what.as_str()).collect()
}

#[test]
fn still_life_lists_every_setup_stage() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/mitsuba");
    let path = dir.join("still-life.xml");
    let setup = load(&path);
    assert_eq!(setup.0[0].kind, StageKind::Scene);
    assert_eq!(setup.0[0].what, "scene file (XML)");
    assert_eq!(whats(&setup, StageKind::Scene).len(), 1);
    // Its images are EXRs the `exr` crate reads: OpenImageIO's libraries are not loaded.
    assert!(whats(&setup, StageKind::ImageLibrary).is_empty());

    // Eleven meshes, each with its file's bytes.
    let meshes: Vec<_> = setup
        .0
        .iter()
        .filter(|s| s.kind == StageKind::Mesh)
        .collect();
    assert_eq!(meshes.len(), 11);
    for m in &meshes {
        let file = m
            .what
            .strip_prefix("mesh ")
            .unwrap()
            .split(' ')
            .next()
            .unwrap();
        let bytes = std::fs::metadata(dir.join(file)).unwrap().len();
        assert_eq!(m.bytes, Some(bytes), "{}", m.what);
    }
    let (files, bytes, _) = setup.mesh_files();
    assert_eq!(files, 11);
    assert_eq!(bytes, meshes.iter().map(|m| m.bytes.unwrap()).sum::<u64>());
    assert!(setup.to_string().contains("11 meshes (1.3 MB)"), "{setup}");

    // Six rough plastics in three parameter sets: three computations, three shared.
    let plastics: Vec<&str> = whats(&setup, StageKind::Material)
        .into_iter()
        .filter(|w| w.contains("roughplastic"))
        .collect();
    assert_eq!(plastics.len(), 6, "{plastics:?}");
    let computed = plastics
        .iter()
        .filter(|w| w.ends_with("(coating tables computed)"));
    assert_eq!(computed.count(), 3, "{plastics:?}");
    let shared = plastics
        .iter()
        .filter(|w| w.ends_with("(coating tables shared)"));
    assert_eq!(shared.count(), 3, "{plastics:?}");
    assert!(
        whats(&setup, StageKind::Material).contains(&"material 'gold' (auto)"),
        "{setup}"
    );
    assert_eq!(
        whats(&setup, StageKind::Map).len(),
        1,
        "one map file, loaded once"
    );
    assert_eq!(
        whats(&setup, StageKind::Environment),
        [
            "environment map envmap-objs/sky.exr 256×128 (read)",
            "environment map envmap-objs/sky.exr 256×128: sampling distribution and peaks",
        ]
    );

    // Loaded again in this process: every plastic's tables are shared.
    let again = load(&path);
    let plastics = whats(&again, StageKind::Material);
    let plastics = plastics.iter().filter(|w| w.contains("roughplastic"));
    assert!(plastics.clone().count() == 6 && plastics.clone().all(|w| w.ends_with("shared)")));
    // The image library, once loaded, is not waited for again.
    assert!(whats(&again, StageKind::ImageLibrary).is_empty());
}

#[test]
fn a_png_map_loads_the_image_library_as_a_stage_of_its_own() {
    let dir = tempfile::tempdir().unwrap();
    let file = std::fs::File::create(dir.path().join("tilt.png")).unwrap();
    let mut png = png::Encoder::new(std::io::BufWriter::new(file), 4, 4);
    png.set_color(png::ColorType::Rgb);
    let mut writer = png.write_header().unwrap();
    writer
        .write_image_data(&[140u8, 128, 254].repeat(16))
        .unwrap();
    writer.finish().unwrap();
    let scene = dir.path().join("scene.toml");
    std::fs::write(
        &scene,
        "[camera]\nposition = [0.0, 1.5, 2.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 40\n\
         [film]\nwidth = 4\nheight = 4\n\
         [materials.plate]\ntype = \"glint\"\nmetal = \"aluminium\"\n\
         normal_map = \"tilt.png\"\nsigma_r = 0.02\n\
         [[objects]]\nmesh = \"plane\"\nmaterial = \"plate\"\n\
         [[lights]]\ntype = \"point\"\nposition = [0.0, 2.0, -2.0]\nintensity = 30\n",
    )
    .unwrap();
    let setup = load(&scene);
    assert_eq!(
        whats(&setup, StageKind::ImageLibrary),
        ["OpenImageIO libraries loaded"]
    );
    let stages: Vec<_> = setup.0.iter().map(|s| s.kind).collect();
    let library = stages.iter().position(|&k| k == StageKind::ImageLibrary);
    let map = stages.iter().position(|&k| k == StageKind::Map);
    assert!(library < map && map.is_some(), "{setup}");
}
