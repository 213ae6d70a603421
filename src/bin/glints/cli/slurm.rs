//! `glints farm slurm SCENE`: a render submitted to Slurm as a job array of tiles and/or
//! frames, each task one `glints render`, and a job stitching each frame's tiles that runs
//! only once every tile task succeeded. Parts that exist are complete (outputs are written
//! atomically), so a re-run submits only the missing ones.

use super::farm::{frame_pieces, output_path, parse_frames, tile_band, FrameRange};
use super::render::{frame_list, peak_memory_mb, prepare_scene, RenderArgs, MAX_THREADS};
use clap::parser::ValueSource;
use clap::{Args, CommandFactory, FromArgMatches, Parser};
use glints::io::{check_writable, write_text};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Duration;

/// Most tasks (tiles × frames) of one submission.
pub const MAX_TASKS: usize = 10_000;

/// Least memory per render task when it is estimated, MB.
pub const MIN_TASK_MEMORY_MB: u64 = 512;

/// How often `--wait` asks Slurm whether the jobs are still queued or running.
const POLL_INTERVAL: Duration = Duration::from_millis(500);

/// `glints farm slurm SCENE [-o OUT.exr] [--tiles N] [--frames A..B] ... [-- RENDER_FLAGS]`
#[derive(Args, Debug, Clone)]
pub struct SlurmArgs {
    /// Scene file (TOML or Mitsuba XML); every node reads it at the same absolute path.
    pub scene: PathBuf,
    /// The final EXR (with `--frames`, one per frame named as `glints render --frames`
    /// names them). Tiles, scripts and logs go in `OUT.slurm/` beside it.
    #[arg(short, long, default_value = "render.exr")]
    pub output: PathBuf,
    /// Render each frame as N horizontal bands of rows, one task each, then stitch them.
    #[arg(long, value_name = "N")]
    pub tiles: Option<usize>,
    /// Frames A..B (B excluded), A..=B or K of the scene's `[animation]`, one task each (or
    /// one per tile with `--tiles`).
    #[arg(long, value_name = "A..B", value_parser = parse_frames)]
    pub frames: Option<FrameRange>,
    /// CPUs per task (sbatch `--cpus-per-task`), which the task's `glints render --threads`
    /// uses.
    #[arg(long, value_name = "T", default_value_t = 4)]
    pub threads: usize,
    /// Memory per render task in MB (sbatch `--mem`); default: twice the peak memory of
    /// loading the scene here, at least 512.
    #[arg(long, value_name = "MB")]
    pub memory: Option<u64>,
    /// The `glints` binary the tasks run (default: this one; give the nodes' path when it
    /// differs).
    #[arg(long, value_name = "PATH")]
    pub glints: Option<PathBuf>,
    /// An sbatch option for every job, as one word (repeatable):
    /// `--sbatch-option=--partition=render`.
    #[arg(long, value_name = "OPTION", allow_hyphen_values = true)]
    pub sbatch_option: Vec<String>,
    /// Print the sbatch command lines and batch scripts instead of submitting.
    #[arg(long)]
    pub dry_run: bool,
    /// After submitting, wait until the jobs have ended; fail naming each task that left no
    /// output and its log.
    #[arg(long, conflicts_with = "dry_run")]
    pub wait: bool,
    /// `glints render` flags for every task, after `--` (`-- --spp 64 --method exact`); not
    /// the ones the farm sets (`-o`, `--png`, `--tiles`, `--tile-index`, `--frames`,
    /// `--crop`, `--threads`, `--compare-smooth`).
    #[arg(last = true, value_name = "RENDER_FLAGS", allow_hyphen_values = true)]
    pub render_flags: Vec<String>,
}

/// `glints render`'s command line, to check the flags after `--`.
#[derive(Parser)]
#[command(name = "glints render")]
struct RenderCommandLine {
    #[command(flatten)]
    render: RenderArgs,
}

/// The `glints render` flags a farm task sets itself.
const FARM_SET_FLAGS: [(&str, &str); 8] = [
    ("output", "-o"),
    ("png", "--png"),
    ("tiles", "--tiles"),
    ("tile_index", "--tile-index"),
    ("frames", "--frames"),
    ("crop", "--crop"),
    ("threads", "--threads"),
    ("compare_smooth", "--compare-smooth"),
];

/// One render task: a tile of a frame, a tile of the still image or a whole frame.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Part {
    frame: Option<u32>,
    tile: Option<usize>,
}

impl std::fmt::Display for Part {
    fn fmt(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
        match (self.tile, self.frame) {
            (Some(t), Some(k)) => write!(f, "tile {t} of frame {k}"),
            (Some(t), None) => write!(f, "tile {t}"),
            (None, Some(k)) => write!(f, "frame {k}"),
            (None, None) => write!(f, "the image"),
        }
    }
}

/// A render laid out as Slurm jobs: the render array (task `i` is [`Farm::part`]`(i)`) and,
/// with tiles, the stitch job (an array over the frames when there are frames).
struct Farm {
    glints: String,
    scene: String,
    /// The scene file's size and modification time, so that a re-run after an edit does not
    /// reuse parts of the old scene.
    scene_stamp: String,
    render_flags: Vec<String>,
    output: PathBuf,
    dir: PathBuf,
    tiles: Option<usize>,
    frames: Option<FrameRange>,
    threads: usize,
    memory_mb: u64,
    stitch_memory_mb: u64,
    sbatch_options: Vec<String>,
    cwd: String,
}

impl Farm {
    fn tile_count(&self) -> usize {
        self.tiles.unwrap_or(1)
    }

    fn frame_count(&self) -> usize {
        frame_count(self.frames)
    }

    fn task_count(&self) -> usize {
        self.tile_count() * self.frame_count()
    }

    /// Render task `i`: frame `first + i / tiles`, tile `i % tiles`.
    fn part(&self, i: usize) -> Part {
        let n = self.tile_count();
        Part {
            frame: self.frames.map(|f| f.start + (i / n) as u32),
            tile: self.tiles.map(|_| i % n),
        }
    }

    /// Where `part`'s EXR goes: `parts/tileI.exr` (with the frame number) with tiles, the
    /// final frame without.
    fn part_exr(&self, part: Part) -> PathBuf {
        let base = match part.tile {
            Some(t) => self.dir.join("parts").join(format!("tile{t}.exr")),
            None => self.output.clone(),
        };
        output_path(&base, part.frame)
    }

    /// The final EXR of `frame` (the stitched one with tiles).
    fn final_exr(&self, frame: Option<u32>) -> PathBuf {
        output_path(&self.output, frame)
    }

    /// Whether `part` still has to be rendered: its EXR or PNG is missing and, with tiles,
    /// its frame is not stitched yet.
    fn part_needed(&self, part: Part) -> bool {
        let exr = self.part_exr(part);
        let done = exr.is_file() && exr.with_extension("png").is_file();
        !done && (part.tile.is_none() || !self.final_exr(part.frame).is_file())
    }

    /// The frames (as stitch task indices, frame − first) whose stitched EXR is missing.
    fn stitches_needed(&self) -> Vec<usize> {
        if self.tiles.is_none() {
            return Vec::new();
        }
        (0..self.frame_count())
            .filter(|&k| {
                let frame = self.frames.map(|f| f.start + k as u32);
                !self.final_exr(frame).is_file()
            })
            .collect()
    }

    fn render_script_path(&self) -> PathBuf {
        self.dir.join("render.sh")
    }

    fn stitch_script_path(&self) -> PathBuf {
        self.dir.join("stitch.sh")
    }

    fn logs(&self) -> PathBuf {
        self.dir.join("logs")
    }

    /// The log of render task `i` of job `job`.
    fn render_log(&self, job: &str, i: usize) -> PathBuf {
        self.logs().join(format!("render-{job}_{i}.log"))
    }

    /// The log of stitch job `job` (task `i` with frames).
    fn stitch_log(&self, job: &str, i: usize) -> PathBuf {
        match self.frames {
            Some(_) => self.logs().join(format!("stitch-{job}_{i}.log")),
            None => self.logs().join(format!("stitch-{job}.log")),
        }
    }

    /// `#SBATCH` lines shared by both jobs, then the job's own.
    fn header(&self, name: &str, log: &str, cpus: usize, memory_mb: u64) -> String {
        let mut s = String::from("#!/bin/bash\n");
        let logs = text(&self.logs());
        for option in [
            format!("--job-name=glints-{name}"),
            format!("--output={logs}/{log}"),
            format!("--cpus-per-task={cpus}"),
            format!("--mem={memory_mb}M"),
            format!("--chdir={}", self.cwd),
        ]
        .iter()
        .chain(&self.sbatch_options)
        {
            s += &format!("#SBATCH {option}\n");
        }
        s
    }

    /// The render array's batch script: task `$SLURM_ARRAY_TASK_ID` renders its part with
    /// `glints render`.
    fn render_script(&self) -> String {
        let mut s = self.header("render", "render-%A_%a.log", self.threads, self.memory_mb);
        s += &format!(
            "# Task I renders {} of {}.\n# scene file: {}\nset -eu\n",
            match (self.tiles, self.frames) {
                (Some(n), Some(f)) => format!(
                    "frame {} + I / {n}, tile I % {n} (bands of rows, 0 at the top)",
                    f.start
                ),
                (Some(n), None) => format!("tile I of {n} (bands of rows, 0 at the top)"),
                (None, Some(f)) => format!("frame {} + I", f.start),
                (None, None) => "the image".into(),
            },
            self.scene,
            self.scene_stamp
        );
        let mut command = format!("exec {} render {}", quote(&self.glints), quote(&self.scene));
        for flag in &self.render_flags {
            command += &format!(" {}", quote(flag));
        }
        match (self.frames, self.tiles) {
            (Some(f), Some(n)) => {
                s += &format!("frame=$(({} + SLURM_ARRAY_TASK_ID / {n}))\n", f.start)
            }
            (Some(f), None) => s += &format!("frame=$(({} + SLURM_ARRAY_TASK_ID))\n", f.start),
            (None, _) => {}
        }
        if self.frames.is_some() {
            command += " --frames \"$frame\"";
        }
        let output = match self.tiles {
            Some(n) => {
                s += &format!("tile=$((SLURM_ARRAY_TASK_ID % {n}))\n");
                command += &format!(" --tiles {n} --tile-index \"$tile\"");
                format!(
                    "{}\"$tile\".exr",
                    quote(&text(&self.dir.join("parts").join("tile")))
                )
            }
            None => quote(&text(&self.output)),
        };
        s + &command + " --threads \"$SLURM_CPUS_PER_TASK\" -o " + &output + "\n"
    }

    /// The stitch job's batch script: `glints stitch` of the frame's tiles (the frame of
    /// `$SLURM_ARRAY_TASK_ID` with frames).
    fn stitch_script(&self) -> String {
        let log = match self.frames {
            Some(_) => "stitch-%A_%a.log",
            None => "stitch-%j.log",
        };
        let mut s = self.header("stitch", log, 1, self.stitch_memory_mb);
        s += "set -eu\n";
        let parts = quote(&text(&self.dir.join("parts").join("tile")));
        let n = self.tile_count();
        let output = match self.frames {
            Some(f) => {
                s += &format!(
                    "printf -v frame %04d $(({} + SLURM_ARRAY_TASK_ID))\n",
                    f.start
                );
                s += &format!(
                    "parts=()\nfor ((tile = 0; tile < {n}; tile++)); do \
                     parts+=({parts}\"$tile\".\"$frame\".exr); done\n"
                );
                frame_pieces(&self.output)
                    .iter()
                    .map(|p| quote(p))
                    .collect::<Vec<_>>()
                    .join("\"$frame\"")
            }
            None => {
                s += &format!(
                    "parts=()\nfor ((tile = 0; tile < {n}; tile++)); do \
                     parts+=({parts}\"$tile\".exr); done\n"
                );
                quote(&text(&self.output))
            }
        };
        s + &format!(
            "exec {} stitch {output} \"${{parts[@]}}\"\n",
            quote(&self.glints)
        )
    }

    /// Why a render task left no output: its newest log (job `job`'s, or the newest of any
    /// job when `job` is `None`) and the log's last line.
    fn render_failure(&self, i: usize, job: Option<&str>) -> Option<String> {
        let log = match job {
            Some(job) => self.render_log(job, i),
            None => newest_log(&self.logs(), &format!("_{i}.log"))?,
        };
        Some(log_excerpt(&log))
    }
}

/// Frames a render has: those of `frames`, or the one still image.
fn frame_count(frames: Option<FrameRange>) -> usize {
    frames.map_or(1, |f| (f.end - f.start) as usize)
}

/// `OUT.slurm` beside the output `OUT.exr` (`f.%04d.exr` → `f.slurm`): the scripts, parts and
/// logs.
fn farm_dir(output: &Path) -> PathBuf {
    let stem = output
        .file_stem()
        .map_or(String::new(), |s| s.to_string_lossy().replace("%04d", ""));
    output.with_file_name(format!("{}.slurm", stem.trim_matches('.')))
}

/// A path as text (the scripts need UTF-8 paths; [`check_utf8`] checked them).
fn text(path: &Path) -> String {
    path.to_string_lossy().into_owned()
}

fn check_utf8(path: &Path, what: &str) -> Result<(), String> {
    match path.to_str() {
        Some(_) => Ok(()),
        None => Err(format!(
            "{what} {} is not UTF-8; batch scripts name it as text",
            path.display()
        )),
    }
}

/// `s` as one single-quoted shell word.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// Array indices as sbatch `--array` takes them: runs as `A-B`, joined by commas.
fn array_spec(indices: &[usize]) -> String {
    let mut runs: Vec<(usize, usize)> = Vec::new();
    for &i in indices {
        match runs.last_mut() {
            Some((_, end)) if *end + 1 == i => *end = i,
            _ => runs.push((i, i)),
        }
    }
    runs.iter()
        .map(|&(a, b)| {
            if a == b {
                a.to_string()
            } else {
                format!("{a}-{b}")
            }
        })
        .collect::<Vec<_>>()
        .join(",")
}

/// The newest `render-JOB<suffix>` log in `logs` (highest job id).
fn newest_log(logs: &Path, suffix: &str) -> Option<PathBuf> {
    std::fs::read_dir(logs)
        .ok()?
        .filter_map(|e| {
            let name = e.ok()?.file_name().into_string().ok()?;
            let job: u64 = name
                .strip_prefix("render-")?
                .strip_suffix(suffix)?
                .parse()
                .ok()?;
            Some((job, logs.join(name)))
        })
        .max_by_key(|(job, _)| *job)
        .map(|(_, path)| path)
}

/// `LOG: its last line`, or `LOG (missing)` when the task never started.
fn log_excerpt(log: &Path) -> String {
    match std::fs::read_to_string(log) {
        Ok(t) => match t.lines().rev().find(|l| !l.trim().is_empty()) {
            Some(last) => format!("{}: {}", log.display(), last.trim()),
            None => format!("{} (empty)", log.display()),
        },
        Err(_) => format!("{} (missing: the task did not start)", log.display()),
    }
}

/// Slurm's job id in `sbatch --parsable`'s output (`ID` or `ID;CLUSTER`).
fn parse_job_id(stdout: &str) -> Option<String> {
    let id = stdout.trim().split(';').next()?.trim();
    (!id.is_empty() && id.bytes().all(|b| b.is_ascii_digit())).then(|| id.to_string())
}

/// Runs a Slurm command; its stdout, or an error naming it and what it printed.
fn slurm(program: &str, args: &[String]) -> Result<String, String> {
    let out = Command::new(program).args(args).output().map_err(|e| {
        if e.kind() == std::io::ErrorKind::NotFound {
            format!(
                "{program} not found on PATH: glints farm slurm submits with Slurm's client \
                 commands (sbatch, squeue); install them, or add --dry-run to print the \
                 batch scripts"
            )
        } else {
            format!("cannot run {program}: {e}")
        }
    })?;
    if !out.status.success() {
        return Err(format!(
            "{program} {} failed ({}): {}",
            args.join(" "),
            out.status,
            String::from_utf8_lossy(&out.stderr).trim()
        ));
    }
    Ok(String::from_utf8_lossy(&out.stdout).into_owned())
}

/// Submits a batch script; its job id.
fn sbatch(options: &[String], script: &Path) -> Result<String, String> {
    let mut args = vec!["--parsable".to_string()];
    args.extend_from_slice(options);
    args.push(text(script));
    let out = slurm("sbatch", &args)?;
    parse_job_id(&out).ok_or_else(|| format!("sbatch printed no job id: {out:?}"))
}

/// Waits until none of `jobs` is pending or running.
fn wait_for(jobs: &[String]) -> Result<(), String> {
    let args = [
        "-h".into(),
        "-o".into(),
        "%i".into(),
        "-j".into(),
        jobs.join(","),
    ];
    loop {
        match slurm("squeue", &args) {
            Ok(out) if out.trim().is_empty() => return Ok(()),
            Ok(_) => {}
            // Jobs ended long enough ago are forgotten: squeue calls their ids invalid.
            Err(e) if e.contains("Invalid job id") => return Ok(()),
            Err(e) => return Err(e),
        }
        std::thread::sleep(POLL_INTERVAL);
    }
}

/// The script lines that decide which pixels a part holds: all but the `#SBATCH` options,
/// which change where and how fast a task runs, not what it renders.
fn render_identity(script: &str) -> Vec<&str> {
    script
        .lines()
        .filter(|l| !l.starts_with("#SBATCH"))
        .collect()
}

/// The farm of `args`, checked as far as it can be before submitting: the scene loads, the
/// render flags parse, `--tiles` and `--frames` fit the film and the animation.
fn plan(args: &SlurmArgs) -> Result<Farm, String> {
    if args.tiles.is_none() && args.frames.is_none() {
        return Err("give --tiles N, --frames A..B or both: the parts of the job array".into());
    }
    if args.threads == 0 || args.threads > MAX_THREADS {
        return Err(format!(
            "--threads must be in 1..={MAX_THREADS} (CPUs per task), got {}",
            args.threads
        ));
    }
    if args.memory == Some(0) {
        return Err("--memory must be at least 1 MB per task".into());
    }
    let scene = std::fs::canonicalize(&args.scene)
        .map_err(|e| format!("scene {}: {e}", args.scene.display()))?;
    check_utf8(&scene, "the scene path")?;
    let mut words = vec!["glints render".to_string(), text(&scene)];
    words.extend(args.render_flags.iter().cloned());
    let matches = RenderCommandLine::command()
        .try_get_matches_from(&words)
        .map_err(|e| {
            let message = e.render().to_string();
            let first = message.lines().next().unwrap_or_default();
            format!(
                "the render flags after --: {}",
                first.trim_start_matches("error: ")
            )
        })?;
    for (id, flag) in FARM_SET_FLAGS {
        if matches.value_source(id) == Some(ValueSource::CommandLine) {
            return Err(format!(
                "the render flags after -- set {flag}, which glints farm slurm sets for \
                 each task"
            ));
        }
    }
    let render = RenderCommandLine::from_arg_matches(&matches)
        .map_err(|e| e.to_string())?
        .render;
    let prepared = prepare_scene(&render)?;
    frame_list(args.frames, prepared.animation.as_ref())?;
    if let Some(n) = args.tiles {
        tile_band(n, 0, prepared.width, prepared.height)?;
    }
    let tasks = args
        .tiles
        .unwrap_or(1)
        .saturating_mul(frame_count(args.frames));
    if tasks > MAX_TASKS {
        return Err(format!(
            "--tiles × --frames makes {tasks} tasks; at most {MAX_TASKS} per submission"
        ));
    }
    let memory_mb = match args.memory {
        Some(mb) => mb,
        None => {
            let loaded = peak_memory_mb().unwrap_or(0.0);
            ((2.0 * loaded).ceil() as u64).max(MIN_TASK_MEMORY_MB)
        }
    };
    // The stitch holds the whole image and the part being read: ~40 bytes a pixel.
    let stitch_memory_mb = 256 + (prepared.width * prepared.height * 40 / 1_000_000) as u64;
    let cwd = std::env::current_dir().map_err(|e| format!("current directory: {e}"))?;
    let output = cwd.join(&args.output);
    check_utf8(&output, "-o")?;
    check_utf8(&cwd, "the current directory")?;
    let output_dir = output.parent().unwrap_or(Path::new("/"));
    if !output_dir.is_dir() {
        return Err(format!(
            "-o {}: the directory {} does not exist",
            args.output.display(),
            output_dir.display()
        ));
    }
    let glints = match &args.glints {
        Some(p) => cwd.join(p),
        None => std::env::current_exe().map_err(|e| format!("this glints binary: {e}"))?,
    };
    check_utf8(&glints, "--glints")?;
    if !glints.is_file() {
        return Err(format!("--glints {}: no such file", glints.display()));
    }
    let meta = std::fs::metadata(&scene).map_err(|e| format!("{}: {e}", scene.display()))?;
    let modified = meta
        .modified()
        .ok()
        .and_then(|t| t.duration_since(std::time::UNIX_EPOCH).ok())
        .map_or(0, |d| d.as_secs());
    Ok(Farm {
        glints: text(&glints),
        scene: text(&scene),
        scene_stamp: format!("{} bytes, modified at {modified} s", meta.len()),
        render_flags: args.render_flags.clone(),
        dir: farm_dir(&output),
        output,
        tiles: args.tiles,
        frames: args.frames,
        threads: args.threads,
        memory_mb,
        stitch_memory_mb,
        sbatch_options: args.sbatch_option.clone(),
        cwd: text(&cwd),
    })
}

/// Plans the farm, then prints (`--dry-run`) or submits the render array for the missing
/// parts and the stitch job for the missing frames, printing the job ids; with `--wait`,
/// waits for them and fails naming every task that left no output.
pub fn run_slurm(args: &SlurmArgs) -> Result<(), String> {
    let farm = plan(args)?;
    let renders: Vec<usize> = (0..farm.task_count())
        .filter(|&i| farm.part_needed(farm.part(i)))
        .collect();
    let stitches = farm.stitches_needed();
    for &i in &renders {
        if let Some(why) = farm.render_failure(i, None) {
            eprintln!(
                "glints: {} (task {i}) has no output yet; last attempt: {why}",
                farm.part(i)
            );
        }
    }
    if renders.is_empty() && stitches.is_empty() {
        println!(
            "nothing to submit: every output of {} exists",
            farm.output.display()
        );
        return Ok(());
    }
    let render_options = vec![format!("--array={}", array_spec(&renders))];
    let mut stitch_options = Vec::new();
    if farm.frames.is_some() {
        stitch_options.push(format!("--array={}", array_spec(&stitches)));
    }
    let render_script = farm.render_script();
    let stitch_script = farm.stitch_script();
    if args.dry_run {
        if !renders.is_empty() {
            println!(
                "# sbatch --parsable {} {}\n{render_script}",
                render_options.join(" "),
                farm.render_script_path().display()
            );
        }
        if !stitches.is_empty() {
            let mut options = stitch_options.clone();
            if !renders.is_empty() {
                options.push("--dependency=afterok:<render job>".into());
                options.push("--kill-on-invalid-dep=yes".into());
            }
            println!(
                "# sbatch --parsable {} {}\n{stitch_script}",
                options.join(" "),
                farm.stitch_script_path().display()
            );
        }
        return Ok(());
    }

    // Before writing anything: Slurm's commands are there.
    slurm("sbatch", &["--version".into()])?;
    if args.wait {
        slurm("squeue", &["--version".into()])?;
    }
    for dir in [farm.dir.join("parts"), farm.logs()] {
        std::fs::create_dir_all(&dir).map_err(|e| format!("{}: {e}", dir.display()))?;
    }
    check_writable(&farm.output).map_err(|e| e.to_string())?;
    if let Ok(old) = std::fs::read_to_string(farm.render_script_path()) {
        if render_identity(&old) != render_identity(&render_script) {
            return Err(format!(
                "{} holds the parts of another render (its render.sh names another scene \
                 file, scene version or flags); remove the directory to render anew",
                farm.dir.display()
            ));
        }
    }
    write_text(&farm.render_script_path(), &render_script).map_err(|e| e.to_string())?;
    write_text(&farm.stitch_script_path(), &stitch_script).map_err(|e| e.to_string())?;

    let mut jobs = Vec::new();
    let render_job = if renders.is_empty() {
        None
    } else {
        let id = sbatch(&render_options, &farm.render_script_path())?;
        println!(
            "render job {id}: {} task(s) [{}], logs {}",
            renders.len(),
            array_spec(&renders),
            farm.logs()
                .join(format!("render-{id}_<task>.log"))
                .display()
        );
        jobs.push(id.clone());
        Some(id)
    };
    let stitch_job = if stitches.is_empty() {
        None
    } else {
        if let Some(id) = &render_job {
            stitch_options.push(format!("--dependency=afterok:{id}"));
            // A failed render task cancels the stitch instead of leaving it pending forever.
            stitch_options.push("--kill-on-invalid-dep=yes".into());
        }
        let id = sbatch(&stitch_options, &farm.stitch_script_path())?;
        println!(
            "stitch job {id}{}: {} -> {}",
            render_job
                .as_ref()
                .map_or(String::new(), |r| format!(" (after render job {r})")),
            match farm.frames {
                Some(f) => {
                    let frames: Vec<usize> =
                        stitches.iter().map(|k| f.start as usize + k).collect();
                    format!("{} frame(s) [{}]", frames.len(), array_spec(&frames))
                }
                None => "the tiles".into(),
            },
            farm.output.display()
        );
        jobs.push(id.clone());
        Some(id)
    };
    if !args.wait {
        return Ok(());
    }

    wait_for(&jobs)?;
    let mut failures = Vec::new();
    if let Some(job) = &render_job {
        for &i in &renders {
            if farm.part_needed(farm.part(i)) {
                let why = farm.render_failure(i, Some(job)).unwrap_or_default();
                failures.push(format!("{} (render task {job}_{i}): {why}", farm.part(i)));
            }
        }
    }
    let stitch_ran = failures.is_empty();
    if let (Some(job), true) = (&stitch_job, stitch_ran) {
        for k in farm.stitches_needed() {
            let frame = farm.frames.map(|f| f.start + k as u32);
            failures.push(format!(
                "{} (stitch job {job}): {}",
                farm.final_exr(frame).display(),
                log_excerpt(&farm.stitch_log(job, k))
            ));
        }
    }
    if failures.is_empty() {
        println!("done: {}", farm.output.display());
        return Ok(());
    }
    Err(format!(
        "{} part(s) left no output{}:\n  {}\nrun the same command again to submit only the \
         missing parts",
        failures.len(),
        match (&stitch_job, stitch_ran) {
            (Some(job), false) => format!("; stitch job {job} did not run on incomplete parts"),
            _ => String::new(),
        },
        failures.join("\n  ")
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn array_specs_quotes_and_job_ids() {
        assert_eq!(array_spec(&[0, 1, 2, 3]), "0-3");
        assert_eq!(array_spec(&[1, 3, 4, 5, 9]), "1,3-5,9");
        assert_eq!(quote("it's"), r"'it'\''s'");
        assert_eq!(parse_job_id("42\n").as_deref(), Some("42"));
        assert_eq!(parse_job_id("42;cluster\n").as_deref(), Some("42"));
        assert_eq!(parse_job_id("Submitted batch job 42"), None);
    }
}
