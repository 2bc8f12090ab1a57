//! The starting point for a robot behind a serial bridge: the hybrid
//! controller on a laptop, the ANDROS's two HCTL-1100s and its sonars
//! reached through a bridge microcontroller and the DG96.
//!
//! ```text
//! cargo run --release --example bridge -- DEVICE [--emulated] [--identify-s 60] [--distance-mm 2000]
//! ```
//!
//! 1. Opens DEVICE at 115 200 Bd, exchanges `Hello`, and shares the one
//!    bridge client between the HCTL-1100 bus (write-behind: a register write
//!    is one round trip, a read two) and the sonar pair.
//! 2. Initialises the DG96 ports and both chips, then drives along the wall
//!    with the paper's identification command (20 + 5·sin(2πt/16) mm/s on
//!    each track) while the supervisor identifies `C_R` from the sonars.
//! 3. Fixes `C_R`, prints the calibration record to store, and drives
//!    straight for `--distance-mm` without the sonars.
//! 4. Stops both tracks — also on any error.
//!
//! Without `--emulated` the loop runs in real time on the bridge's clock
//! (`GetTime` each period). With `--emulated` DEVICE is `crosstrack
//! emulate`'s link and the loop advances the emulator's virtual time
//! instead, as fast as the link allows, and reports the true end pose:
//!
//! ```text
//! crosstrack emulate scenario.toml --link /tmp/andros &
//! cargo run --release --example bridge -- /tmp/andros --emulated
//! ```
//!
//! Read `docs/hardware.md` first: over a real 115 200 Bd line the
//! register-level traffic of both chips is close to the 30 ms period (the
//! loop reports overruns), so on the robot the loop belongs in firmware;
//! this example is for bring-up and for learning the stack.

use std::cell::RefCell;
use std::io::{Read, Write};
use std::process::ExitCode;
use std::time::{Duration as StdDuration, Instant as StdInstant};

use crosstrack::cross_coupling::{Compensation, CrossCoupledPi, CrossCouplingConfig};
use crosstrack::hal::calibration::CalibrationRecord;
use crosstrack::hal::clock::Clock;
use crosstrack::hal::shared::Shared;
use crosstrack::identifier::AnyIdentifier;
use crosstrack::mrac::{Mrac, MracConfig};
use crosstrack::orientation_model::OrientationModel;
use crosstrack::supervisor::{Event, Supervisor, SupervisorConfig};
use crosstrack::time::{Duration, Instant};
use crosstrack::tracks::Tracks;
use crosstrack_dg96::bridge::host::{BridgeClient, ClientConfig};
use crosstrack_dg96::hctl_bus::{
    BusTiming, Chip, DualHctlBus, NoDelay, PinAssignment, SharedChipBus,
};
use crosstrack_executive::{Control, Executive, ExecutiveConfig};
use crosstrack_hctl1100::driver::Hctl1100;
use crosstrack_sim::plant::PlantConfig;
use crosstrack_sim::register::{HctlLoop, register_level};
use crosstrack_sonar::{SonarConfig, TwinSonar};

/// The control period, the paper's 30 ms.
const PERIOD: Duration = Duration::from_millis(30);

struct Options {
    device: String,
    emulated: bool,
    identify_s: f32,
    distance_mm: f32,
}

fn options() -> Result<Options, String> {
    let mut args = std::env::args().skip(1);
    let mut o = Options {
        device: String::new(),
        emulated: false,
        identify_s: 60.0,
        distance_mm: 2000.0,
    };
    while let Some(arg) = args.next() {
        let mut number = |name: &str| -> Result<f32, String> {
            args.next()
                .and_then(|v| v.parse().ok())
                .filter(|v: &f32| v.is_finite() && *v > 0.0)
                .ok_or(format!("{name} needs a positive number"))
        };
        match arg.as_str() {
            "--emulated" => o.emulated = true,
            "--identify-s" => o.identify_s = number("--identify-s")?,
            "--distance-mm" => o.distance_mm = number("--distance-mm")?,
            _ if o.device.is_empty() && !arg.starts_with("--") => o.device = arg,
            _ => return Err(format!("unknown argument {arg}")),
        }
    }
    if o.device.is_empty() {
        return Err(
            "usage: bridge DEVICE [--emulated] [--identify-s S] [--distance-mm MM]".to_string(),
        );
    }
    Ok(o)
}

fn main() -> ExitCode {
    match options().and_then(|o| drive(&o)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

fn drive(o: &Options) -> Result<(), String> {
    // What the controller knows about the robot. Here: the paper's ANDROS,
    // as `crosstrack emulate` serves it. On your robot: the measured drive
    // gains K_L, K_R (rad/s per mm/s), the nominal sprocket radius and the
    // gauge (mm), and a `DriverConfig` with your encoder's counts per mm,
    // a command scale from a drive-loop fit (`crosstrack::drive_fit`) and
    // your filter tuning (docs/hardware.md, bring-up).
    let robot = PlantConfig::default();
    let (_, driver) = register_level(&robot, &HctlLoop::default()).map_err(|e| e.to_string())?;
    let model = OrientationModel {
        k_l: robot.drive.left.k_rad_s_per_mm_s,
        k_r: robot.drive.right.k_rad_s_per_mm_s,
        nominal_radius_mm: robot.nominal_radius_mm,
        gauge_mm: robot.gauge_mm,
    };

    let config = ClientConfig {
        write_behind: true,
        baseline_mm: robot.sonar.mounting.baseline_mm,
        ..ClientConfig::DEFAULT
    };
    let client = BridgeClient::open_with(&o.device, 115_200, config)
        .map_err(|e| format!("{}: {e}", o.device))?;
    let info = client.info().ok_or("no Hello answer")?;
    println!(
        "bridge: protocol {}, {} ports, virtual time {}",
        info.protocol_version, info.port_count, info.virtual_time
    );
    if o.emulated != info.virtual_time {
        return Err(if o.emulated {
            "--emulated, but the bridge has no virtual time (a real robot?)".to_string()
        } else {
            "the bridge is an emulator: pass --emulated".to_string()
        });
    }
    let client = RefCell::new(client);
    if o.emulated {
        // A fresh world, so that every run of the example starts the same.
        client
            .borrow_mut()
            .reset_world(1)
            .map_err(|e| e.to_string())?;
    }

    let mut bus = DualHctlBus::new(
        Shared::new(&client),
        PinAssignment::DEFAULT,
        BusTiming::DEFAULT,
        NoDelay,
    );
    bus.init().map_err(|e| format!("DG96 init: {e}"))?;
    let bus = RefCell::new(bus);
    let left = Hctl1100::new(SharedChipBus::new(&bus, Chip::Left), driver);
    let right = Hctl1100::new(SharedChipBus::new(&bus, Chip::Right), driver);

    let sonar = TwinSonar::new(SonarConfig {
        mounting: robot.sonar.mounting,
        ..SonarConfig::default()
    })
    .map_err(|e| format!("sonar: {e}"))?;
    let coupling = CrossCoupledPi::new(CrossCouplingConfig::default(), Compensation::UNITY)
        .map_err(|e| e.to_string())?;
    let identifier =
        AnyIdentifier::Mrac(Mrac::new(MracConfig::default()).map_err(|e| e.to_string())?);
    let supervisor =
        Supervisor::identifying(SupervisorConfig::default(), model, coupling, identifier)
            .map_err(|e| e.to_string())?;
    let exec_config = ExecutiveConfig {
        gauge_mm: robot.gauge_mm,
        ..ExecutiveConfig::default()
    };
    let mut exec = Executive::new(
        exec_config,
        left,
        right,
        Shared::new(&client),
        sonar,
        Control::Hybrid(supervisor),
    )
    .map_err(|e| e.to_string())?;

    let mut clock = LoopClock::new(&client, o.emulated)?;
    let result = exec
        .start()
        .map_err(|e| e.to_string())
        .and_then(|()| phases(o, &model, &mut exec, &mut clock));
    // Whatever happened: both tracks to a stop.
    let stopped = exec.stop();
    result?;
    stopped.map_err(|e| format!("stop: {e}"))?;
    if o.emulated {
        let truth = client.borrow_mut().truth().map_err(|e| e.to_string())?;
        println!(
            "true end pose (the emulator's): x {:.1} mm, y {:.1} mm, heading {:.3} deg",
            truth.pose.x_mm,
            truth.pose.y_mm,
            truth.pose.theta_rad.to_degrees()
        );
    }
    println!("periods late: {}", clock.late);
    Ok(())
}

type Exec<D, S> = Executive<D, D, S, AnyIdentifier>;

fn phases<D, S, T: Read + Write>(
    o: &Options,
    model: &OrientationModel,
    exec: &mut Exec<D, S>,
    clock: &mut LoopClock<'_, T>,
) -> Result<(), String>
where
    D: crosstrack::hal::track_drive::TrackDrive,
    S: crosstrack::hal::orientation::OrientationSensor,
{
    // The drive-loop time constant the record carries, s (the paper's robot).
    let model_tau_s = 0.1;
    let start = clock.now;
    let secs = |now: Instant| now.saturating_duration_since(start).as_secs_f32();
    println!("identifying C_R along the wall for {} s", o.identify_s);
    while secs(clock.now) < o.identify_s {
        let v = 20.0 + 5.0 * (core::f32::consts::TAU * secs(clock.now) / 16.0).sin();
        exec.set_target(clock.now, Tracks::both(v))
            .map_err(|e| e.to_string())?;
        exec.tick(clock.now).map_err(|e| e.to_string())?;
        clock.next()?;
    }
    let Control::Hybrid(sup) = exec.control_mut() else {
        return Err("no supervisor".to_string());
    };
    // The paper's procedure applies the identifier's final estimate, converged
    // or not; the scenario's own choice is [identify] accept_unconverged.
    let calibration = match sup.fix_unconverged() {
        Event::Fixed {
            calibration: Some(c),
            ..
        } => c,
        _ => return Err("nothing acceptable was identified: check the sonars".to_string()),
    };
    // The record carries the gauge too when the identifier estimated it
    // (the joint estimator; not this example's MRAC).
    let record = CalibrationRecord {
        generation: 1,
        ..crosstrack_executive::calibration::record(&calibration, model, (model_tau_s, model_tau_s))
    };
    let spread = record
        .c_r_std
        .map_or("no spread estimate yet".to_string(), |s| {
            format!("± {s:.5}")
        });
    println!(
        "C_R = {:.5} ({spread}); store this record: {}",
        record.c_r,
        record
            .encode()
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect::<String>()
    );

    println!("driving {} mm straight without the sonars", o.distance_mm);
    let odometer_start = exec.odometer_mm();
    loop {
        let left = o.distance_mm - (exec.odometer_mm() - odometer_start);
        // A 100 mm/s cruise that tapers over the last 100 mm.
        let v = left.clamp(0.0, 100.0);
        exec.set_target(clock.now, Tracks::both(v))
            .map_err(|e| e.to_string())?;
        let report = exec.tick(clock.now).map_err(|e| e.to_string())?;
        clock.next()?;
        if left < 1.0 && report.measured_mm_s.max_abs() < 0.5 {
            break;
        }
    }
    let pose = exec.pose();
    println!(
        "odometry end pose (from where identification began): x {:.1} mm, y {:.1} mm, heading {:.3} deg",
        pose.x_mm,
        pose.y_mm,
        pose.theta_rad.to_degrees()
    );
    Ok(())
}

/// The loop's time: the emulator's virtual time, advanced one period at a
/// time, or the bridge's clock in real time with the host sleeping to the
/// next period.
struct LoopClock<'a, T> {
    client: &'a RefCell<BridgeClient<T>>,
    emulated: bool,
    now: Instant,
    next_wall: StdInstant,
    late: u32,
}

impl<'a, T: Read + Write> LoopClock<'a, T> {
    fn new(client: &'a RefCell<BridgeClient<T>>, emulated: bool) -> Result<Self, String> {
        let now = client.borrow_mut().now().map_err(|e| e.to_string())?;
        Ok(Self {
            client,
            emulated,
            now,
            next_wall: StdInstant::now(),
            late: 0,
        })
    }

    fn next(&mut self) -> Result<(), String> {
        let mut client = self.client.borrow_mut();
        self.now = if self.emulated {
            client
                .advance_time(PERIOD.as_micros())
                .map_err(|e| e.to_string())?
        } else {
            self.next_wall += StdDuration::from_micros(PERIOD.as_micros());
            match self.next_wall.checked_duration_since(StdInstant::now()) {
                Some(wait) => std::thread::sleep(wait),
                None => {
                    // The period's bus traffic took longer than the period.
                    self.late += 1;
                    self.next_wall = StdInstant::now();
                }
            }
            client.now().map_err(|e| e.to_string())?
        };
        Ok(())
    }
}
