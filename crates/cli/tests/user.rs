//! What a new user hits, each as they would hit it: the binary run on
//! scenario files, its exit status, its messages and what it leaves on
//! disk (issue 13's cases, one test each).

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

fn crosstrack() -> Command {
    Command::new(env!("CARGO_BIN_EXE_crosstrack"))
}

fn run(args: &[&str]) -> Output {
    crosstrack().args(args).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    fs::write(&p, text).unwrap();
    p
}

/// A job of a second or so in a debug build: no identification, one short run.
const FAST: &str = "[drive]\nmode = \"cross_coupled\"\ndistance_mm = 300.0\nruns = 1\n";

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn implausible_values_are_refused_with_file_key_value_and_range() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out");
    for (text, key, range) in [
        (
            "[controller]\nperiod_ms = 0.001\n",
            "controller.period_ms",
            "[1, 1000] ms",
        ),
        ("[drive]\nruns = 10000000\n", "drive.runs", "[1, 1e6]"),
        (
            "[identify]\nduration_s = 1e9\n",
            "identify.duration_s",
            "(0, 86400] s",
        ),
        (
            "[drive]\ndistance_mm = 1e12\n",
            "drive.distance_mm",
            "(0, 1e6] mm",
        ),
        (
            "[sonar]\nnoise_deg = 100.0\n",
            "sonar.noise_deg",
            "[0, 10] deg",
        ),
        (
            "[plant]\ngauge_mm = 1e30\n",
            "plant.gauge_mm",
            "[50, 5000] mm",
        ),
        (
            "[plant]\nmass_kg = 1e-30\n",
            "plant.mass_kg",
            "[1, 20000] kg",
        ),
        ("[controller]\nkp = 1e30\n", "controller.kp", "[0, 100]"),
        ("[plant]\nr_r_mm = 300.0\n", "plant.r_r_mm", "[0.9, 1.1]"),
    ] {
        let file = write(dir.path(), "bad.toml", text);
        let o = run(&["run", s(&file), "--out", s(&out), "-q"]);
        assert_eq!(o.status.code(), Some(2), "{text}");
        let e = stderr(&o);
        assert!(
            e.contains("bad.toml") && e.contains(&format!("`{key}`")) && e.contains(range),
            "{text}: {e}"
        );
        assert!(!out.exists(), "{text}: nothing may be written");
    }
}

#[test]
fn flags_are_blamed_not_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "fast.toml", FAST);
    let out = dir.path().join("out");
    let o = run(&["run", s(&file), "--out", s(&out), "--runs", "0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).starts_with("error: --runs 0: "),
        "{}",
        stderr(&o)
    );
    let o = run(&[
        "run",
        s(&file),
        "--out",
        s(&out),
        "--port",
        "/dev/null",
        "--baud",
        "0",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--baud"), "{}", stderr(&o));
    for seeds in ["0", "1"] {
        let o = run(&["paper", "--out", s(&out), "--seeds", seeds]);
        assert_eq!(o.status.code(), Some(2), "--seeds {seeds}");
        assert!(stderr(&o).contains("at least 2 seeds"), "{}", stderr(&o));
    }
    assert!(!out.exists());
}

#[test]
fn a_job_over_its_limits_is_refused_before_it_runs_with_the_numbers() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "big.toml", "[drive]\nruns = 100000\n");
    let out = dir.path().join("out");
    let o = run(&["run", s(&file), "--out", s(&out)]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("of robot time")
            && e.contains("drive.runs 100000")
            && e.contains("--max-robot-hours"),
        "{e}"
    );
    assert!(!out.exists());
    // Long runs make a big trace: the way out is named.
    let file = write(
        dir.path(),
        "long.toml",
        "[drive]\ndistance_mm = 1e6\nruns = 200\n",
    );
    let o = run(&[
        "run",
        s(&file),
        "--out",
        s(&out),
        "--max-robot-hours",
        "1e6",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--no-trace"), "{}", stderr(&o));
}

#[test]
fn no_trace_and_no_plots_write_only_the_metrics() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "fast.toml", FAST);
    let out = dir.path().join("out");
    let o = run(&[
        "run",
        s(&file),
        "--out",
        s(&out),
        "--no-trace",
        "--no-plots",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let mut names: Vec<String> = fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    assert_eq!(names, ["metrics.json", "scenario.toml"]);
}

#[test]
fn many_runs_are_plotted_as_percentile_bands() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(
        dir.path(),
        "many.toml",
        "[drive]\nmode = \"cross_coupled\"\ndistance_mm = 200.0\nruns = 12\n",
    );
    let out = dir.path().join("out");
    let o = run(&["run", s(&file), "--out", s(&out), "--no-trace", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let svg = fs::read_to_string(out.join("drive_contour.svg")).unwrap();
    assert!(
        svg.contains("all 12 runs") && svg.contains("median"),
        "a summary, not 12 lines"
    );
    assert!(!svg.contains("run 11"));
    // No tick label is a negative zero.
    assert!(!svg.contains(">-0<") && !svg.contains(">-0.0<"));
}

#[test]
fn a_non_empty_out_is_refused_unless_force_which_replaces_it_whole() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "fast.toml", FAST);
    let out = dir.path().join("out");
    fs::create_dir(&out).unwrap();
    fs::write(out.join("old_plot.png"), "stale").unwrap();
    let o = run(&["run", s(&file), "--out", s(&out), "-q"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--force"), "{}", stderr(&o));
    assert_eq!(
        fs::read_to_string(out.join("old_plot.png")).unwrap(),
        "stale"
    );
    let o = run(&["run", s(&file), "--out", s(&out), "-q", "--force"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(out.join("metrics.json").exists());
    assert!(
        !out.join("old_plot.png").exists(),
        "old files never stay beside new metrics"
    );
    // An empty directory is fine.
    let empty = dir.path().join("empty");
    fs::create_dir(&empty).unwrap();
    assert!(
        run(&["run", s(&file), "--out", s(&empty), "-q"])
            .status
            .success()
    );
}

#[test]
fn an_unwritable_out_is_found_before_the_job() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "fast.toml", FAST);
    let not_a_dir = write(dir.path(), "file", "x");
    // The port does not exist either: the --out is what is reported, so it
    // was checked before the job tried the port.
    let out = not_a_dir.join("out");
    let o = run(&[
        "run",
        s(&file),
        "--out",
        s(&out),
        "--port",
        "/nonexistent-tty",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--out") && !stderr(&o).contains("nonexistent-tty"),
        "{}",
        stderr(&o)
    );
}

fn partials(dir: &Path) -> Vec<String> {
    fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".partial-") || n.contains(".old-"))
        .collect()
}

#[test]
fn ctrl_c_removes_the_partial_output_and_a_killed_run_s_is_removed_next_time() {
    let dir = tempfile::tempdir().unwrap();
    // Long enough to be interrupted in the middle.
    let file = write(
        dir.path(),
        "long.toml",
        "[drive]\nmode = \"cross_coupled\"\nruns = 2000\n",
    );
    let out = dir.path().join("out");
    let mut child = crosstrack()
        .args(["run", s(&file), "--out", s(&out), "-q"])
        .spawn()
        .unwrap();
    let start = Instant::now();
    while partials(dir.path()).is_empty() {
        assert!(
            start.elapsed() < Duration::from_secs(30),
            "no staging directory appeared"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(130));
    assert!(
        partials(dir.path()).is_empty(),
        "{:?}",
        partials(dir.path())
    );
    assert!(!out.exists());

    // A staging directory of a process that no longer exists (SIGKILL)
    // is removed by the next run beside it.
    let stale = dir.path().join(".out.partial-4000000");
    fs::create_dir(&stale).unwrap();
    fs::write(stale.join("trace.csv"), "t_s").unwrap();
    let fast = write(dir.path(), "fast.toml", FAST);
    assert!(
        run(&["run", s(&fast), "--out", s(&out), "-q"])
            .status
            .success()
    );
    assert!(!stale.exists());
}

#[test]
fn a_run_whose_identification_gives_nothing_usable_fails_with_1_unless_accepted() {
    let dir = tempfile::tempdir().unwrap();
    // 3 s along the wall: nothing certain enough to store.
    let text = "[identify]\nduration_s = 3.0\n[drive]\ndistance_mm = 200.0\nruns = 1\n";
    let file = write(dir.path(), "short_id.toml", text);
    let out = dir.path().join("out");
    let o = run(&["run", s(&file), "--out", s(&out), "-q"]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("no usable C_R"), "{}", stderr(&o));
    let m: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(out.join("metrics.json")).unwrap()).unwrap();
    assert_eq!(m["identification"]["usable"], false);
    assert_eq!(
        m["c_r_used"], 1.0,
        "the outputs are written, and say what was used"
    );
    let accepted = write(
        dir.path(),
        "accepted.toml",
        "[identify]\nduration_s = 3.0\nrequired = false\n[drive]\ndistance_mm = 200.0\nruns = 1\n",
    );
    let o = run(&[
        "run",
        s(&accepted),
        "--out",
        s(&dir.path().join("out2")),
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
}

#[test]
fn a_short_soak_passes_its_checks_and_says_so_in_json() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(
        dir.path(),
        "fast_soak.toml",
        "[identify]\nduration_s = 5.0\n[drive]\ndistance_mm = 200.0\nruns = 1\n",
    );
    let out = dir.path().join("soak");
    let o = run(&[
        "soak",
        s(&file),
        "--hours",
        "0.005",
        "--out",
        s(&out),
        "--json",
        "-q",
    ]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let v: serde_json::Value =
        serde_json::from_str(String::from_utf8_lossy(&o.stdout).trim()).unwrap();
    assert_eq!(v["non_finite"], 0);
    assert!(v["missions"].as_u64().unwrap() >= 1);
    assert!(out.join("soak.json").exists());
    let o = run(&[
        "soak",
        "--hours",
        "5000",
        "--out",
        s(&dir.path().join("big")),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--max-robot-hours"), "{}", stderr(&o));
}

#[test]
fn json_summary_and_log_levels() {
    let dir = tempfile::tempdir().unwrap();
    let file = write(dir.path(), "fast.toml", FAST);
    let o = run(&[
        "run",
        s(&file),
        "--out",
        s(&dir.path().join("a")),
        "--json",
        "-q",
    ]);
    assert!(o.status.success());
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert_eq!(stdout.lines().count(), 1, "{stdout}");
    let v: serde_json::Value = serde_json::from_str(stdout.trim()).unwrap();
    assert_eq!(v["runs"], 1);
    assert!(
        stderr(&o).is_empty(),
        "-q: nothing on stderr: {}",
        stderr(&o)
    );
    let o = run(&["run", s(&file), "--out", s(&dir.path().join("b")), "-v"]);
    assert!(
        stderr(&o).contains("robot time"),
        "-v logs the job: {}",
        stderr(&o)
    );
    let o = crosstrack()
        .args(["run", s(&file), "--out", s(&dir.path().join("c"))])
        .env("RUST_LOG", "info")
        .output()
        .unwrap();
    assert!(
        stderr(&o).contains("robot time"),
        "RUST_LOG is honoured: {}",
        stderr(&o)
    );
}

#[test]
fn scenario_defaults_is_the_complete_commented_default_scenario() {
    let o = run(&["scenario", "--defaults"]);
    assert!(o.status.success());
    let text = String::from_utf8(o.stdout).unwrap();
    assert!(
        text.contains("gauge_mm = 600.0  # mm; [50, 5000]"),
        "{text}"
    );
    let dir = tempfile::tempdir().unwrap();
    // It is a scenario the tool reads (run with a few keys changed, fast).
    let edited = text
        .replace("runs = 10 ", "runs = 1 ")
        .replace("mode = \"hybrid\"", "mode = \"cross_coupled\"")
        .replace("distance_mm = 4000.0", "distance_mm = 200.0");
    let fast = write(dir.path(), "fast.toml", &edited);
    let o = run(&[
        "run",
        s(&fast),
        "--out",
        s(&dir.path().join("out")),
        "-q",
        "--no-plots",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn the_shipped_example_scenarios_are_valid() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/scenarios");
    let mut n = 0;
    for entry in fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            loads(&path);
            n += 1;
        }
    }
    assert!(
        n >= 5,
        "the paper's default, a faulted run, the register stack, a bridged pair"
    );
}

/// A scenario is valid when `run` gets past loading it: an --out that
/// exists as a file makes it stop right after, with status 2 naming --out.
fn loads(path: &Path) {
    let dir = tempfile::tempdir().unwrap();
    let blocker = write(dir.path(), "blocker", "x");
    let o = run(&["run", s(path), "--out", s(&blocker)]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--out"),
        "{}: {}",
        path.display(),
        stderr(&o)
    );
}

#[test]
fn export_ros_writes_diff_drive_controller_parameters_in_si() {
    let dir = tempfile::tempdir().unwrap();
    let cal = write(
        dir.path(),
        "calibration.json",
        r#"{"c_r": 1.003, "c_r_std": 2.5e-4, "gauge_mm": 660.0, "gauge_std_mm": 1.0, "d_r_mm": null, "d_l_mm": null, "written_by": "calibrate"}"#,
    );
    let o = run(&["export", "--ros", s(&cal)]);
    assert!(o.status.success(), "{}", stderr(&o));
    let yaml = String::from_utf8(o.stdout).unwrap();
    let get = |k: &str| -> f64 {
        yaml.lines()
            .find_map(|l| l.trim().strip_prefix(&format!("{k}: ")))
            .unwrap()
            .parse()
            .unwrap()
    };
    assert!((get("wheel_separation") - 0.660).abs() < 1e-9);
    assert!(
        (get("right_wheel_radius_multiplier") / get("left_wheel_radius_multiplier") - 1.003).abs()
            < 1e-5
    );
    assert!(yaml.contains("diff_drive_controller:\n  ros__parameters:"));
    // From a run's metrics.json: the nominal gauge when none was identified.
    let fast = write(
        dir.path(),
        "fast.toml",
        "[identify]\nduration_s = 5.0\nrequired = false\nidentifier = \"rls\"\n[drive]\ndistance_mm = 200.0\nruns = 1\n",
    );
    let out = dir.path().join("out");
    assert!(
        run(&[
            "run",
            s(&fast),
            "--out",
            s(&out),
            "-q",
            "--no-plots",
            "--no-trace"
        ])
        .status
        .success()
    );
    let o = run(&["export", "--ros", s(&out.join("metrics.json"))]);
    let yaml = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(
        yaml.contains("wheel_separation: 0.600000"),
        "{yaml}{}",
        stderr(&o)
    );
    let o = run(&["export", "--ros", s(&fast)]);
    assert_eq!(o.status.code(), Some(2));
}
