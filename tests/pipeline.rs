//! The pipeline as a library: each stage called from Rust gives what the command line gives
//! (the same dataset bytes, the same JSON), because the command line is a thin face over it.

mod common;

use std::path::{Path, PathBuf};

use trainsweep::pipeline::{
    self, Observer, Quiet, RefineConfig, RobustConfig, SimulateConfig, SweepJob, VerifyConfig,
};
use trainsweep::refine::{CheckOptions, Method};
use trainsweep::sweep::Spec;
use trainsweep::{Design, Params};

fn trainsweep(args: &[&str]) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_trainsweep"))
        .args(args)
        .output()
        .unwrap()
}

fn smoke() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("sweeps/smoke.toml")
}

/// An observer that records what it is told.
#[derive(Default)]
struct Recorder(std::sync::Mutex<Vec<String>>);

impl Observer for Recorder {
    fn say(&self, msg: &str) {
        self.0.lock().unwrap().push(msg.to_string());
    }
    fn note(&self, text: &str) {
        self.0.lock().unwrap().push(text.to_string());
    }
}

/// The smoke sweep through the library into `dir`.
fn library_sweep(dir: &Path) -> trainsweep::sweep::Summary {
    let mut spec = Spec::from_file(&smoke()).unwrap();
    spec.output.dir = dir.to_path_buf();
    let job = SweepJob::new(spec, Params::default());
    let plan = job.plan(&Quiet).unwrap();
    pipeline::sweep(&plan, &job.options, &Quiet).unwrap()
}

#[test]
fn a_sweep_from_the_library_writes_the_same_bytes_as_the_command_line() {
    let tmp = tempfile::tempdir().unwrap();
    let (lib_dir, cli_dir) = (tmp.path().join("lib"), tmp.path().join("cli"));
    let summary = library_sweep(&lib_dir);
    assert_eq!(summary.rows, 28_000);
    let out = trainsweep(&[
        "sweep",
        smoke().to_str().unwrap(),
        "--out",
        cli_dir.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let parquet = |d: &Path| {
        let mut f = common::files(d);
        f.retain(|k, _| k.ends_with(".parquet"));
        f
    };
    let (a, b) = (parquet(&lib_dir), parquet(&cli_dir));
    assert!(a.len() >= 14, "{} chunk files", a.len());
    assert_eq!(a, b, "the library's and the CLI's chunk files differ");

    let v = VerifyConfig {
        dir: lib_dir.clone(),
        ..VerifyConfig::default()
    };
    let report = pipeline::verify(&v, true).unwrap();
    assert!(report.complete && report.missing.is_empty() && report.corrupt.is_empty());
    assert_eq!(report.valid, report.chunks);
    let cli = trainsweep(&["verify", lib_dir.to_str().unwrap(), "--json"]);
    assert_eq!(cli.status.code(), Some(0));
    let cli: serde_json::Value = serde_json::from_slice(&cli.stdout).unwrap();
    assert_eq!(cli, serde_json::to_value(&report).unwrap());
}

#[test]
fn refine_from_the_library_gives_the_json_of_refine_json() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("smoke");
    library_sweep(&data);
    let mut config = RefineConfig::of(&data);
    config.top = 2;
    config.threads.threads = Some(1);
    config.options.check = CheckOptions {
        samples: 2000,
        reduced_samples: 200,
        ..CheckOptions::default()
    };
    let said = Recorder::default();
    let lib = pipeline::refine(&config, &said).unwrap();
    assert_eq!(lib.params, Params::default(), "the dataset's model");
    let said = said.0.into_inner().unwrap();
    assert!(
        said[0].starts_with("280 candidates") || said[0].contains("candidates for 14"),
        "{said:?}"
    );
    let out = tmp.path().join("refine");
    let cli = trainsweep(&[
        "refine",
        data.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--top",
        "2",
        "--check-samples",
        "2000",
        "--reduced-check-samples",
        "200",
        "--json",
        "--quiet",
    ]);
    assert_eq!(cli.status.code(), Some(if lib.success() { 0 } else { 1 }));
    let cli: serde_json::Value = serde_json::from_slice(&cli.stdout).unwrap();
    assert_eq!(cli, lib.json());
    // And the files the library writes are the CLI's.
    let lib_out = tmp.path().join("refine-lib");
    lib.write(&lib_out).unwrap();
    let (a, b) = (common::files(&lib_out), common::files(&out));
    assert_eq!(a.keys().collect::<Vec<_>>(), b.keys().collect::<Vec<_>>());
    for (k, v) in &a {
        assert!(v == &b[k], "{k} differs");
    }
}

#[test]
fn simulate_from_the_library_gives_the_object_of_simulate_json() {
    let tmp = tempfile::tempdir().unwrap();
    let lib = pipeline::simulate(&SimulateConfig::of(&Design::TABLE4)).unwrap();
    let cli = trainsweep(&[
        "simulate",
        "--preset",
        "table4",
        "--json",
        "--out",
        tmp.path().to_str().unwrap(),
    ]);
    assert_eq!(cli.status.code(), Some(1), "Table 4 is infeasible: exit 1");
    let cli: serde_json::Value = serde_json::from_slice(&cli.stdout).unwrap();
    assert_eq!(cli, lib.json);
    let files = lib.write(&tmp.path().join("lib")).unwrap();
    assert_eq!(files.len(), 5);
    assert!(files.iter().all(|f| f.is_file()), "{files:?}");
}

#[test]
fn a_bad_step_is_refused_by_the_library_naming_the_field() {
    let tmp = tempfile::tempdir().unwrap();
    let data = tmp.path().join("smoke");
    library_sweep(&data);
    let mut config = RefineConfig::of(&data);
    config.input.step.dt = Some(1e-9);
    let err = pipeline::refine(&config, &Quiet).unwrap_err();
    assert_eq!(err.exit_code(), 2);
    let msg = err.to_string();
    assert!(msg.contains("--dt") && msg.contains("1e-5"), "{msg}");
}

/// Parses `args` as the flags of a command whose config is `C` (the command line's parser).
fn flags<C: clap::Args>(args: &[&str]) -> C {
    #[derive(clap::Parser)]
    struct Cmd<C: clap::Args> {
        #[command(flatten)]
        config: C,
    }
    let argv = std::iter::once("cmd").chain(args.iter().copied());
    <Cmd<C> as clap::Parser>::try_parse_from(argv)
        .unwrap()
        .config
}

#[test]
fn a_refine_config_from_keys_is_the_one_from_the_same_flags() {
    let from_flags: RefineConfig = flags(&[
        "out/x",
        "--top",
        "7",
        "--method",
        "penalty",
        "--check-samples",
        "500",
        "--check-box",
        "0.02",
        "--polish",
        "on",
        "--cross-seeds",
        "2",
        "--no-handout",
        "--dt",
        "0.003",
        "--threads",
        "1",
        "--allow-incomplete",
    ]);
    let from_keys: RefineConfig = serde_json::from_value(serde_json::json!({
        "dataset": "out/x",
        "top": 7,
        "method": "penalty",
        "check_samples": 500,
        "check_box": 0.02,
        "polish": true,
        "cross_seeds": 2,
        "handout": false,
        "dt_s": 0.003,
        "threads": 1,
        "allow_incomplete": true,
    }))
    .unwrap();
    assert_eq!(from_flags, from_keys);
    assert_eq!(from_keys.options.method, Method::Penalty);
    assert!(from_keys.options.polish(), "given, over the penalty preset");
    // Defaults are the same both ways too.
    let bare: RefineConfig = flags(&["out/x"]);
    assert_eq!(bare, RefineConfig::of(Path::new("out/x")));
    let keys: RefineConfig =
        serde_json::from_value(serde_json::json!({"dataset": "out/x"})).unwrap();
    assert_eq!(bare, keys);
}

#[test]
fn a_robust_config_from_keys_is_the_one_from_the_same_flags() {
    let from_flags: RobustConfig = flags(&[
        "out/x",
        "--gauge-psi",
        "0.5",
        "--cr-rel",
        "0.1",
        "--draws",
        "1000",
        "--no-trade-off",
        "--no-parts",
        "--seed",
        "3",
    ]);
    let from_keys: RobustConfig = serde_json::from_value(serde_json::json!({
        "dataset": "out/x",
        "gauge_psi": 0.5,
        "cr_rel": 0.1,
        "draws": 1000,
        "trade_off": false,
        "parts": false,
        "seed": 3,
    }))
    .unwrap();
    assert_eq!(from_flags, from_keys);
    let bare: RobustConfig = flags(&["out/x"]);
    assert_eq!(bare, RobustConfig::of(Path::new("out/x")));
}

#[test]
fn the_run_and_parts_configs_defaults_are_their_flags_defaults() {
    let bare: pipeline::RunConfig = flags(&[]);
    assert_eq!(bare, pipeline::RunConfig::default());
    let bare: pipeline::PartsConfig = flags(&[]);
    assert_eq!(bare, pipeline::PartsConfig::default());
    let keys: pipeline::RunConfig = serde_json::from_value(serde_json::json!({})).unwrap();
    assert_eq!(keys, pipeline::RunConfig::default());
}
