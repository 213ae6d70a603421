//! `glints farm slurm` as docs/render-farm.md shows it, on a real Slurm: each test starts a
//! one-node cluster on this machine (munged, slurmctld and slurmd on localhost, with a
//! temporary key, sockets, spool and state under a temporary directory, no cgroups) and
//! stops it when it ends, also when it fails. The cluster needs Debian's `slurm-wlm` and
//! `munge` (scripts/setup.sh installs them) and root (slurmd starts jobs as root here);
//! without them the cluster tests fail saying so. Tiles and frames rendered by the cluster
//! equal the single-machine render byte for byte; a cancelled task and a failing task are
//! resubmitted alone by re-running the command.

mod farm_support;

use farm_support::{plate_scene, PLATE_ANIMATION};
use std::io::Read;
use std::os::unix::process::CommandExt;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::Mutex;
use std::time::{Duration, Instant};

/// The commands of docs/render-farm.md's Slurm section, run by the tests below as shown.
const STILL: &[&str] = &[
    "farm",
    "slurm",
    "s.toml",
    "--tiles",
    "4",
    "--threads",
    "1",
    "-o",
    "still.exr",
];
const FRAMES: &[&str] = &[
    "farm",
    "slurm",
    "shot.toml",
    "--frames",
    "0..3",
    "--threads",
    "1",
    "--sbatch-option=--time=10",
    "-o",
    "seq/shot.exr",
    "--wait",
];
const TILED_FRAMES: &[&str] = &[
    "farm",
    "slurm",
    "shot.toml",
    "--frames",
    "1..=2",
    "--tiles",
    "2",
    "--threads",
    "1",
    "--memory",
    "256",
    "-o",
    "shot.exr",
    "--",
    "-v",
];
const DRY_RUN: &[&str] = &[
    "farm",
    "slurm",
    "shot.toml",
    "--frames",
    "1..3",
    "--tiles",
    "3",
    "--sbatch-option=--partition=render",
    "-o",
    "shot.exr",
    "--dry-run",
    "--",
    "--spp",
    "4",
];

/// Longest any one command may take before the test gives up on a hung cluster.
const HANG_GUARD: Duration = Duration::from_secs(180);

/// One cluster at a time: they would share the machine's cores.
static SERIAL: Mutex<()> = Mutex::new(());

fn write_scene(dir: &Path, name: &str, spp: u32, extra: &str) {
    let text = plate_scene(32, 24, spp) + extra;
    std::fs::write(dir.join(name), text).unwrap();
}

/// A one-node Slurm cluster on localhost; dropping it cancels its jobs and stops its
/// daemons.
struct Cluster {
    conf: PathBuf,
    node: String,
    daemons: Vec<(&'static str, Child)>,
    dir: tempfile::TempDir,
}

fn free_port() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port()
}

fn short_hostname() -> String {
    let mut buf = [0u8; 256];
    // SAFETY: the buffer is writable for its length.
    let rc = unsafe { libc::gethostname(buf.as_mut_ptr().cast(), buf.len()) };
    assert_eq!(rc, 0, "gethostname");
    let end = buf.iter().position(|&b| b == 0).unwrap_or(buf.len());
    let name = String::from_utf8_lossy(&buf[..end]).into_owned();
    name.split('.').next().unwrap().to_string()
}

/// A daemon of the cluster, ended with SIGTERM if this test thread dies first.
fn daemon(program: &str, args: &[&str], log: &Path) -> Child {
    let log = std::fs::File::create(log).unwrap();
    let mut cmd = Command::new(program);
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(log.try_clone().unwrap())
        .stderr(log);
    // SAFETY: prctl is async-signal-safe; nothing else runs between fork and exec.
    unsafe {
        cmd.pre_exec(|| {
            libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGTERM);
            Ok(())
        });
    }
    cmd.spawn()
        .unwrap_or_else(|e| panic!("cannot start {program}: {e}"))
}

/// Polls `ready` every 50 ms until it holds; false after `limit`.
fn eventually(limit: Duration, mut ready: impl FnMut() -> bool) -> bool {
    let start = Instant::now();
    while start.elapsed() < limit {
        if ready() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    false
}

impl Cluster {
    fn start() -> Cluster {
        for program in ["munged", "slurmctld", "slurmd", "sbatch"] {
            let found = std::env::var_os("PATH")
                .map(|p| std::env::split_paths(&p).any(|d| d.join(program).is_file()))
                .unwrap_or(false)
                || Path::new("/usr/sbin").join(program).is_file();
            assert!(
                found,
                "{program} not found: the Slurm tests need Debian's slurm-wlm and munge \
                 (scripts/setup.sh installs them)"
            );
        }
        // SAFETY: geteuid has no preconditions.
        assert_eq!(
            unsafe { libc::geteuid() },
            0,
            "the Slurm tests start slurmd, which must run as root: run the suite as root \
             (CI does)"
        );
        let dir = tempfile::tempdir().unwrap();
        let d = &dir.path().to_path_buf();
        for sub in ["munge", "state", "spool"] {
            std::fs::create_dir(d.join(sub)).unwrap();
        }
        let key = d.join("munge/munge.key");
        let mut random = vec![0u8; 1024];
        std::fs::File::open("/dev/urandom")
            .and_then(|mut f| f.read_exact(&mut random))
            .unwrap();
        std::fs::write(&key, random).unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).unwrap();
        std::fs::set_permissions(d.join("munge"), std::fs::Permissions::from_mode(0o700)).unwrap();
        let socket = d.join("munge/munge.socket");
        let p = |s: &str| d.join(s).to_str().unwrap().to_string();
        let mut daemons = vec![(
            "munged",
            daemon(
                "munged",
                &[
                    "--foreground",
                    "--force",
                    &format!("--socket={}", socket.display()),
                    &format!("--key-file={}", key.display()),
                    &format!("--pid-file={}", p("munge/munged.pid")),
                    &format!("--seed-file={}", p("munge/munged.seed")),
                    &format!("--log-file={}", p("munged.log")),
                ],
                &d.join("munged.out"),
            ),
        )];
        let mut cluster = Cluster {
            conf: d.join("slurm.conf"),
            node: short_hostname(),
            daemons: Vec::new(),
            dir,
        };
        cluster.daemons.append(&mut daemons);
        assert!(
            eventually(Duration::from_secs(10), || socket.exists()),
            "munged did not start: {}",
            cluster.logs()
        );
        let mb = std::fs::read_to_string("/proc/meminfo")
            .unwrap()
            .lines()
            .find_map(|l| l.strip_prefix("MemTotal:"))
            .and_then(|v| v.split_whitespace().next()?.parse::<u64>().ok())
            .unwrap()
            / 1024;
        // SAFETY: sysconf has no preconditions.
        let cpus = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) }.max(1);
        let user = whoami();
        let node = &cluster.node;
        let conf = format!(
            "ClusterName=glintstest\n\
             SlurmctldHost={node}(127.0.0.1)\n\
             SlurmctldPort={ctl}\n\
             SlurmdPort={slurmd}\n\
             SlurmUser={user}\n\
             AuthType=auth/munge\n\
             CredType=cred/munge\n\
             AuthInfo=socket={socket}\n\
             StateSaveLocation={state}\n\
             SlurmdSpoolDir={spool}\n\
             SlurmctldPidFile={ctlpid}\n\
             SlurmdPidFile={dpid}\n\
             SlurmctldLogFile={ctllog}\n\
             SlurmdLogFile={dlog}\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             JobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\n\
             JobCompType=jobcomp/none\n\
             SwitchType=switch/none\n\
             MpiDefault=none\n\
             SchedulerType=sched/builtin\n\
             SchedulerParameters=batch_sched_delay=0,sched_min_interval=0\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_CPU\n\
             ReturnToService=2\n\
             MinJobAge=600\n\
             KillWait=2\n\
             NodeName={node} NodeAddr=127.0.0.1 CPUs={cpus} RealMemory={mem} State=UNKNOWN\n\
             PartitionName=main Nodes={node} Default=YES MaxTime=INFINITE State=UP\n",
            ctl = free_port(),
            slurmd = free_port(),
            socket = socket.display(),
            state = p("state"),
            spool = p("spool"),
            ctlpid = p("slurmctld.pid"),
            dpid = p("slurmd.pid"),
            ctllog = p("slurmctld.log"),
            dlog = p("slurmd.log"),
            mem = mb * 9 / 10,
        );
        std::fs::write(&cluster.conf, conf).unwrap();
        let conf = cluster.conf.to_str().unwrap().to_string();
        for (name, args) in [
            ("slurmctld", vec!["-D", "-i", "-f", &conf]),
            ("slurmd", vec!["-D", "-f", &conf, "-N", node]),
        ] {
            let child = daemon(name, &args, &d.join(format!("{name}.out")));
            cluster.daemons.push((name, child));
        }
        let idle = eventually(Duration::from_secs(30), || {
            let o = cluster.command("sinfo").args(["-h", "-o", "%T"]).output();
            o.is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
        });
        assert!(idle, "the node did not come up idle: {}", cluster.logs());
        cluster
    }

    /// A Slurm command (or `glints`) talking to this cluster.
    fn command(&self, program: &str) -> Command {
        let mut cmd = Command::new(program);
        cmd.env("SLURM_CONF", &self.conf);
        cmd
    }

    fn slurm(&self, program: &str, args: &[&str]) -> String {
        let o = self.command(program).args(args).output().unwrap();
        assert!(
            o.status.success(),
            "{program} {args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
        String::from_utf8_lossy(&o.stdout).into_owned()
    }

    /// `glints ARGS` in `dir`, ended (and the test failed) if it outlasts [`HANG_GUARD`].
    fn glints(&self, dir: &Path, args: &[&str]) -> Output {
        let child = self
            .command(env!("CARGO_BIN_EXE_glints"))
            .current_dir(dir)
            .args(args)
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        let pid = child.id();
        let (tx, rx) = std::sync::mpsc::channel();
        std::thread::spawn(move || tx.send(child.wait_with_output().unwrap()));
        match rx.recv_timeout(HANG_GUARD) {
            Ok(out) => out,
            Err(_) => {
                // SAFETY: kill has no memory preconditions.
                unsafe { libc::kill(pid as i32, libc::SIGKILL) };
                panic!("glints {args:?} hung: {}", self.logs())
            }
        }
    }

    /// Waits until none of `jobs` is queued or running.
    fn wait_for(&self, jobs: &[&str]) {
        let list = jobs.join(",");
        let ended = eventually(HANG_GUARD, || {
            self.slurm("squeue", &["-h", "-j", &list, "-o", "%i"])
                .trim()
                .is_empty()
        });
        assert!(ended, "jobs {list} never ended: {}", self.logs());
    }

    /// `scontrol show job`'s `KEY=value` of `job` (its first element for an array).
    fn job_field(&self, job: &str, key: &str) -> String {
        let text = self.slurm("scontrol", &["show", "job", job]);
        text.split_whitespace()
            .find_map(|w| w.strip_prefix(&format!("{key}=")))
            .unwrap_or_else(|| panic!("no {key} in {text}"))
            .to_string()
    }

    /// The daemons' logs, for a failure message.
    fn logs(&self) -> String {
        let mut s = String::new();
        for name in ["munged.out", "slurmctld.log", "slurmd.log", "slurmd.out"] {
            let text = std::fs::read_to_string(self.dir.path().join(name)).unwrap_or_default();
            let tail: Vec<&str> = text.lines().rev().take(15).collect();
            s += &format!("\n--- {name}\n");
            for l in tail.iter().rev() {
                s += l;
                s.push('\n');
            }
        }
        s
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        if self.daemons.len() == 3 {
            let _ = self.command("scancel").arg("--user").arg(whoami()).output();
            eventually(Duration::from_secs(15), || {
                self.command("squeue")
                    .args(["-h", "-o", "%i"])
                    .output()
                    .is_ok_and(|o| o.stdout.is_empty())
            });
        }
        for (_, child) in self.daemons.iter_mut().rev() {
            // SAFETY: kill has no memory preconditions.
            unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
            if !eventually(Duration::from_secs(10), || {
                child.try_wait().is_ok_and(|s| s.is_some())
            }) {
                let _ = child.kill();
                let _ = child.wait();
            }
        }
    }
}

fn whoami() -> String {
    String::from_utf8(Command::new("id").arg("-un").output().unwrap().stdout)
        .unwrap()
        .trim()
        .to_string()
}

fn ok(out: &Output, what: &str) -> String {
    assert!(
        out.status.success(),
        "{what}: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The id after `word job ` in `glints farm slurm`'s output.
fn job_id(stdout: &str, word: &str) -> String {
    let start = stdout
        .find(&format!("{word} job "))
        .unwrap_or_else(|| panic!("no {word} job in {stdout}"))
        + word.len()
        + 5;
    stdout[start..]
        .chars()
        .take_while(char::is_ascii_digit)
        .collect()
}

/// The single-machine render of `args` (a `glints render` command line), as bytes.
fn single_machine(dir: &Path, args: &[&str]) {
    let o = Command::new(env!("CARGO_BIN_EXE_glints"))
        .current_dir(dir)
        .arg("render")
        .args(args)
        .output()
        .unwrap();
    ok(&o, "single-machine render");
}

fn same_bytes(a: &Path, b: &Path) {
    let (x, y) = (std::fs::read(a).unwrap(), std::fs::read(b).unwrap());
    assert!(x == y, "{} and {} differ", a.display(), b.display());
}

/// The names in `dir`, sorted.
fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    v.sort();
    v
}

#[test]
fn four_tiles_and_three_frames_on_slurm_equal_the_single_machine_render() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "s.toml", 2, "");
    write_scene(d, "shot.toml", 2, PLATE_ANIMATION);
    single_machine(d, &["s.toml", "-q", "-o", "single.exr"]);
    std::fs::create_dir(d.join("single")).unwrap();
    single_machine(
        d,
        &[
            "shot.toml",
            "-q",
            "--frames",
            "0..3",
            "-o",
            "single/shot.exr",
        ],
    );

    let start = Instant::now();
    let cluster = Cluster::start();
    let up = start.elapsed();
    let submit = Instant::now();
    let o = cluster.glints(d, STILL);
    let submitted = submit.elapsed();
    let out = ok(&o, "submit 4 tiles");
    let (render, stitch) = (job_id(&out, "render"), job_id(&out, "stitch"));
    assert!(
        out.contains(&format!("(after render job {render})")),
        "{out}"
    );
    cluster.wait_for(&[&render, &stitch]);
    let job = start.elapsed();
    same_bytes(&d.join("still.exr"), &d.join("single.exr"));
    drop(cluster);
    eprintln!(
        "cluster start {:.1} s; submit of 4 tiles {:.2} s; cluster start + 4-tile job + \
         stop {:.1} s (job done at {:.1} s)",
        up.as_secs_f64(),
        submitted.as_secs_f64(),
        start.elapsed().as_secs_f64(),
        job.as_secs_f64()
    );
    let farm = d.join("still.slurm");
    assert_eq!(names(&farm), ["logs", "parts", "render.sh", "stitch.sh"]);
    let mut logs: Vec<String> = (0..4).map(|i| format!("render-{render}_{i}.log")).collect();
    logs.push(format!("stitch-{stitch}.log"));
    logs.sort();
    assert_eq!(names(&farm.join("logs")), logs);
    // A task's log holds its render summary.
    let log = std::fs::read_to_string(farm.join(format!("logs/render-{render}_3.log"))).unwrap();
    assert!(log.contains("render 192 px"), "{log}");

    // Three frames, one task each (the default memory), written where `glints render
    // --frames` writes them; an sbatch option for every job.
    let cluster = Cluster::start();
    std::fs::create_dir(d.join("seq")).unwrap();
    let o = cluster.glints(d, FRAMES);
    let out = ok(&o, "submit 3 frames");
    assert!(!out.contains("stitch job"), "frames need no stitch: {out}");
    let render = job_id(&out, "render");
    assert_eq!(
        cluster.job_field(&format!("{render}_0"), "TimeLimit"),
        "00:10:00"
    );
    for k in 0..3 {
        let name = format!("shot.{k:04}.exr");
        same_bytes(&d.join("seq").join(&name), &d.join("single").join(&name));
        assert!(d.join(format!("seq/shot.{k:04}.png")).is_file());
    }
    assert!(!d.join("seq/shot.0003.exr").exists());
    // Everything exists: a re-run submits nothing.
    let o = cluster.glints(
        d,
        &[
            "farm",
            "slurm",
            "shot.toml",
            "--frames",
            "0..3",
            "--threads",
            "1",
            "-o",
            "seq/shot.exr",
        ],
    );
    assert!(ok(&o, "re-run").contains("nothing to submit"));
}

#[test]
fn a_cancelled_task_is_resubmitted_alone_and_the_frames_come_out_unchanged() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Enough samples that tile 1 (the plate) renders for seconds on one thread.
    write_scene(d, "shot.toml", 128, PLATE_ANIMATION);
    single_machine(
        d,
        &["shot.toml", "-q", "--frames", "1..=2", "-o", "single.exr"],
    );
    let cluster = Cluster::start();
    // `-v`: the task prints its setup just before it starts rendering.
    let o = cluster.glints(d, TILED_FRAMES);
    let out = ok(&o, "submit");
    let (render, stitch) = (job_id(&out, "render"), job_id(&out, "stitch"));
    // Task 1 is tile 1 of frame 1: cancelled once it is rendering.
    let log = d.join(format!("shot.slurm/logs/render-{render}_1.log"));
    let rendering = eventually(HANG_GUARD, || {
        std::fs::read_to_string(&log).is_ok_and(|t| t.contains("glints: setup: Embree scene"))
    });
    assert!(
        rendering,
        "task 1 never started rendering: {}",
        cluster.logs()
    );
    cluster.slurm("scancel", &[&format!("{render}_1")]);
    cluster.wait_for(&[&render, &stitch]);
    assert_eq!(
        cluster.job_field(&format!("{render}_1"), "JobState"),
        "CANCELLED",
        "task 1 finished before it was cancelled: it must render longer"
    );
    assert_eq!(cluster.job_field(&stitch, "JobState"), "CANCELLED");
    assert_eq!(
        cluster.job_field(&stitch, "Reason"),
        "DependencyNeverSatisfied"
    );
    // The three other parts, whole; nothing of the cancelled one, no stitched frame.
    let parts = d.join("shot.slurm/parts");
    assert_eq!(
        names(&parts),
        [
            "tile0.0001.exr",
            "tile0.0001.png",
            "tile0.0002.exr",
            "tile0.0002.png",
            "tile1.0002.exr",
            "tile1.0002.png"
        ]
    );
    assert!(!d.join("shot.0001.exr").exists() && !d.join("shot.0002.exr").exists());

    // The same command, waiting this time.
    let dashes = TILED_FRAMES.iter().position(|w| *w == "--").unwrap();
    let rerun = [
        &TILED_FRAMES[..dashes],
        &["--wait"],
        &TILED_FRAMES[dashes..],
    ]
    .concat();
    let o = cluster.glints(d, &rerun);
    let out = ok(&o, "re-run");
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("tile 1 of frame 1 (task 1) has no output yet")
            && err.contains(&format!("render-{render}_1.log"))
            && err.contains("CANCELLED"),
        "{err}"
    );
    assert!(out.contains("1 task(s) [1]"), "only task 1 again: {out}");
    assert!(out.contains("2 frame(s) [1-2]"), "{out}");
    for k in ["0001", "0002"] {
        same_bytes(
            &d.join(format!("shot.{k}.exr")),
            &d.join(format!("single.{k}.exr")),
        );
        assert!(names(&parts).contains(&format!("tile1.{k}.exr")));
    }
    assert_eq!(names(&parts).len(), 8, "{:?}", names(&parts));
}

#[test]
fn failing_tasks_are_reported_with_their_logs_and_the_stitch_never_runs() {
    let _serial = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "s.toml", 2, "");
    single_machine(d, &["s.toml", "-q", "-o", "single.exr"]);
    let cluster = Cluster::start();
    let farm_slurm = [
        "farm",
        "slurm",
        "s.toml",
        "--tiles",
        "4",
        "--threads",
        "1",
        "--memory",
        "256",
        "-o",
        "out.exr",
    ];

    // The scene is not at its path on the node: submitted while the node is drained, the
    // scene moved away before it takes the tasks.
    let node = format!("NodeName={}", cluster.node);
    cluster.slurm("scontrol", &["update", &node, "State=DRAIN", "Reason=test"]);
    let out = ok(&cluster.glints(d, &farm_slurm), "submit");
    let (render, stitch) = (job_id(&out, "render"), job_id(&out, "stitch"));
    std::fs::rename(d.join("s.toml"), d.join("elsewhere.toml")).unwrap();
    cluster.slurm("scontrol", &["update", &node, "State=RESUME"]);
    cluster.wait_for(&[&render, &stitch]);
    assert_eq!(
        cluster.job_field(&stitch, "Reason"),
        "DependencyNeverSatisfied"
    );
    let farm = d.join("out.slurm");
    assert!(names(&farm.join("parts")).is_empty());
    for i in 0..4 {
        let log =
            std::fs::read_to_string(farm.join(format!("logs/render-{render}_{i}.log"))).unwrap();
        assert!(
            log.contains("s.toml") && log.contains("glints: error"),
            "{log}"
        );
    }
    assert!(!farm.join(format!("logs/stitch-{stitch}.log")).exists());
    std::fs::rename(d.join("elsewhere.toml"), d.join("s.toml")).unwrap();

    // One task fails (its output path is taken by a directory): the other parts are kept,
    // the stitch does not run on them, and --wait names the task and its log.
    std::fs::create_dir(farm.join("parts/tile2.exr")).unwrap();
    let o = cluster.glints(d, &[&farm_slurm[..], &["--wait"]].concat());
    assert!(!o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    let (render, stitch) = (job_id(&out, "render"), job_id(&out, "stitch"));
    assert!(out.contains("4 task(s) [0-3]"), "{out}");
    for i in 0..4 {
        assert!(
            err.contains(&format!("tile {i} (task {i}) has no output yet")),
            "previous failures reported: {err}"
        );
    }
    let log = farm.join(format!("logs/render-{render}_2.log"));
    assert!(
        err.contains(&format!(
            "tile 2 (render task {render}_2): {}: glints: error",
            log.display()
        )) && err.contains(&format!("stitch job {stitch} did not run")),
        "{err}"
    );
    assert!(err.contains("1 part(s) left no output"), "{err}");
    assert_eq!(cluster.job_field(&stitch, "JobState"), "CANCELLED");
    assert!(!farm.join(format!("logs/stitch-{stitch}.log")).exists());
    assert!(!d.join("out.exr").exists());
    for i in [0, 1, 3] {
        assert!(farm.join(format!("parts/tile{i}.exr")).is_file());
    }

    // The cause removed, the same command renders tile 2 alone and stitches.
    std::fs::remove_dir(farm.join("parts/tile2.exr")).unwrap();
    let o = cluster.glints(d, &[&farm_slurm[..], &["--wait"]].concat());
    let out = ok(&o, "re-run");
    assert!(out.contains("1 task(s) [2]"), "{out}");
    same_bytes(&d.join("out.exr"), &d.join("single.exr"));
}

/// `glints farm slurm` without a cluster: what `--dry-run` prints, and bad input refused
/// before anything is submitted.
#[test]
fn dry_runs_print_the_jobs_and_bad_input_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    write_scene(d, "s.toml", 2, "");
    write_scene(d, "shot.toml", 2, PLATE_ANIMATION);
    let glints = |args: &[&str], path: Option<&str>| {
        let mut cmd = Command::new(env!("CARGO_BIN_EXE_glints"));
        cmd.current_dir(d).args(args);
        if let Some(p) = path {
            cmd.env("PATH", p);
        }
        cmd.output().unwrap()
    };
    let fails = |args: &[&str]| {
        let o = glints(args, None);
        assert!(!o.status.success(), "{args:?} succeeded");
        String::from_utf8_lossy(&o.stderr).into_owned()
    };
    let o = glints(DRY_RUN, None);
    let out = ok(&o, "dry run");
    let farm = d.canonicalize().unwrap().join("shot.slurm");
    let f = farm.display();
    for want in [
        format!("# sbatch --parsable --array=0-5 {f}/render.sh"),
        format!(
            "# sbatch --parsable --array=0-1 --dependency=afterok:<render job> \
             --kill-on-invalid-dep=yes {f}/stitch.sh"
        ),
        "#SBATCH --cpus-per-task=4".into(),
        "#SBATCH --mem=512M".into(),
        "#SBATCH --partition=render".into(),
        format!("#SBATCH --output={f}/logs/render-%A_%a.log"),
        format!("#SBATCH --output={f}/logs/stitch-%A_%a.log"),
        "frame=$((1 + SLURM_ARRAY_TASK_ID / 3))".into(),
        format!("exec '{}' render", env!("CARGO_BIN_EXE_glints")),
        "'--spp' '4' --frames \"$frame\" --tiles 3 --tile-index \"$tile\"".into(),
    ] {
        assert!(out.contains(&want), "no {want:?} in\n{out}");
    }
    assert!(!farm.exists(), "a dry run writes nothing");

    // The scripts run as they are printed: bash executes them with Slurm's variables
    // set, here with a stand-in for the nodes' glints (`--glints`) that records its
    // arguments.
    let fake = d.join("fake-glints");
    std::fs::write(&fake, "#!/bin/sh\necho \"$@\" >> \"$0.calls\"\n").unwrap();
    use std::os::unix::fs::PermissionsExt;
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let o = glints(
        &[
            "farm",
            "slurm",
            "shot.toml",
            "--frames",
            "1..3",
            "--tiles",
            "3",
            "--glints",
            "fake-glints",
            "-o",
            "f.%04d.exr",
            "--dry-run",
        ],
        None,
    );
    let out = ok(&o, "dry run");
    let scripts: Vec<&str> = out.split("# sbatch").skip(1).collect();
    assert_eq!(scripts.len(), 2, "{out}");
    for (script, task) in [(scripts[0], "4"), (scripts[1], "1")] {
        let body = script.split_once('\n').unwrap().1;
        let o = Command::new("bash")
            .args(["-c", body])
            .env("SLURM_ARRAY_TASK_ID", task)
            .env("SLURM_CPUS_PER_TASK", "4")
            .output()
            .unwrap();
        ok(&o, "script");
    }
    let calls = std::fs::read_to_string(d.join("fake-glints.calls")).unwrap();
    let p = d.canonicalize().unwrap();
    let parts = p.join("f.slurm/parts");
    assert_eq!(
        calls,
        format!(
            "render {scene} --frames 2 --tiles 3 --tile-index 1 --threads 4 -o {parts}/tile1.exr\n\
             stitch {p}/f.0002.exr {parts}/tile0.0002.exr {parts}/tile1.0002.exr \
             {parts}/tile2.0002.exr\n",
            scene = p.join("shot.toml").display(),
            p = p.display(),
            parts = parts.display()
        )
    );

    // Without sbatch on PATH.
    let o = glints(
        &["farm", "slurm", "s.toml", "--tiles", "2", "--memory", "300"],
        Some("/nonexistent"),
    );
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        !o.status.success() && e.contains("sbatch not found on PATH"),
        "{e}"
    );
    assert!(!d.join("render.slurm").exists());
    // Bad scenes, ranges and flags.
    let e = fails(&["farm", "slurm", "missing.toml", "--tiles", "2"]);
    assert!(e.contains("scene missing.toml"), "{e}");
    std::fs::write(d.join("bad.toml"), "[film]\nwidth = -3\n").unwrap();
    let e = fails(&["farm", "slurm", "bad.toml", "--tiles", "2", "--dry-run"]);
    assert!(e.contains("bad.toml") || e.contains("width"), "{e}");
    let e = fails(&["farm", "slurm", "s.toml", "--tiles", "25", "--dry-run"]);
    assert!(e.contains("--tiles must be in 1..=24"), "{e}");
    let e = fails(&[
        "farm",
        "slurm",
        "shot.toml",
        "--frames",
        "3..9",
        "--dry-run",
    ]);
    assert!(
        e.contains("--frames 3..9 goes past the scene's 5 frames"),
        "{e}"
    );
    let e = fails(&["farm", "slurm", "s.toml", "--frames", "0..2", "--dry-run"]);
    assert!(
        e.contains("--frames needs a scene file with an [animation]"),
        "{e}"
    );
    let e = fails(&["farm", "slurm", "s.toml", "--dry-run"]);
    assert!(e.contains("give --tiles N, --frames A..B or both"), "{e}");
    let e = fails(&["farm", "slurm", "s.toml", "--tiles", "2", "--threads", "0"]);
    assert!(e.contains("--threads must be in 1..=256"), "{e}");
    let e = fails(&[
        "farm", "slurm", "s.toml", "--tiles", "2", "--", "--crop", "0,0,2,2",
    ]);
    assert!(e.contains("set --crop"), "{e}");
    let e = fails(&[
        "farm", "slurm", "s.toml", "--tiles", "2", "--", "--spp", "x",
    ]);
    assert!(
        e.contains("render flags after --") && e.contains("--spp"),
        "{e}"
    );
    let e = fails(&[
        "farm",
        "slurm",
        "s.toml",
        "--tiles",
        "2",
        "-o",
        "no/dir/o.exr",
    ]);
    assert!(e.contains("does not exist"), "{e}");
}

#[test]
fn the_docs_slurm_section_shows_the_commands_tested_here() {
    let doc = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/docs/render-farm.md"))
        .unwrap();
    let section = doc.split_once("## On Slurm").expect("a Slurm section").1;
    let block = section
        .split_once("```sh\n")
        .unwrap()
        .1
        .split_once("```")
        .unwrap()
        .0;
    let shown: Vec<Vec<&str>> = block
        .lines()
        .map(|l| l.split_once("  #").map_or(l, |(c, _)| c))
        .map(|l| l.split_whitespace().skip(1).collect())
        .collect();
    assert_eq!(shown, [STILL, FRAMES, TILED_FRAMES, DRY_RUN]);
}
