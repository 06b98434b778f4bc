//! deploy/slurm on a real Slurm: a single-node cluster on localhost (munged, slurmctld and
//! slurmd with a minimal slurm.conf in a temporary folder), a sharded display run submitted
//! with deploy/slurm/submit.sh, and its result against a single-machine run. Skipped, saying
//! so, where Slurm is not installed or the test is not root (slurmd needs root); `.ci/run`
//! installs Slurm, so CI runs it.

mod common;

use common::{agree, images, repo, report, succeeds};
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

/// The display options of both runs.
const OPTIONS: [&str; 9] = [
    "--resolution",
    "40x26",
    "--spp",
    "1",
    "--iterations",
    "3",
    "--save",
    "1",
    "--holdout",
];

/// Ports away from Slurm's defaults, so that a cluster on this machine is left alone.
const PORTS: (u16, u16) = (16917, 16918);

fn found(program: &str) -> bool {
    ["/usr/sbin", "/usr/bin", "/sbin", "/bin"]
        .iter()
        .any(|d| Path::new(d).join(program).exists())
}

fn is_root() -> bool {
    let out = Command::new("id").arg("-u").output();
    out.is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0")
}

/// The daemons this test started, stopped (by their pid files) when it ends, however it ends.
struct Cluster {
    dir: PathBuf,
}

impl Cluster {
    fn conf(&self) -> PathBuf {
        self.dir.join("slurm.conf")
    }

    fn start(dir: &Path) -> Cluster {
        let cluster = Cluster {
            dir: dir.to_path_buf(),
        };
        for sub in ["munge", "state", "spool", "log"] {
            std::fs::create_dir_all(dir.join(sub)).unwrap();
        }
        let munge = dir.join("munge");
        let key = munge.join("munge.key");
        let mut bytes = vec![0u8; 1024];
        use std::io::Read;
        let mut random = std::fs::File::open("/dev/urandom").unwrap();
        random.read_exact(&mut bytes).unwrap();
        std::fs::write(&key, &bytes).unwrap();
        use std::os::unix::fs::PermissionsExt;
        std::fs::set_permissions(&key, std::fs::Permissions::from_mode(0o600)).unwrap();
        std::fs::set_permissions(&munge, std::fs::Permissions::from_mode(0o700)).unwrap();
        let socket = munge.join("munge.socket.2");
        let path = |p: &Path| p.to_str().unwrap().to_string();
        run_ok(Command::new("munged").args([
            "--force".into(),
            format!("--key-file={}", path(&key)),
            format!("--socket={}", path(&socket)),
            format!("--pid-file={}", path(&munge.join("munged.pid"))),
            format!("--log-file={}", path(&munge.join("munged.log"))),
            format!("--seed-file={}", path(&munge.join("munged.seed"))),
        ]));
        let host = String::from_utf8(Command::new("hostname").arg("-s").output().unwrap().stdout)
            .unwrap()
            .trim()
            .to_string();
        let d = path(dir);
        let conf = format!(
            "ClusterName=parallaxtest\nSlurmctldHost={host}\nAuthType=auth/munge\n\
             AuthInfo=socket={socket}\nCredType=cred/munge\nProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\nSelectType=select/cons_tres\nSlurmUser=root\n\
             SlurmdUser=root\nStateSaveLocation={d}/state\nSlurmdSpoolDir={d}/spool\n\
             SlurmctldPidFile={d}/slurmctld.pid\nSlurmdPidFile={d}/slurmd.pid\n\
             SlurmctldLogFile={d}/log/slurmctld.log\nSlurmdLogFile={d}/log/slurmd.log\n\
             SlurmctldPort={}\nSlurmdPort={}\nReturnToService=2\nMpiDefault=none\n\
             JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n\
             NodeName={host} CPUs=2 State=UNKNOWN\n\
             PartitionName=debug Nodes={host} Default=YES MaxTime=INFINITE State=UP\n",
            PORTS.0,
            PORTS.1,
            socket = path(&socket),
        );
        std::fs::write(cluster.conf(), conf).unwrap();
        for daemon in ["slurmctld", "slurmd"] {
            run_ok(Command::new(daemon).env("SLURM_CONF", cluster.conf()));
        }
        cluster.wait_until(Duration::from_secs(60), "the node to be idle", || {
            let out = cluster.command("sinfo").args(["-h", "-o", "%t"]).output();
            out.is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
        });
        cluster
    }

    /// A Slurm command talking to this cluster.
    fn command(&self, program: &str) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", self.conf());
        c
    }

    fn wait_until(&self, limit: Duration, what: &str, mut done: impl FnMut() -> bool) {
        let t = Instant::now();
        while !done() {
            let log = |f: &str| std::fs::read_to_string(self.dir.join(f)).unwrap_or_default();
            assert!(
                t.elapsed() < limit,
                "waited {limit:?} for {what}\nslurmctld: {}\nslurmd: {}",
                log("log/slurmctld.log"),
                log("log/slurmd.log")
            );
            std::thread::sleep(Duration::from_millis(500));
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        for pid in ["slurmd.pid", "slurmctld.pid", "munge/munged.pid"] {
            if let Ok(pid) = std::fs::read_to_string(self.dir.join(pid)) {
                let _ = Command::new("kill").arg(pid.trim()).status();
            }
        }
    }
}

fn run_ok(c: &mut Command) {
    let o = c.output().unwrap_or_else(|e| panic!("{c:?}: {e}"));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{c:?}: {err}");
}

#[test]
fn a_sharded_run_on_slurm_equals_the_single_machine_run() {
    let missing: Vec<&str> = ["munged", "slurmctld", "slurmd", "sbatch", "squeue", "sinfo"]
        .into_iter()
        .filter(|p| !found(p))
        .collect();
    if !missing.is_empty() {
        eprintln!(
            "skipped: Slurm is not installed here (no {})",
            missing.join(", ")
        );
        return;
    }
    if !is_root() {
        eprintln!("skipped: a single-node Slurm needs root to start slurmd");
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let scene = repo("scenes/display_paper.json");
    let scene = scene.to_str().unwrap();
    let single = dir.path().join("single");
    let mut args = vec!["display", scene, "-o", single.to_str().unwrap(), "--quiet"];
    args.extend(OPTIONS);
    succeeds(&args);

    let cluster = Cluster::start(&dir.path().join("slurm"));
    let out = dir.path().join("sharded");
    let submit = repo("deploy/slurm/submit.sh");
    let o = cluster
        .command(submit.to_str().unwrap())
        .current_dir(dir.path())
        .env("PARALLAX", env!("CARGO_BIN_EXE_parallax"))
        .args(["3", scene, out.to_str().unwrap()])
        .args(OPTIONS)
        .output()
        .unwrap();
    let printed = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let jobs: Vec<&str> = printed.lines().collect();
    assert_eq!(
        jobs.len(),
        3,
        "render, optimize and merge job ids: {printed}"
    );
    cluster.wait_until(Duration::from_secs(300), "the jobs to finish", || {
        let q = cluster.command("squeue").args(["-h", "-o", "%i"]).output();
        q.is_ok_and(|o| o.status.success() && o.stdout.is_empty())
    });
    let state = cluster
        .command("scontrol")
        .args(["show", "job", jobs[2]])
        .output()
        .unwrap();
    let state = String::from_utf8_lossy(&state.stdout);
    assert!(state.contains("JobState=COMPLETED"), "merge job: {state}");
    // Three render tasks, three optimize tasks and the merge ran, each logging beside the
    // submission.
    let logs = (std::fs::read_dir(dir.path()).unwrap())
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .path()
                .extension()
                .is_some_and(|x| x == "out")
        })
        .count();
    assert_eq!(logs, 7);
    let bands: Vec<_> = std::fs::read_dir(out.join("shards")).unwrap().collect();
    assert_eq!(bands.len(), 3);

    let want = images(&single);
    let got = images(&out);
    assert_eq!(
        got.keys().collect::<Vec<_>>(),
        want.keys().collect::<Vec<_>>()
    );
    for (path, bytes) in &want {
        assert!(got[path] == *bytes, "{path} differs");
    }
    let compared = agree(&report(&single), &report(&out), 1e-12, "report");
    assert!(compared > 100);
}
