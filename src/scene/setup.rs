//! Where a scene's setup went: [`SetupTimes`], its stages in order, each of a
//! [`StageKind`], with the seconds it took (and, for a file read, its bytes).

use std::fmt;
use std::time::Instant;

/// What a setup stage made.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum StageKind {
    /// The scene file read, parsed and checked: what the other stages leave of the load.
    Scene,
    /// A mesh read from its file or built in.
    Mesh,
    /// A normal map generated or loaded.
    Map,
    /// A material's parameter tables (a rough plastic's coating) or evaluators (a glint
    /// material's).
    Material,
    /// An environment light: its map read, or its sampling distribution and peaks built.
    Environment,
    /// The other lights' sampling structures (an emitting mesh's triangle distribution).
    Lights,
    /// OpenImageIO's libraries, loaded before the scene's first image is read (once per
    /// process).
    ImageLibrary,
    /// Embree: the device, the scene's geometry and BVH.
    Embree,
}

impl StageKind {
    /// Every kind, in the order a setup's columns list them.
    pub const ALL: [StageKind; 8] = [
        StageKind::Scene,
        StageKind::ImageLibrary,
        StageKind::Mesh,
        StageKind::Map,
        StageKind::Material,
        StageKind::Environment,
        StageKind::Lights,
        StageKind::Embree,
    ];

    /// The column name (`scene file`, `OpenImageIO`, `meshes`, `maps`, `materials`,
    /// `environment`, `lights`, `Embree`).
    pub fn name(self) -> &'static str {
        match self {
            StageKind::Scene => "scene file",
            StageKind::ImageLibrary => "OpenImageIO",
            StageKind::Mesh => "meshes",
            StageKind::Map => "maps",
            StageKind::Material => "materials",
            StageKind::Environment => "environment",
            StageKind::Lights => "lights",
            StageKind::Embree => "Embree",
        }
    }
}

/// One setup stage.
#[derive(Clone, Debug, PartialEq)]
pub struct SetupStage {
    pub kind: StageKind,
    /// What was made, e.g. `map scratches 2048² (generated)`, `mesh ground.obj (7.0 kB)`.
    pub what: String,
    /// Wall-clock seconds.
    pub seconds: f64,
    /// Bytes of the file the stage read, when it read one (a mesh file).
    pub bytes: Option<u64>,
}

/// Where a scene's setup went, stage by stage in order, e.g. `map scratches 2048²
/// (generated)` 0.4 s, `material 'plate' (auto)` 0.1 s. Structures built lazily on first
/// touch (the normal index's tiles) are not here: they count in the render's time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SetupTimes(pub Vec<SetupStage>);

impl SetupTimes {
    /// Records a stage.
    pub fn push(&mut self, kind: StageKind, what: impl Into<String>, seconds: f64) {
        self.0.push(SetupStage {
            kind,
            what: what.into(),
            seconds,
            bytes: None,
        });
    }

    /// Records a stage that read a file of `bytes`.
    pub fn push_read(
        &mut self,
        kind: StageKind,
        what: impl Into<String>,
        seconds: f64,
        bytes: u64,
    ) {
        self.push(kind, what, seconds);
        if let Some(last) = self.0.last_mut() {
            last.bytes = Some(bytes);
        }
    }

    /// Runs `f`, recording its time as a stage.
    pub fn time<T>(
        &mut self,
        kind: StageKind,
        what: impl Into<String>,
        f: impl FnOnce() -> T,
    ) -> T {
        let start = Instant::now();
        let out = f();
        self.push(kind, what, start.elapsed().as_secs_f64());
        out
    }

    /// Before a scene reads the image file `path`: if the read goes through OpenImageIO,
    /// loads its libraries and records the load as a stage, instead of leaving it inside the
    /// first such image's. Nothing once they are loaded, or for an image read without them
    /// (a load that failed is reported by the read itself).
    pub fn wait_for_image_library(&mut self, path: &std::path::Path) {
        if !crate::io::oiio_loaded() && crate::io::image_needs_oiio(path) {
            self.time(
                StageKind::ImageLibrary,
                "OpenImageIO libraries loaded",
                crate::io::load_oiio,
            )
            .ok();
        }
    }

    /// Adds `seconds` to the scene-file stage (made first in the list if there is none):
    /// what a load took beyond its recorded stages.
    pub fn add_to_scene(&mut self, what: &str, seconds: f64) {
        let seconds = seconds.max(0.0);
        match self.0.iter_mut().find(|s| s.kind == StageKind::Scene) {
            Some(stage) => stage.seconds += seconds,
            None => self.0.insert(
                0,
                SetupStage {
                    kind: StageKind::Scene,
                    what: what.into(),
                    seconds,
                    bytes: None,
                },
            ),
        }
    }

    /// Records as the scene-file stage what a load that began at `start` took beyond the
    /// stages recorded so far, so the stages add up to the whole load.
    pub fn close(&mut self, what: &str, start: Instant) {
        let rest = start.elapsed().as_secs_f64() - self.total();
        self.add_to_scene(what, rest);
    }

    /// The stages' total, seconds.
    pub fn total(&self) -> f64 {
        self.0.iter().fold(0.0, |t, s| t + s.seconds)
    }

    /// The seconds of the stages of `kind`.
    pub fn of(&self, kind: StageKind) -> f64 {
        // A fold from +0: an empty `Sum` of floats is −0.
        self.0
            .iter()
            .filter(|s| s.kind == kind)
            .fold(0.0, |t, s| t + s.seconds)
    }

    /// The mesh stages' files: how many, their bytes and seconds.
    pub fn mesh_files(&self) -> (usize, u64, f64) {
        self.0
            .iter()
            .filter(|s| s.kind == StageKind::Mesh)
            .filter_map(|s| s.bytes.map(|b| (b, s.seconds)))
            .fold((0, 0, 0.0), |(n, b, t), (bytes, s)| {
                (n + 1, b + bytes, t + s)
            })
    }
}

/// `1.2 MB`, `7.0 kB`, `512 B` (decimal units).
pub fn bytes_text(bytes: u64) -> String {
    match bytes {
        b if b >= 1_000_000 => format!("{:.1} MB", b as f64 / 1e6),
        b if b >= 1_000 => format!("{:.1} kB", b as f64 / 1e3),
        b => format!("{b} B"),
    }
}

impl fmt::Display for SetupTimes {
    /// The stages in order, `what 0.41 s` each, comma-separated, except that two or more
    /// mesh stages are one entry where the first was, `11 meshes (1.6 MB) 0.05 s`
    /// (`nothing` when empty).
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.0.is_empty() {
            return write!(f, "nothing");
        }
        let meshes: Vec<&SetupStage> = self
            .0
            .iter()
            .filter(|s| s.kind == StageKind::Mesh)
            .collect();
        let mut first = true;
        let mut meshes_shown = false;
        for s in &self.0 {
            let grouped = s.kind == StageKind::Mesh && meshes.len() > 1;
            if grouped && std::mem::replace(&mut meshes_shown, true) {
                continue;
            }
            if !std::mem::replace(&mut first, false) {
                write!(f, ", ")?;
            }
            if s.kind == StageKind::Mesh && meshes.len() > 1 {
                let bytes: u64 = meshes.iter().filter_map(|s| s.bytes).sum();
                let size = if bytes > 0 {
                    format!(" ({})", bytes_text(bytes))
                } else {
                    String::new()
                };
                write!(
                    f,
                    "{} meshes{size} {:.2} s",
                    meshes.len(),
                    self.of(StageKind::Mesh)
                )?;
            } else {
                write!(f, "{} {:.2} s", s.what, s.seconds)?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stages_add_up_and_print_meshes_as_one_run() {
        let mut t = SetupTimes::default();
        assert_eq!(t.to_string(), "nothing");
        t.push_read(StageKind::Mesh, "mesh a.obj (2.0 MB)", 0.25, 2_000_000);
        t.push_read(StageKind::Mesh, "mesh b.ply (500 B)", 0.125, 500);
        t.push(StageKind::Material, "material 'm' (tables computed)", 0.5);
        t.push(StageKind::Mesh, "mesh sphere (built in)", 0.0625);
        t.add_to_scene("scene file", 0.0625);
        assert_eq!(
            t.to_string(),
            "scene file 0.06 s, 3 meshes (2.0 MB) 0.44 s, material 'm' (tables computed) 0.50 s"
        );
        assert_eq!(t.total(), 1.0);
        assert_eq!(t.of(StageKind::Mesh), 0.4375);
        assert!(t.of(StageKind::Embree).is_sign_positive() && t.of(StageKind::Embree) == 0.0);
        assert_eq!(t.mesh_files(), (2, 2_000_500, 0.375));
        t.add_to_scene("ignored: the stage exists", 0.5);
        assert_eq!(t.0[0].what, "scene file");
        assert_eq!(t.of(StageKind::Scene), 0.5625);
        assert_eq!(bytes_text(7_020), "7.0 kB");
    }
}
