//! The full hybrid controller against the simulated ANDROS, on the
//! Cortex-M4F, in virtual time: what `crosstrack_sim::runner::run` does on
//! the host for the default scenario (one straight run), with fixed-size,
//! allocation-free code.
//!
//! 1. **Identify**: 60 s along the wall, each track at
//!    20 + 5·sin(2πt/16 s) mm/s, the supervisor identifying `C_R` (MRAC)
//!    from the twin-sonar headings; at the end it fixes the result.
//! 2. **Drive**: a fresh plant (the runner's seed of run 0), 4 m straight at
//!    100 mm/s without the sonars, the supervisor fixed on the identified
//!    `C_R`, stopping on the encoder distance.
//!
//! Prints the identified `C_R` against the plant's truth and the Table-1
//! errors on the plant's true pose, checks them against the bounds below and
//! exits QEMU with success or failure. A panic exits with failure too
//! (`panic-semihosting`, feature `exit`).
#![no_std]
#![no_main]

use core::cell::RefCell;
use core::mem::MaybeUninit;

use cortex_m_rt::entry;
use cortex_m_semihosting::hprintln;
use panic_semihosting as _;

use crosstrack_core::cross_coupling::Compensation;
use crosstrack_core::identifier::Identifier;
use crosstrack_core::motion_error::{Path, decompose};
use crosstrack_core::orientation_model::{Calibration, OrientationModel};
use crosstrack_core::supervisor::Event;
use crosstrack_core::time::Instant;
use crosstrack_core::tracks::Tracks;
use crosstrack_executive::{Control, ExecError};
use crosstrack_faults::{Schedule, ScheduleFaults};
use crosstrack_firmware::config::{self, Id};
use crosstrack_firmware::{out, stack};
use crosstrack_sim::devices::{Side, SimDrive, SimSonar, sonar_estimator};
use crosstrack_sim::plant::{Plant, PlantConfig};
use crosstrack_sim::start::{self, DeviceFaults, FaultedExecutive};

/// `|C_R − c_r_true|` must be within this many of the identifier's own std.
const C_R_SIGMAS: f32 = 3.0;
/// Largest final position error, mm (the paper's Table 1: < 1.3 cm).
const MAX_POSITION_ERROR_MM: f64 = 30.0;
/// Largest |contour error| during the run, mm.
const MAX_CONTOUR_ERROR_MM: f64 = 30.0;
/// Largest |orientation error| during the run, degrees (paper: < 1°).
const MAX_ORIENTATION_ERROR_DEG: f64 = 1.0;

/// The executive over the simulated devices, behind the runner's fault
/// injectors (none injected).
type Exec = FaultedExecutive<SimDrive<'static>, SimSonar<'static>, Id>;

/// Why the run could not be completed (printed with `Debug`).
#[derive(Debug)]
#[allow(dead_code)]
enum Failure {
    /// A configuration the firmware expects differs from the plant's.
    Mismatch(&'static str),
    /// The core refused a configuration or input.
    Core(crosstrack_core::Error),
    /// The executive failed.
    Exec(ExecError),
    /// The plant was busy (a device held it).
    PlantBusy,
}

impl From<crosstrack_core::Error> for Failure {
    fn from(e: crosstrack_core::Error) -> Self {
        Self::Core(e)
    }
}

impl From<ExecError> for Failure {
    fn from(e: ExecError) -> Self {
        Self::Exec(e)
    }
}

impl From<core::cell::BorrowError> for Failure {
    fn from(_: core::cell::BorrowError) -> Self {
        Self::PlantBusy
    }
}

impl From<core::cell::BorrowMutError> for Failure {
    fn from(_: core::cell::BorrowMutError) -> Self {
        Self::PlantBusy
    }
}

/// Simulated time in control periods (the runner's `Clock`: its
/// schedule, without faults).
struct Clock {
    schedule: Schedule,
    now: Instant,
}

impl Clock {
    /// Ticks every period from `start` (the first tick), as the runner's
    /// clock of a phase seeded with `seed`.
    fn start(seed: u64, start: Instant) -> Self {
        Self {
            schedule: Schedule::new(
                config::CONTROL_PERIOD,
                ScheduleFaults::default(),
                seed,
                start,
            ),
            now: start,
        }
    }

    #[allow(clippy::cast_precision_loss)]
    fn secs(&self) -> f64 {
        self.now.as_micros() as f64 * 1e-6
    }

    fn advance(&mut self, plant: &RefCell<Plant>) -> Result<(), Failure> {
        self.now = self.schedule.next_tick();
        plant.try_borrow_mut()?.advance_to(self.now);
        Ok(())
    }
}

/// What the identification phase found.
struct Identification {
    calibration: Option<Calibration>,
    converged_at_s: Option<f64>,
    updates: u32,
    max_abs_heading_deg: f64,
    ticks: u32,
    seconds: f64,
}

/// Table 1 for one run.
struct Run {
    c_r_in_force: f32,
    final_position_error_mm: f64,
    max_abs_contour_error_mm: f64,
    max_abs_orientation_error_deg: f64,
    final_tracking_error_mm: f32,
    final_contour_error_mm: f32,
    ticks: u32,
    seconds: f64,
}

#[entry]
fn main() -> ! {
    // Long-lived state lives in statics (.bss): the plant and the executive.
    static mut PLANT: MaybeUninit<RefCell<Plant>> = MaybeUninit::uninit();
    static mut EXEC: MaybeUninit<Exec> = MaybeUninit::uninit();
    stack::paint();
    let passed = match run(PLANT, EXEC) {
        Ok(passed) => passed,
        Err(e) => {
            hprintln!("FAILED: {:?}", e);
            false
        }
    };
    hprintln!(
        "stack: {} bytes used at most, with float formatting (of {} free)",
        stack::high_water(),
        stack::size()
    );
    hprintln!("{}", if passed { "PASS" } else { "FAIL" });
    out::exit(passed)
}

/// Checks that the firmware's copy of the scenario matches the plant.
fn check_configuration(plant: &PlantConfig) -> Result<(), Failure> {
    let model = OrientationModel {
        k_l: plant.drive.left.k_rad_s_per_mm_s,
        k_r: plant.drive.right.k_rad_s_per_mm_s,
        nominal_radius_mm: plant.nominal_radius_mm,
        gauge_mm: plant.gauge_mm,
    };
    if model != config::MODEL {
        return Err(Failure::Mismatch("orientation model"));
    }
    let estimator = sonar_estimator(&plant.sonar, config::sonar_config().range_std_mm)
        .map_err(|_| Failure::Mismatch("sonar"))?;
    if *estimator.config() != config::sonar_config() {
        return Err(Failure::Mismatch("sonar estimator"));
    }
    Ok(())
}

fn run(
    plant_slot: &'static mut MaybeUninit<RefCell<Plant>>,
    exec_slot: &'static mut MaybeUninit<Exec>,
) -> Result<bool, Failure> {
    let plant_config = PlantConfig::default();
    check_configuration(&plant_config)?;
    let c_r_true = plant_config.c_r_true();
    let plant = install_plant(plant_slot, config::SEED)?;
    let id = identification_phase(plant, exec_slot, config::SEED)?;
    // Before anything is formatted: the stack of set-up, executive and plant.
    let stack_phase_1 = stack::high_water();
    hprintln!("crosstrack firmware: hybrid controller vs simulated ANDROS (virtual time)");
    hprintln!(
        "phase 1: identification along the wall, {} s at {} + {}*sin(2*pi*t/{} s) mm/s (MRAC)",
        config::IDENTIFY_DURATION_S,
        config::IDENTIFY_BASE_MM_S,
        config::IDENTIFY_AMPLITUDE_MM_S,
        config::IDENTIFY_PERIOD_S
    );
    hprintln!(
        "  {} ticks, {:.1} s simulated, {} identifier updates, max |heading| {:.3} deg",
        id.ticks,
        id.seconds,
        id.updates,
        id.max_abs_heading_deg
    );
    match id.converged_at_s {
        Some(t) => hprintln!("  converged at {:.1} s", t),
        None => hprintln!("  not converged within the run (fixed at its end)"),
    }
    let c_r_std = id.calibration.and_then(|c| c.c_r_std);
    let c_r_identified = id.calibration.map(|c| c.c_r());
    match (c_r_identified, c_r_std) {
        (Some(c), Some(s)) => hprintln!(
            "  identified C_R = {:.7} +- {:.7} (true {:.7}, error {:+.7}; bits {:#010x})",
            c,
            s,
            c_r_true,
            c - c_r_true,
            c.to_bits()
        ),
        (Some(c), None) => hprintln!("  identified C_R = {:.6} (no std; true {:.6})", c, c_r_true),
        _ => hprintln!("  nothing acceptable identified: C_R = 1 kept"),
    }

    hprintln!(
        "phase 2: {} mm straight at {} mm/s, no sonars, C_R fixed",
        config::DRIVE_DISTANCE_MM,
        config::DRIVE_SPEED_MM_S
    );
    let run_seed = config::run_seed(config::SEED, 0);
    replace_plant(plant, run_seed)?;
    let c_r_used = c_r_identified.unwrap_or(1.0);
    stack::paint();
    let run = drive_phase(plant, exec_slot, c_r_used, run_seed)?;
    let stack_phase_2 = stack::high_water();
    hprintln!(
        "  {} ticks, {:.2} s simulated, C_R in force {:.7}",
        run.ticks,
        run.seconds,
        run.c_r_in_force
    );
    hprintln!(
        "  final position error {:.3} mm (tracking {:+.3}, contour {:+.3})",
        run.final_position_error_mm,
        run.final_tracking_error_mm,
        run.final_contour_error_mm
    );
    hprintln!(
        "  max |contour error| {:.3} mm, max |orientation error| {:.4} deg",
        run.max_abs_contour_error_mm,
        run.max_abs_orientation_error_deg
    );

    hprintln!(
        "stack before any formatting: phase 1 (with set-up) {} bytes, phase 2 {} bytes",
        stack_phase_1,
        stack_phase_2
    );
    hprintln!("checks:");
    let mut passed = true;
    let mut check = |ok: bool, what: &str| {
        hprintln!("  [{}] {}", if ok { "ok" } else { "FAIL" }, what);
        passed &= ok;
    };
    let c_r_ok = match (c_r_identified, c_r_std) {
        (Some(c), Some(s)) => libm::fabsf(c - c_r_true) <= C_R_SIGMAS * s,
        _ => false,
    };
    check(c_r_ok, "|C_R - c_r_true| <= 3 std (identifier's own std)");
    check(
        c_r_identified.is_some_and(|c| c.to_bits() == run.c_r_in_force.to_bits()),
        "the straight run used the identified C_R",
    );
    check(
        run.final_position_error_mm < MAX_POSITION_ERROR_MM,
        "final position error < 30 mm",
    );
    check(
        run.max_abs_contour_error_mm < MAX_CONTOUR_ERROR_MM,
        "max |contour error| < 30 mm",
    );
    check(
        run.max_abs_orientation_error_deg < MAX_ORIENTATION_ERROR_DEG,
        "max |orientation error| < 1 deg",
    );
    Ok(passed)
}

/// Builds the hybrid executive (identifying, or fixed on `fixed`) in its
/// static slot, its injectors seeded with `seed`. Not inlined: the
/// temporaries it is built from live in this frame, which is gone before
/// the control loop runs.
#[inline(never)]
fn install_executive<'a>(
    plant: &'static RefCell<Plant>,
    slot: &'a mut MaybeUninit<Exec>,
    fixed: Option<Compensation>,
    seed: u64,
) -> Result<&'a mut Exec, Failure> {
    let control = Control::Hybrid(config::supervisor(fixed)?);
    Ok(slot.write(executive(plant, control, seed)?))
}

/// A plant at rest at the origin, seeded with `seed`, replacing the one in
/// `cell` (not inlined, for the same reason).
#[inline(never)]
fn replace_plant(cell: &RefCell<Plant>, seed: u64) -> Result<(), Failure> {
    *cell.try_borrow_mut()? = Plant::new(PlantConfig::default(), seed)?;
    Ok(())
}

/// Puts the first plant in its static slot (not inlined, likewise).
#[inline(never)]
fn install_plant(
    slot: &'static mut MaybeUninit<RefCell<Plant>>,
    seed: u64,
) -> Result<&'static RefCell<Plant>, Failure> {
    Ok(slot.write(RefCell::new(Plant::new(PlantConfig::default(), seed)?)))
}

/// An executive over the simulated devices, started: the runner's
/// `executive_with_gauge`, through the same [`start::executive`] (the
/// injectors without faults, [`start::START_UP`] before the start).
fn executive(
    plant: &'static RefCell<Plant>,
    control: Control<Id>,
    seed: u64,
) -> Result<Exec, Failure> {
    let estimator = sonar_estimator(
        &plant.try_borrow()?.config().sonar,
        config::sonar_config().range_std_mm,
    )
    .map_err(|_| Failure::Mismatch("sonar"))?;
    let now = plant.try_borrow()?.truth().at;
    start::executive(
        config::executive_config(),
        Tracks::new(
            SimDrive::new(plant, Side::Left),
            SimDrive::new(plant, Side::Right),
        ),
        SimSonar::new(plant),
        DeviceFaults::default(),
        seed,
        estimator,
        control,
        |d| -> Result<(), Failure> {
            plant.try_borrow_mut()?.advance_to(now.saturating_add(d));
            Ok(())
        },
    )
}

/// The runner's `identification_phase`.
fn identification_phase(
    plant: &'static RefCell<Plant>,
    exec_slot: &mut MaybeUninit<Exec>,
    seed: u64,
) -> Result<Identification, Failure> {
    let exec = install_executive(plant, exec_slot, None, seed)?;
    let mut clock = Clock::start(seed, plant.try_borrow()?.truth().at);
    let start = clock.secs();
    let (mut converged_at_s, mut max_abs_heading_deg, mut ticks) = (None, 0.0_f64, 0_u32);
    while clock.secs() - start < f64::from(config::IDENTIFY_DURATION_S) {
        let t = clock.secs() - start;
        let v = f64::from(config::IDENTIFY_BASE_MM_S)
            + f64::from(config::IDENTIFY_AMPLITUDE_MM_S)
                * libm::sin(core::f64::consts::TAU * t / f64::from(config::IDENTIFY_PERIOD_S));
        #[allow(clippy::cast_possible_truncation)]
        exec.set_target(clock.now, Tracks::both(v as f32))?;
        let report = exec.tick(clock.now)?;
        if let Some(Event::Converged(_)) = report.supervisor.and_then(|s| s.event) {
            converged_at_s = Some(t);
        }
        let truth = plant.try_borrow()?.pose();
        let heading_deg = f64::from(truth.heading_wrapped_rad().to_degrees());
        max_abs_heading_deg = max_abs_heading_deg.max(heading_deg.abs());
        ticks += 1;
        clock.advance(plant)?;
    }
    let Control::Hybrid(sup) = exec.control_mut() else {
        return Err(Failure::Mismatch("identification without a supervisor"));
    };
    let updates = sup.identifier().estimate().updates;
    // The paper's procedure applies the identifier's final estimate, converged
    // or not; the scenario's own choice is [identify] accept_unconverged.
    let calibration = match sup.fix_unconverged() {
        Event::Fixed { calibration, .. } => calibration,
        _ => None,
    };
    let _ = exec.stop();
    Ok(Identification {
        calibration,
        converged_at_s,
        updates,
        max_abs_heading_deg,
        ticks,
        seconds: clock.secs() - start,
    })
}

/// The runner's `drive_phase` for the hybrid mode.
fn drive_phase(
    plant: &'static RefCell<Plant>,
    exec_slot: &mut MaybeUninit<Exec>,
    c_r: f32,
    seed: u64,
) -> Result<Run, Failure> {
    let exec = install_executive(plant, exec_slot, Some(Compensation::with_c_r(c_r)?), seed)?;
    let (distance, speed) = (config::DRIVE_DISTANCE_MM, config::DRIVE_SPEED_MM_S);
    let path = Path::line(0.0, 0.0, 0.0)?;
    let mut clock = Clock::start(seed, plant.try_borrow()?.truth().at);
    let start = clock.secs();
    // Generous: twice the nominal time, plus ramps.
    let limit = 2.0 * f64::from(distance / speed) + 10.0;
    let (mut max_contour, mut max_orientation, mut ticks) = (0.0_f64, 0.0_f64, 0_u32);
    loop {
        let t = clock.secs() - start;
        let v = f64::from(plant.try_borrow()?.ground_speed().mean());
        let braking = v * v / (2.0 * f64::from(config::DRIVE_ACCEL_MM_S2));
        let go = f64::from(exec.odometer_mm()) + braking < f64::from(distance);
        exec.set_target(clock.now, Tracks::both(if go { speed } else { 0.0 }))?;
        let report = exec.tick(clock.now)?;
        let progress = exec.odometer_mm().min(distance);
        let truth = plant.try_borrow()?.pose();
        let e = decompose(&path, progress, truth)?;
        max_contour = max_contour.max(f64::from(e.contour_mm.abs()));
        max_orientation = max_orientation.max(f64::from(e.orientation_rad.abs().to_degrees()));
        ticks += 1;
        let stopped =
            !go && report.measured_mm_s.max_abs() < 0.5 && report.command_mm_s.max_abs() < 0.5;
        clock.advance(plant)?;
        if stopped || t > limit {
            break;
        }
    }
    let c_r_in_force = match exec.control() {
        Control::Hybrid(sup) => sup.compensation().ratio(),
        Control::Independent(_) => f32::NAN,
    };
    let _ = exec.stop();
    let end = plant.try_borrow()?.pose();
    let e = decompose(&path, distance, end)?;
    Ok(Run {
        c_r_in_force,
        final_position_error_mm: libm::hypot(f64::from(end.x_mm - distance), f64::from(end.y_mm)),
        max_abs_contour_error_mm: max_contour,
        max_abs_orientation_error_deg: max_orientation,
        final_tracking_error_mm: e.tracking_mm,
        final_contour_error_mm: e.contour_mm,
        ticks,
        seconds: clock.secs() - start,
    })
}
