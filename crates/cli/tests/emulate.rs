//! The whole stack over a real pseudo-terminal, as a user runs it:
//! `crosstrack emulate` serves the emulated robot, `crosstrack run --port`
//! runs the controller against it, and the result is compared with the
//! in-process register-level run of the same scenario.
//!
//! The tolerance is zero: the emulator moves only when the controller
//! advances its time, every request is executed exactly once, and the truth
//! travels as the bits of its `f32`s, so the two runs compute the same
//! numbers — `metrics.json` and `trace.csv` are compared for equality.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

// 20 s of MRAC identify C_R, but not certainly enough to store it: the
// comparison is of the whole pipeline, so that is accepted here.
// 20 s of identification is too short for the joint estimator to converge;
// its final estimate is applied anyway so the runs test the link.
const SCENARIO: &str = "seed = 3\n\
[identify]\nduration_s = 20.0\nrequired = false\napply_unconverged = true\n\
[drive]\ndistance_mm = 1000.0\nruns = 2\n";

fn crosstrack() -> Command {
    Command::new(env!("CARGO_BIN_EXE_crosstrack"))
}

/// The emulator process, killed when the test ends however it ends.
struct Emulator(Child);

impl Drop for Emulator {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn emulate(scenario: &Path, link: &Path) -> Emulator {
    let child = crosstrack()
        .args(["emulate", scenario.to_str().unwrap(), "--link"])
        .arg(link)
        .arg("--quiet")
        .stdout(Stdio::null())
        .stderr(Stdio::inherit())
        .spawn()
        .unwrap();
    let emulator = Emulator(child);
    let start = Instant::now();
    while fs::symlink_metadata(link).is_err() {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "the emulator made no link"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    emulator
}

fn run(scenario: &Path, out: &Path, port: Option<&Path>) -> std::process::Output {
    let mut cmd = crosstrack();
    cmd.args(["run", scenario.to_str().unwrap(), "--out"])
        .arg(out)
        .arg("--quiet");
    if let Some(port) = port {
        cmd.arg("--port").arg(port);
    }
    cmd.output().unwrap()
}

fn metrics(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&fs::read_to_string(dir.join("metrics.json")).unwrap()).unwrap()
}

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let path = dir.join(name);
    fs::write(&path, text).unwrap();
    path
}

#[test]
fn a_run_over_the_pty_equals_the_in_process_register_level_run() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "s.toml", SCENARIO);
    let register = write(
        dir.path(),
        "r.toml",
        &format!("{SCENARIO}[stack]\nlevel = \"register\"\n"),
    );
    let link = dir.path().join("tty");
    let _emulator = emulate(&scenario, &link);

    let over_pty = dir.path().join("pty");
    let o = run(&scenario, &over_pty, Some(&link));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let in_process = dir.path().join("in-process");
    let o = run(&register, &in_process, None);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    let m = metrics(&over_pty);
    assert_eq!(m, metrics(&in_process));
    assert_eq!(
        fs::read(over_pty.join("trace.csv")).unwrap(),
        fs::read(in_process.join("trace.csv")).unwrap()
    );
    // And the run is the physics, not an empty file that equals another.
    let c_r = m["c_r_identified"].as_f64().unwrap();
    assert!(
        (c_r - m["c_r_true"].as_f64().unwrap()).abs() < 2e-3,
        "{c_r}"
    );
    assert_eq!(m["runs"].as_array().unwrap().len(), 2);

    // The emulator outlives its client: a second controller is reset onto
    // the same seeds and gets the same result.
    let again = dir.path().join("again");
    let o = run(&scenario, &again, Some(&link));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(metrics(&again), m);
}

#[test]
fn a_missing_port_is_a_clear_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "s.toml", SCENARIO);
    let out = dir.path().join("out");
    let port = dir.path().join("no-such-tty");
    let o = run(&scenario, &out, Some(&port));
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("no-such-tty"), "{err}");
    assert!(!out.exists());
}

#[test]
fn emulate_refuses_to_replace_a_regular_file() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "s.toml", SCENARIO);
    let precious = write(dir.path(), "precious", "mine");
    let o = crosstrack()
        .args(["emulate", scenario.to_str().unwrap(), "--link"])
        .arg(&precious)
        .output()
        .unwrap();
    assert!(!o.status.success());
    assert!(String::from_utf8_lossy(&o.stderr).contains("not a symlink"));
    assert_eq!(fs::read_to_string(&precious).unwrap(), "mine");
}

fn terminate(emulator: &mut Emulator) -> std::process::ExitStatus {
    let pid = emulator.0.id().to_string();
    assert!(
        Command::new("kill")
            .args(["-TERM", &pid])
            .status()
            .unwrap()
            .success()
    );
    emulator.0.wait().unwrap()
}

#[test]
fn a_run_against_another_robot_or_with_faults_the_link_cannot_carry_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    let robot = write(dir.path(), "robot.toml", "[plant]\nr_r_mm = 146.438\n");
    let link = dir.path().join("tty");
    let _emulator = emulate(&robot, &link);
    // The controller's scenario has another right radius: its runs would be
    // scored against the wrong truth (it said c_r_true 1.00685 for a robot of 1.003).
    let other = write(
        dir.path(),
        "other.toml",
        &format!("{SCENARIO}[plant]\nr_r_mm = 147.0\n"),
    );
    let out = dir.path().join("out");
    let o = run(&other, &out, Some(&link));
    assert_eq!(o.status.code(), Some(2));
    let e = String::from_utf8_lossy(&o.stderr);
    assert!(
        e.contains("another robot") && e.contains("1.00300") && e.contains("1.00685"),
        "{e}"
    );
    assert!(!out.exists());
    for fault in ["bus_error_rate = 0.01", "power_cut_at_s = 1.0"] {
        let faulted = write(
            dir.path(),
            "faulted.toml",
            &format!("{SCENARIO}[faults]\n{fault}\n"),
        );
        let o = run(&faulted, &out, Some(&link));
        assert_eq!(o.status.code(), Some(2), "{fault}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(e.contains("cannot apply over a link"), "{fault}: {e}");
    }
    // The emulator refuses faults of its own: it would silently not inject them.
    let o = crosstrack()
        .args([
            "emulate",
            write(dir.path(), "ef.toml", "[faults]\nsonar_dropout = 0.1\n")
                .to_str()
                .unwrap(),
            "--link",
        ])
        .arg(dir.path().join("tty2"))
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("[faults]"));
}

#[test]
fn the_link_is_never_put_over_someone_else_s_and_is_removed_on_exit() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = write(dir.path(), "s.toml", SCENARIO);
    // A user's symlink to a file: left alone.
    let mine = write(dir.path(), "mine.txt", "mine");
    let user_link = dir.path().join("user-link");
    std::os::unix::fs::symlink(&mine, &user_link).unwrap();
    let o = crosstrack()
        .args(["emulate", scenario.to_str().unwrap(), "--link"])
        .arg(&user_link)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert_eq!(fs::read_link(&user_link).unwrap(), mine);

    // A live link: a second emulator does not take it over.
    let link = dir.path().join("tty");
    let mut first = emulate(&scenario, &link);
    let target = fs::read_link(&link).unwrap();
    let o = crosstrack()
        .args(["emulate", scenario.to_str().unwrap(), "--link"])
        .arg(&link)
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr).contains("live link"),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(fs::read_link(&link).unwrap(), target);

    // SIGTERM: the emulator removes its link.
    let status = terminate(&mut first);
    assert_eq!(status.code(), Some(130));
    assert!(
        fs::symlink_metadata(&link).is_err(),
        "the link was left behind"
    );

    // A dangling link to a pseudo-terminal (an emulator killed with
    // SIGKILL) is replaced.
    std::os::unix::fs::symlink("/dev/pts/999999", &link).unwrap();
    let mut second = emulate_replacing(&scenario, &link);
    assert_ne!(fs::read_link(&link).unwrap(), Path::new("/dev/pts/999999"));
    terminate(&mut second);
}

/// As [`emulate`], waiting for `link` to change from what it is.
fn emulate_replacing(scenario: &Path, link: &Path) -> Emulator {
    let before = fs::read_link(link).ok();
    let child = crosstrack()
        .args(["emulate", scenario.to_str().unwrap(), "--link"])
        .arg(link)
        .arg("--quiet")
        .stdout(Stdio::null())
        .spawn()
        .unwrap();
    let emulator = Emulator(child);
    let start = Instant::now();
    while fs::read_link(link).ok() == before {
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "the emulator made no link"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    emulator
}
