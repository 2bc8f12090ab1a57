//! Instructions per call of each control step on the host, counted by
//! callgrind (deterministic: the same count on every run of the same binary,
//! whatever else the machine does), next to two controllers of the `pid`
//! crate (one per track) measured in the same run.
//!
//! ```sh
//! cargo bench -p crosstrack-core --bench insn              # the table
//! cargo bench -p crosstrack-core --bench insn -- --check   # and fail on a missed target
//! ```
//!
//! The binary runs itself under `valgrind --tool=callgrind` with `--child`;
//! the child calls each measured step many times through an
//! `#[inline(never)]` wrapper (`insn_*`), and the parent reads the wrappers'
//! inclusive instruction counts and call counts from callgrind's output.
//! A figure is the mean over all calls of a wrapper, the wrapper's own call
//! and return included (a handful of instructions, the same for `pid`).
//! The inputs vary from call to call (through `black_box`), so nothing is
//! folded at compile time; the sequences keep each step on its ordinary
//! path (the identifiers adapting, the loop coupling a constant reference).
//! Counts are x86-64 instructions of the bench profile; the Cortex-M4F
//! figures come from QEMU (`examples/firmware/tools/figures.sh`).

use std::collections::HashMap;
use std::hint::black_box;
use std::process::{Command, ExitCode};

use crosstrack_core::Result;
use crosstrack_core::cross_coupling::{
    Compensation, CouplingStep, CrossCoupledPi, CrossCouplingConfig,
};
use crosstrack_core::dead_reckoning::{DeadReckoning, Pose};
use crosstrack_core::identifier::{Estimate, Heading, Identifier, IdentifierInput};
use crosstrack_core::mrac::{Mrac, MracConfig};
use crosstrack_core::orientation_model::OrientationModel;
use crosstrack_core::rls::{Rls, RlsConfig};
use crosstrack_core::supervisor::{
    Supervisor, SupervisorConfig, SupervisorInput, SupervisorStep, TimedHeading,
};
use crosstrack_core::time::{Duration, Instant};
use crosstrack_core::track_geometry::{EstimatorConfig, GeometryEstimator, Measurement};
use crosstrack_core::tracks::Tracks;

/// Calls of each wrapper.
const CALLS: u32 = 2_000;
const DT: Duration = Duration::from_millis(30);

/// What is measured: the wrapper's name, what it is, and the target
/// (instructions per call) where there is one.
const ROWS: &[(&str, &str, Option<u32>)] = &[
    (
        "insn_pid_pair",
        "two `pid` 4.0 controllers (P + I, one per track)",
        None,
    ),
    (
        "insn_cross_coupled_step",
        "cross-coupled step (constant reference)",
        Some(90),
    ),
    (
        "insn_cross_coupled_new_reference",
        "cross-coupled step (reference changing every step)",
        None,
    ),
    ("insn_rls_update", "RLS update", Some(120)),
    ("insn_mrac_update", "MRAC update", Some(400)),
    ("insn_dead_reckoning_step", "dead-reckoning step", Some(110)),
    (
        "insn_supervisor_fixed",
        "supervisor step (Fixed)",
        Some(150),
    ),
    (
        "insn_supervisor_identifying",
        "supervisor step (identifying or converged, MRAC; mean over ticks)",
        None,
    ),
    (
        "insn_geometry_advance",
        "joint estimator: advance (one control period)",
        None,
    ),
    (
        "insn_geometry_measure",
        "joint estimator: measure (one heading)",
        None,
    ),
];

#[inline(never)]
fn insn_pid_pair(pair: &mut [pid::Pid<f32>; 2], measured: Tracks<f32>) -> (f32, f32) {
    let [l, r] = pair;
    let l = l.next_control_output(measured.left);
    let r = r.next_control_output(measured.right);
    (l.output, r.output)
}

#[inline(never)]
fn insn_cross_coupled_step(
    pi: &mut CrossCoupledPi,
    reference: Tracks<f32>,
    measured: Tracks<f32>,
) -> Result<CouplingStep> {
    pi.step(reference, measured, DT)
}

#[inline(never)]
fn insn_cross_coupled_new_reference(
    pi: &mut CrossCoupledPi,
    reference: Tracks<f32>,
    measured: Tracks<f32>,
    dt: Duration,
) -> Result<CouplingStep> {
    // `dt` a parameter: otherwise the compiler merges this wrapper with the one above.
    pi.step(reference, measured, dt)
}

#[inline(never)]
fn insn_rls_update(rls: &mut Rls, input: &IdentifierInput) -> Result<Estimate> {
    rls.update(input)
}

#[inline(never)]
fn insn_mrac_update(mrac: &mut Mrac, input: &IdentifierInput) -> Result<Estimate> {
    mrac.update(input)
}

#[inline(never)]
fn insn_dead_reckoning_step(odo: &mut DeadReckoning, distance: Tracks<f32>) -> Result<Pose> {
    odo.advance(distance)
}

#[inline(never)]
fn insn_supervisor_fixed(
    s: &mut Supervisor<Mrac>,
    input: &SupervisorInput,
) -> Result<SupervisorStep> {
    s.step(input)
}

#[inline(never)]
fn insn_supervisor_identifying(
    s: &mut Supervisor<Mrac>,
    input: SupervisorInput,
) -> Result<SupervisorStep> {
    // The input by value: otherwise the compiler merges this wrapper with the one above.
    s.step(&input)
}

#[inline(never)]
fn insn_geometry_advance(g: &mut GeometryEstimator, d: Tracks<f32>) -> Result<()> {
    g.advance(d, DT)
}

#[inline(never)]
fn insn_geometry_measure(g: &mut GeometryEstimator, h: Heading) -> Result<Measurement> {
    g.measure(h)
}

/// A heading sequence that keeps the identifiers adapting: a slow ramp with
/// a small deterministic wobble, reset before it leaves the valid range.
fn heading(n: u32) -> Heading {
    let k = n % 10_000;
    #[allow(clippy::cast_precision_loss)]
    let rad = 1e-4 * k as f32 + 1e-3 * ((k % 7) as f32 - 3.0);
    Heading {
        rad,
        std_rad: 1.7e-3,
    }
}

fn identifier_input(n: u32) -> IdentifierInput {
    IdentifierInput {
        dt: Duration::from_millis(500),
        u_rad_s: 0.073,
        heading: Some(heading(n)),
    }
}

/// Track speeds that wobble around 100 mm/s (mm/s).
fn measured(n: u32) -> Tracks<f32> {
    #[allow(clippy::cast_precision_loss)]
    let w = ((n % 13) as f32 - 6.0) * 0.1;
    Tracks::new(100.0 + w, 100.0 - 0.5 * w)
}

fn coupling() -> CrossCoupledPi {
    CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY).expect("defaults")
}

fn supervisor_input(n: u32) -> SupervisorInput {
    let now = Instant::from_micros(u64::from(n + 1) * 30_000);
    SupervisorInput {
        now,
        reference: Tracks::both(20.0),
        measured: measured(n).scale(0.2),
        heading: Some(TimedHeading {
            at: now,
            heading: heading(n / 17),
        }),
    }
}

/// Runs every workload; callgrind counts them.
fn child() {
    let mut pair = [
        pid::Pid::new(100.0_f32, 600.0),
        pid::Pid::new(100.0_f32, 600.0),
    ];
    for p in &mut pair {
        p.p(0.3, 600.0).i(0.09, 200.0);
    }
    for n in 0..CALLS {
        black_box(insn_pid_pair(black_box(&mut pair), black_box(measured(n))));
    }

    let mut pi = coupling();
    for n in 0..CALLS {
        let out = insn_cross_coupled_step(
            black_box(&mut pi),
            black_box(Tracks::both(100.0)),
            black_box(measured(n)),
        );
        black_box(out.map(|s| s.command_mm_s)).ok();
    }
    let mut pi = coupling();
    for n in 0..CALLS {
        #[allow(clippy::cast_precision_loss)]
        let reference = Tracks::new(100.0, 100.0 + (n % 5) as f32);
        let out = insn_cross_coupled_new_reference(
            black_box(&mut pi),
            black_box(reference),
            black_box(measured(n)),
            black_box(DT),
        );
        black_box(out.map(|s| s.command_mm_s)).ok();
    }

    let mut rls = Rls::new(RlsConfig::default()).expect("defaults");
    for n in 0..CALLS {
        black_box(insn_rls_update(
            black_box(&mut rls),
            black_box(&identifier_input(n)),
        ))
        .ok();
    }
    let mut mrac = Mrac::new(MracConfig::default()).expect("defaults");
    for n in 0..CALLS {
        black_box(insn_mrac_update(
            black_box(&mut mrac),
            black_box(&identifier_input(n)),
        ))
        .ok();
    }

    // A heading away from 0, where `sinf`/`cosf` would take their tiny-angle shortcut.
    let mut odo = DeadReckoning::new(600.0, Pose::new(0.0, 0.0, 0.7)).expect("valid");
    for n in 0..CALLS {
        // 30 ms at about 100 mm/s, curving a little either way.
        let d = measured(n).scale(0.03);
        black_box(insn_dead_reckoning_step(black_box(&mut odo), black_box(d))).ok();
    }

    let model = OrientationModel::PAPER;
    let config = SupervisorConfig::default();
    let c = Compensation::with_c_r(1.003).expect("valid");
    let mrac = || Mrac::new(MracConfig::default()).expect("defaults");
    let mut fixed = Supervisor::fixed(config, model, coupling(), mrac(), c).expect("valid");
    for n in 0..CALLS {
        let out = insn_supervisor_fixed(black_box(&mut fixed), black_box(&supervisor_input(n)));
        black_box(out.map(|s| s.coupling.command_mm_s)).ok();
    }
    // Identifying, then converged and refining, never fixed.
    let refining = SupervisorConfig {
        refine_for: None,
        ..config
    };
    let mut identifying =
        Supervisor::identifying(refining, model, coupling(), mrac()).expect("valid");
    for n in 0..CALLS {
        let out = insn_supervisor_identifying(
            black_box(&mut identifying),
            black_box(supervisor_input(n)),
        );
        black_box(out.map(|s| s.coupling.command_mm_s)).ok();
    }

    let mut g = GeometryEstimator::new(EstimatorConfig::new(600.0)).expect("defaults");
    for n in 0..CALLS {
        // An arc and a straight by turns, so that both gains are observed.
        let d = if n % 40 < 20 {
            Tracks::new(2.0, 4.0)
        } else {
            measured(n).scale(0.03)
        };
        black_box(insn_geometry_advance(black_box(&mut g), black_box(d))).ok();
        if n % 17 == 0 {
            #[allow(clippy::cast_precision_loss)]
            let h = Heading {
                rad: 0.1 * (n as f32 / 17.0 / 40.0).sin(),
                std_rad: 2e-3,
            };
            black_box(insn_geometry_measure(black_box(&mut g), black_box(h))).ok();
        }
    }
}

/// Inclusive instruction counts and call counts per function, from a
/// callgrind output written with `--compress-strings=no --compress-pos=no`.
fn parse(text: &str) -> HashMap<String, (u64, u64)> {
    let mut out: HashMap<String, (u64, u64)> = HashMap::new();
    let mut current = String::new();
    let mut callee = String::new();
    let mut pending_calls: Option<u64> = None;
    for line in text.lines() {
        if let Some(name) = line.strip_prefix("fn=") {
            current = name.to_owned();
        } else if let Some(name) = line.strip_prefix("cfn=") {
            callee = name.to_owned();
        } else if let Some(rest) = line.strip_prefix("calls=") {
            pending_calls = rest.split_whitespace().next().and_then(|c| c.parse().ok());
        } else if line.starts_with(|c: char| c.is_ascii_digit() || c == '+' || c == '-' || c == '*')
        {
            let cost: u64 = line
                .split_whitespace()
                .nth(1)
                .and_then(|c| c.parse().ok())
                .unwrap_or(0);
            out.entry(current.clone()).or_default().0 += cost;
            if let Some(calls) = pending_calls.take() {
                out.entry(callee.clone()).or_default().1 += calls;
            }
        }
    }
    out
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().collect();
    if args.iter().any(|a| a == "--child") {
        child();
        return ExitCode::SUCCESS;
    }
    let check = args.iter().any(|a| a == "--check");
    let exe = std::env::current_exe().expect("the bench binary's path");
    let out_file =
        std::env::temp_dir().join(format!("crosstrack-insn-{}.callgrind", std::process::id()));
    let status = Command::new("valgrind")
        .arg("--tool=callgrind")
        .arg(format!("--callgrind-out-file={}", out_file.display()))
        .args(["--compress-strings=no", "--compress-pos=no", "--quiet"])
        .arg(&exe)
        .arg("--child")
        .status();
    match status {
        Ok(s) if s.success() => {}
        Ok(s) => {
            eprintln!("insn: the callgrind run failed ({s})");
            return ExitCode::FAILURE;
        }
        Err(e) => {
            eprintln!(
                "insn: cannot run valgrind ({e}); install it (Debian: apt-get install valgrind)"
            );
            return ExitCode::FAILURE;
        }
    }
    let text = std::fs::read_to_string(&out_file).expect("callgrind's output");
    let _ = std::fs::remove_file(&out_file);
    let counts = parse(&text);

    println!("instructions per call (x86-64, bench profile; callgrind, mean over {CALLS} calls)\n");
    println!("| step | instructions | target | |");
    println!("|---|---|---|---|");
    let mut missed = 0;
    let mut base = None;
    for &(wrapper, what, target) in ROWS {
        let found: Vec<_> = counts
            .iter()
            .filter(|(name, _)| name.split("::").any(|part| part == wrapper))
            .collect();
        let &[(_, &(cost, calls))] = found.as_slice() else {
            eprintln!(
                "insn: expected one function named {wrapper}, found {}",
                found.len()
            );
            return ExitCode::FAILURE;
        };
        if calls == 0 {
            eprintln!("insn: {wrapper} was never called");
            return ExitCode::FAILURE;
        }
        #[allow(clippy::cast_precision_loss)]
        let per_call = cost as f64 / calls as f64;
        let base_pc = *base.get_or_insert(per_call);
        let verdict = match target {
            Some(t) if per_call <= f64::from(t) => "met".to_owned(),
            Some(_) => {
                missed += 1;
                "**missed**".to_owned()
            }
            None => String::new(),
        };
        let target = target.map_or_else(|| "—".to_owned(), |t| format!("≤ {t}"));
        println!(
            "| {what} | {per_call:.1} ({:.2}× `pid`) | {target} | {verdict} |",
            per_call / base_pc
        );
    }
    if check && missed > 0 {
        eprintln!("insn: {missed} target(s) missed");
        return ExitCode::FAILURE;
    }
    ExitCode::SUCCESS
}
