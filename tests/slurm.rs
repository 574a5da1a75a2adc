//! The Slurm array recipe on a real Slurm: a throwaway single-node cluster (munged, slurmctld,
//! slurmd, each a child of this test with its state, spool, sockets and logs in a temporary
//! directory, stopped by PID at the end, even when the test fails) runs
//! `sbatch --array=0-2 sweeps/cluster/sweep-array.sbatch` with the script's own resource
//! defaults on a small node (2 CPUs, 1000 MB), submitted from this checkout with no binary on
//! PATH, so the script must find this checkout's release build from `SLURM_SUBMIT_DIR`. The
//! shards' union must pass `verify` and equal the unsharded run byte for byte.
//!
//! It needs root and Debian's `slurm-wlm` and `munge` (`scripts/setup` installs them). Without
//! them it is skipped, unless `TRAINSWEEP_REQUIRE_SLURM` is set (CI sets it), then it fails.
//! The cluster runs without cgroups (containers often have none): proctrack/linuxproc,
//! task/none, no accounting.

use std::io::Read as _;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

mod common;
use common::files;

const SPEC: &str = "sampler = \"lhs\"\nsamples = 3000\nseed = 11\n\
                    [output]\nchunk_rows = 2500\n";
/// The node: as small as a node gets, so the script's defaults are checked against it.
const NODE_CPUS: u32 = 2;
const NODE_MEMORY_MB: u32 = 1000;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// A program from PATH or the sbin directories (not always on a non-login PATH).
fn find(name: &str) -> Option<PathBuf> {
    let path = std::env::var_os("PATH").unwrap_or_default();
    std::env::split_paths(&path)
        .chain(["/usr/sbin", "/sbin", "/usr/bin"].map(PathBuf::from))
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// A TCP port on 127.0.0.1 that is free right now.
fn free_port() -> u16 {
    let l = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
    l.local_addr().unwrap().port()
}

/// The throwaway cluster. Dropping it stops its daemons by PID (SIGTERM, then SIGKILL).
struct Cluster {
    dir: tempfile::TempDir,
    conf: PathBuf,
    daemons: Vec<(&'static str, Child)>,
}

impl Cluster {
    fn path(&self, rel: &str) -> PathBuf {
        self.dir.path().join(rel)
    }

    /// A Slurm client command talking to this cluster.
    fn client(&self, program: &Path) -> Command {
        let mut c = Command::new(program);
        c.env("SLURM_CONF", &self.conf);
        c
    }

    fn spawn(&mut self, name: &'static str, mut cmd: Command) {
        let log = std::fs::File::create(self.path(&format!("log/{name}.out"))).unwrap();
        cmd.stdin(Stdio::null())
            .stdout(log.try_clone().unwrap())
            .stderr(log)
            .env("SLURM_CONF", &self.conf);
        let child = cmd
            .spawn()
            .unwrap_or_else(|e| panic!("cannot start {name}: {e}"));
        self.daemons.push((name, child));
    }

    /// Every daemon's output, for failure messages.
    fn logs(&self) -> String {
        let mut s = String::new();
        for name in ["munged", "slurmctld", "slurmd"] {
            let mut text = String::new();
            if let Ok(mut f) = std::fs::File::open(self.path(&format!("log/{name}.out"))) {
                let _ = f.read_to_string(&mut text);
            }
            let tail: Vec<&str> = text.lines().rev().take(25).collect();
            s.push_str(&format!("--- {name} (last lines)\n"));
            for l in tail.iter().rev() {
                s.push_str(l);
                s.push('\n');
            }
        }
        s
    }

    /// Starts munged, slurmctld and slurmd, and waits until the node is idle.
    fn start(bins: &Bins) -> Cluster {
        let dir = tempfile::Builder::new()
            .prefix("ts-slurm-")
            .tempdir()
            .unwrap();
        let d = dir.path();
        for sub in ["state", "spool", "log", "munge"] {
            std::fs::create_dir_all(d.join(sub)).unwrap();
        }
        use std::os::unix::fs::PermissionsExt as _;
        std::fs::set_permissions(d.join("munge"), std::fs::Permissions::from_mode(0o700)).unwrap();
        let mut key = vec![0u8; 1024];
        std::fs::File::open("/dev/urandom")
            .unwrap()
            .read_exact(&mut key)
            .unwrap();
        let key_path = d.join("munge/munge.key");
        std::fs::write(&key_path, &key).unwrap();
        std::fs::set_permissions(&key_path, std::fs::Permissions::from_mode(0o600)).unwrap();
        let socket = d.join("munge/socket");

        let host = std::fs::read_to_string("/proc/sys/kernel/hostname")
            .unwrap()
            .trim()
            .to_string();
        let p = |rel: &str| d.join(rel).display().to_string();
        let conf = format!(
            "ClusterName=tstest\n\
             SlurmctldHost={host}(127.0.0.1)\n\
             SlurmctldPort={ctld_port}\n\
             SlurmdPort={d_port}\n\
             SlurmUser=root\n\
             SlurmdUser=root\n\
             AuthType=auth/munge\n\
             AuthInfo=socket={socket}\n\
             CredType=cred/munge\n\
             StateSaveLocation={state}\n\
             SlurmdSpoolDir={spool}\n\
             SlurmctldPidFile={ctld_pid}\n\
             SlurmdPidFile={d_pid}\n\
             SlurmctldLogFile={ctld_log}\n\
             SlurmdLogFile={d_log}\n\
             ProctrackType=proctrack/linuxproc\n\
             TaskPlugin=task/none\n\
             JobAcctGatherType=jobacct_gather/none\n\
             AccountingStorageType=accounting_storage/none\n\
             SelectType=select/cons_tres\n\
             SelectTypeParameters=CR_Core_Memory\n\
             MpiDefault=none\n\
             ReturnToService=2\n\
             SchedulerType=sched/builtin\n\
             NodeName=tsnode NodeAddr=127.0.0.1 NodeHostname={host} CPUs={NODE_CPUS} \
             RealMemory={NODE_MEMORY_MB} State=UNKNOWN\n\
             PartitionName=tsq Nodes=tsnode Default=YES MaxTime=INFINITE State=UP\n",
            ctld_port = free_port(),
            d_port = free_port(),
            socket = socket.display(),
            state = p("state"),
            spool = p("spool"),
            ctld_pid = p("slurmctld.pid"),
            d_pid = p("slurmd.pid"),
            ctld_log = p("log/slurmctld.log"),
            d_log = p("log/slurmd.log"),
        );
        let conf_path = d.join("slurm.conf");
        std::fs::write(&conf_path, conf).unwrap();
        let mut c = Cluster {
            dir,
            conf: conf_path,
            daemons: Vec::new(),
        };

        let mut munged = Command::new(&bins.munged);
        munged
            .args(["--foreground", "--force"])
            .arg(format!("--socket={}", socket.display()))
            .arg(format!("--key-file={}", key_path.display()))
            .arg(format!("--log-file={}", c.path("log/munged.log").display()))
            .arg(format!(
                "--pid-file={}",
                c.path("munge/munged.pid").display()
            ))
            .arg(format!("--seed-file={}", c.path("munge/seed").display()));
        c.spawn("munged", munged);
        c.wait_for("munge's socket", Duration::from_secs(20), |c| {
            c.path("munge/socket").exists()
        });
        let mut ctld = Command::new(&bins.slurmctld);
        ctld.args(["-D", "-i", "-f"]).arg(&c.conf);
        c.spawn("slurmctld", ctld);
        let mut slurmd = Command::new(&bins.slurmd);
        slurmd.args(["-D", "-N", "tsnode", "-f"]).arg(&c.conf);
        c.spawn("slurmd", slurmd);
        c.wait_for("the node to be idle", Duration::from_secs(60), |c| {
            c.client(&bins.sinfo)
                .args(["-h", "-N", "-o", "%T"])
                .output()
                .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "idle")
        });
        c
    }

    fn wait_for(&mut self, what: &str, limit: Duration, ready: impl Fn(&Cluster) -> bool) {
        let t = Instant::now();
        while !ready(self) {
            let exited = self
                .daemons
                .iter_mut()
                .find_map(|(name, child)| child.try_wait().unwrap().map(|s| (*name, s)));
            if let Some((name, status)) = exited {
                panic!(
                    "{name} exited ({status}) while waiting for {what}\n{}",
                    self.logs()
                );
            }
            assert!(
                t.elapsed() < limit,
                "timed out after {limit:?} waiting for {what}\n{}",
                self.logs()
            );
            std::thread::sleep(Duration::from_millis(200));
        }
    }
}

impl Drop for Cluster {
    fn drop(&mut self) {
        // The last started stops first; munged goes last.
        for (_, child) in self.daemons.iter_mut().rev() {
            let pid = child.id() as libc::pid_t;
            if child.try_wait().ok().flatten().is_none() {
                // SAFETY: a plain kill(2) of our own child, which has not been reaped yet.
                unsafe { libc::kill(pid, libc::SIGTERM) };
                let t = Instant::now();
                while child.try_wait().ok().flatten().is_none() {
                    if t.elapsed() > Duration::from_secs(10) {
                        let _ = child.kill();
                        let _ = child.wait();
                        break;
                    }
                    std::thread::sleep(Duration::from_millis(50));
                }
            }
        }
    }
}

struct Bins {
    munged: PathBuf,
    slurmctld: PathBuf,
    slurmd: PathBuf,
    sbatch: PathBuf,
    sinfo: PathBuf,
    squeue: PathBuf,
    scancel: PathBuf,
}

/// The programs, or why the test cannot run here.
fn bins() -> Result<Bins, String> {
    let get = |n: &str| find(n).ok_or_else(|| format!("{n} is not installed"));
    // SAFETY: geteuid has no preconditions.
    if unsafe { libc::geteuid() } != 0 {
        return Err("the throwaway cluster runs its daemons as root, and this is not root".into());
    }
    Ok(Bins {
        munged: get("munged")?,
        slurmctld: get("slurmctld")?,
        slurmd: get("slurmd")?,
        sbatch: get("sbatch")?,
        sinfo: get("sinfo")?,
        squeue: get("squeue")?,
        scancel: get("scancel")?,
    })
}

/// The unsharded dataset of [`SPEC`].
fn reference(tmp: &Path) -> std::collections::BTreeMap<String, Vec<u8>> {
    let out = Command::new(env!("CARGO_BIN_EXE_trainsweep"))
        .arg("sweep")
        .arg(tmp.join("spec.toml"))
        .arg("--out")
        .arg(tmp.join("ref"))
        .arg("--quiet")
        .env_remove("SLURM_ARRAY_TASK_ID")
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    files(&tmp.join("ref"))
}

#[test]
fn the_array_script_on_a_real_single_node_slurm_makes_the_unsharded_dataset() {
    let bins = match bins() {
        Ok(b) => b,
        Err(why) => {
            assert!(
                std::env::var_os("TRAINSWEEP_REQUIRE_SLURM").is_none(),
                "a real Slurm is required here (TRAINSWEEP_REQUIRE_SLURM) but {why}; \
                 scripts/setup installs Debian's slurm-wlm and munge as root"
            );
            eprintln!("skipped: {why} (scripts/setup installs slurm-wlm and munge as root)");
            return;
        }
    };
    let cluster = Cluster::start(&bins);
    let work = cluster.path("work");
    std::fs::create_dir_all(&work).unwrap();
    std::fs::write(work.join("spec.toml"), SPEC).unwrap();
    let want = reference(&work);

    // Submitted from this checkout, as the README says. When the binary under test is this
    // checkout's release build, nothing points at it: the script must find it from
    // SLURM_SUBMIT_DIR (its own copy runs from the spool directory).
    let exe = PathBuf::from(env!("CARGO_BIN_EXE_trainsweep"));
    let mut sbatch = cluster.client(&bins.sbatch);
    sbatch
        .current_dir(root())
        .args(["--wait", "--parsable", "--array=0-2"])
        .arg(format!("--output={}/task-%A_%a.log", work.display()))
        .arg("sweeps/cluster/sweep-array.sbatch")
        .env("SPEC", work.join("spec.toml"))
        .env("OUT", work.join("d"))
        .env("PATH", "/usr/local/bin:/usr/bin:/bin:/usr/sbin:/sbin")
        .env_remove("TRAINSWEEP")
        .env_remove("SHARDS")
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    if exe != root().join("target/release/trainsweep") {
        sbatch.env("TRAINSWEEP", &exe); // a CARGO_TARGET_DIR elsewhere
    }
    let mut child = sbatch.spawn().unwrap();
    let t = Instant::now();
    let status = loop {
        if let Some(s) = child.try_wait().unwrap() {
            break s;
        }
        if t.elapsed() > Duration::from_secs(180) {
            let _ = child.kill();
            let _ = child.wait();
            let queue = cluster
                .client(&bins.squeue)
                .output()
                .map(|o| String::from_utf8_lossy(&o.stdout).into_owned())
                .unwrap_or_default();
            let _ = cluster
                .client(&bins.scancel)
                .args(["--name", "trainsweep"])
                .status();
            panic!(
                "the array did not finish in 180 s; queue:\n{queue}\n{}",
                cluster.logs()
            );
        }
        std::thread::sleep(Duration::from_millis(200));
    };
    let out = child.wait_with_output().unwrap();
    let mut task_logs = String::new();
    for k in 0..3 {
        let log = std::fs::read_dir(&work)
            .unwrap()
            .map(|e| e.unwrap().path())
            .find(|p| {
                p.file_name()
                    .unwrap()
                    .to_string_lossy()
                    .ends_with(&format!("_{k}.log"))
            });
        let text = log.map_or_else(
            || "(no log)".to_string(),
            |p| std::fs::read_to_string(p).unwrap(),
        );
        task_logs.push_str(&format!("--- task {k}\n{text}\n"));
    }
    assert!(
        status.success(),
        "sbatch --wait: {status}, {}\n{task_logs}{}",
        String::from_utf8_lossy(&out.stderr),
        cluster.logs()
    );
    for k in 0..3 {
        assert!(
            task_logs.contains(&format!("shard {k}/3")),
            "task {k} did not run shard {k}/3:\n{task_logs}"
        );
    }

    let verify = Command::new(&exe)
        .arg("verify")
        .arg(work.join("d"))
        .arg("--spec")
        .arg(work.join("spec.toml"))
        .output()
        .unwrap();
    let report = String::from_utf8_lossy(&verify.stdout);
    assert!(
        verify.status.success() && report.contains("every chunk is present and valid"),
        "verify: {report}{}",
        String::from_utf8_lossy(&verify.stderr)
    );
    assert!(
        work.join("d.summary.json").exists(),
        "the whole sweep's summary"
    );
    assert!(
        files(&work.join("d")) == want,
        "the union differs from the unsharded run"
    );
}
