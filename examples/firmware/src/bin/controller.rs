//! The controller alone, on synthetic inputs: what a board's firmware links
//! (supervisor, cross-coupled loop, MRAC identifier, twin-sonar estimator,
//! command shaper), without the plant, the executive's bus I/O or any float
//! formatting. Used for the footprint (minus `baseline`), the instruction
//! counts and the panic check (feature `panic-never`).
//!
//! Every tick does what the executive does between its bus reads and
//! writes: set the target, feed the new pings to the estimator with the
//! odometry motion, take the current heading, shape the reference and step
//! the supervisor. 30 s of identification with the paper's command, then
//! [`Supervisor::fix_unconverged`] (30 s do not converge; `firmware` ends
//! its identification the same way) and 5 s at 100 mm/s. The inputs come
//! from [`Synthetic`], a few lines of first-order tracks, a heading that drifts
//! with a 0.3 % radius mismatch and noisy sonar ranges: enough for the
//! controller to take its normal paths, and nothing to do with the plant.
//!
//! Functions measured by `tools/insn_stats.py` (the counting rule of
//! `tools/qemu_insn_count.py`; each `#[inline(never)]`, reached by `bl`): `fw_ctl_tick` (a whole tick), `fw_step` (the supervisor
//! step; every 17th tick while identifying also runs the identifier),
//! `fw_id_update` (the identifier update alone, in the library) and
//! `fw_sonar_update` (one ping into the estimator).
#![no_std]
#![no_main]

use core::mem::MaybeUninit;

use cortex_m_rt::entry;

use crosstrack_core::Error;
use crosstrack_core::command_limits::CommandShaper;
use crosstrack_core::supervisor::{
    Mode, Supervisor, SupervisorInput, SupervisorStep, TimedHeading,
};
use crosstrack_core::time::{Duration, Instant};
use crosstrack_core::tracks::Tracks;
use crosstrack_firmware::config::{self, Id};
use crosstrack_firmware::out::{self, Out};
use crosstrack_firmware::stack;
use crosstrack_sonar::{Echo, Motion, Ping, SonarId, TwinSonar};

crosstrack_firmware::panic_handler!(a_panic_path_is_reachable_in_the_controller);

/// Ticks of identification (30 s: past the MRAC's 15 s burn-in and its
/// first 10 s batch), then of straight driving (5 s). Short enough that the
/// whole run, traced instruction by instruction (3.3 million instructions),
/// fits in the shared counting script's 60 s limit on an idle machine.
const IDENTIFY_TICKS: u32 = 1000;
const DRIVE_TICKS: u32 = 167;

/// Everything the controller keeps between ticks.
struct Controller {
    shaper: CommandShaper,
    estimator: TwinSonar,
    supervisor: Supervisor<Id>,
}

impl Controller {
    fn new() -> Option<Self> {
        Some(Self {
            shaper: CommandShaper::new(config::command_limits()).ok()?,
            estimator: TwinSonar::new(config::sonar_config()).ok()?,
            supervisor: config::supervisor(None).ok()?,
        })
    }
}

/// The supervisor step (the cross-coupled loop every tick, the identifier
/// and the state machine every 500 ms). One function for both kinds of tick:
/// two identical wrappers would be merged by the compiler anyway; the
/// identification ticks are told apart by their position (see
/// [`IdSchedule`] and `docs/firmware.md`).
#[inline(never)]
fn fw_step(s: &mut Supervisor<Id>, input: &SupervisorInput) -> Result<SupervisorStep, Error> {
    s.step(input)
}

/// One ping into the twin-sonar estimator; `true` if it made an orientation.
#[inline(never)]
fn fw_sonar_update(e: &mut TwinSonar, ping: Ping, motion: Motion) -> bool {
    e.update(ping, motion).orientation.is_some()
}

/// One control period, as the executive runs it between its bus reads
/// (`measured`, `pings`) and writes (the returned commands, mm/s).
#[inline(never)]
fn fw_ctl_tick(
    c: &mut Controller,
    now: Instant,
    target: Tracks<f32>,
    measured: Tracks<f32>,
    pings: &[Ping],
) -> Result<Tracks<f32>, Error> {
    c.shaper.set_target(now, target)?;
    let motion = Motion::new(
        measured.mean(),
        measured.difference() / config::MODEL.gauge_mm,
    );
    for ping in pings {
        fw_sonar_update(&mut c.estimator, *ping, motion);
    }
    let heading = c.estimator.current(now).map(|o| TimedHeading {
        at: o.at,
        heading: o.heading,
    });
    let reference = c.shaper.step(now)?.command_mm_s;
    let input = SupervisorInput {
        now,
        reference,
        measured,
        heading,
    };
    let step = fw_step(&mut c.supervisor, &input)?;
    Ok(step.coupling.command_mm_s)
}

/// Synthetic inputs: first-order tracks (the paper's `K·r`, 0.1 s), a
/// heading from a 0.3 % radius mismatch, and the two sonars firing
/// alternately every 40 ms at a wall 700 mm away, with ±1.8 mm of uniform
/// range noise (1.04 mm rms).
struct Synthetic {
    measured: Tracks<f32>,
    theta_rad: f32,
    rng: u32,
    next_ping: Instant,
    front: bool,
    sin: f32,
    cos: f32,
}

/// `K·r` of the paper's drive loops, mm/s per mm/s.
const DRIVE_GAIN: Tracks<f32> = Tracks::new(7.608e-3 * 146.0, 7.458e-3 * 146.0);
/// `1 − e^{−30 ms / 0.1 s}`.
const LAG: f32 = 0.259_181_78;
/// One period of the 16 s sinusoid: `2π·30 ms/16 s`.
const SIN_STEP: (f32, f32) = (0.011_780_7, 0.999_930_6);
const PING_PERIOD: Duration = Duration::from_millis(40);

impl Synthetic {
    const fn new() -> Self {
        Self {
            measured: Tracks::new(0.0, 0.0),
            theta_rad: 0.0,
            rng: 0x1234_5678,
            next_ping: Instant::from_millis(40),
            front: true,
            sin: 0.0,
            cos: 1.0,
        }
    }

    /// The identification command, mm/s; advances one period.
    fn identification_speed(&mut self) -> f32 {
        let v = 20.0 + 5.0 * self.sin;
        let (s, c) = SIN_STEP;
        (self.sin, self.cos) = (self.sin * c + self.cos * s, self.cos * c - self.sin * s);
        v
    }

    fn noise_mm(&mut self) -> f32 {
        self.rng ^= self.rng << 13;
        self.rng ^= self.rng >> 17;
        self.rng ^= self.rng << 5;
        #[allow(clippy::cast_precision_loss)]
        let unit = (self.rng >> 8) as f32 * (1.0 / 16_777_216.0);
        3.6 * unit - 1.8
    }

    /// The pings timed up to `now` (at most 2 per 30 ms period).
    #[inline(never)]
    fn pings(&mut self, now: Instant, buf: &mut [Ping; 2]) -> usize {
        let mut n = 0;
        for slot in buf.iter_mut() {
            if self.next_ping > now {
                break;
            }
            let offset = 420.0 * self.theta_rad;
            let (sensor, range) = if self.front {
                (SonarId::Front, 700.0 - offset)
            } else {
                (SonarId::Rear, 700.0 + offset)
            };
            *slot = Ping {
                sensor,
                at: self.next_ping,
                echo: Echo::Range(range + self.noise_mm()),
            };
            self.front = !self.front;
            self.next_ping = self.next_ping.saturating_add(PING_PERIOD);
            n += 1;
        }
        n
    }

    /// The tracks respond to `command` for one period.
    #[inline(never)]
    fn respond(&mut self, command: Tracks<f32>) {
        let m = self.measured;
        self.measured = Tracks::new(
            m.left + LAG * (DRIVE_GAIN.left * command.left - m.left),
            m.right + LAG * (DRIVE_GAIN.right * command.right - m.right),
        );
        let yaw = (1.003 * self.measured.right - self.measured.left) / config::MODEL.gauge_mm;
        self.theta_rad += 0.03 * yaw;
    }
}

/// Predicts the supervisor's identification ticks (its rule: the first step
/// starts the clock, then every step at least 500 ms after the last).
struct IdSchedule(Option<Instant>);

impl IdSchedule {
    fn due(&mut self, now: Instant) -> bool {
        match self.0 {
            None => {
                self.0 = Some(now);
                false
            }
            Some(last) if now.saturating_duration_since(last) >= Duration::from_millis(500) => {
                self.0 = Some(now);
                true
            }
            Some(_) => false,
        }
    }
}

/// Builds the controller in its static slot. Not inlined, so that the
/// temporary it is built in lives in this frame, not in `main`'s for the
/// whole run.
#[inline(never)]
fn init(slot: &'static mut MaybeUninit<Controller>) -> Option<&'static mut Controller> {
    Some(slot.write(Controller::new()?))
}

#[entry]
fn main() -> ! {
    static mut STATE: MaybeUninit<Controller> = MaybeUninit::uninit();
    stack::paint();
    let Some(c) = init(STATE) else {
        out::exit(false)
    };
    let init_stack = stack::high_water();
    stack::paint();

    let mut inputs = Synthetic::new();
    let mut schedule = IdSchedule(None);
    let mut pings = [Ping {
        sensor: SonarId::Front,
        at: Instant::ZERO,
        echo: Echo::None,
    }; 2];
    let (mut errors, mut mismatches, mut checksum) = (0_u32, 0_u32, 0_u32);
    for n in 0..IDENTIFY_TICKS + DRIVE_TICKS {
        let now = Instant::from_micros(u64::from(n) * config::CONTROL_PERIOD.as_micros());
        if n == IDENTIFY_TICKS {
            c.supervisor.fix_unconverged();
        }
        let target = if n < IDENTIFY_TICKS {
            Tracks::both(inputs.identification_speed())
        } else {
            Tracks::both(config::DRIVE_SPEED_MM_S)
        };
        let identifying = c.supervisor.mode() != Mode::Fixed;
        let due = identifying && schedule.due(now);
        let k = inputs.pings(now, &mut pings);
        let before = c.supervisor.identifier().calls();
        let result = fw_ctl_tick(
            c,
            now,
            target,
            inputs.measured,
            pings.get(..k).unwrap_or(&[]),
        );
        if (c.supervisor.identifier().calls() != before) != due {
            mismatches += 1;
        }
        match result {
            Ok(command) => {
                checksum =
                    checksum.rotate_left(5) ^ command.left.to_bits() ^ command.right.to_bits();
                inputs.respond(command);
            }
            Err(_) => errors += 1,
        }
    }
    let run_stack = stack::high_water();

    let s = &c.supervisor;
    #[allow(clippy::cast_possible_truncation)]
    let c_r_ppm = (s.compensation().ratio() * 1e6) as i32;
    let updates = s.identifier().calls();
    let good = c.estimator.counters().good;
    let fixed = s.mode() == Mode::Fixed && s.calibration().is_some();
    let passed = errors == 0 && mismatches == 0 && updates >= 55 && fixed && good > 700;
    Out::new()
        .str("controller: ticks ")
        .u32(IDENTIFY_TICKS + DRIVE_TICKS)
        .str(" (identifying ")
        .u32(IDENTIFY_TICKS)
        .str(")")
        .str(", identifier updates ")
        .u32(updates)
        .str(", good headings ")
        .u32(good)
        .str(", errors ")
        .u32(errors)
        .str(", schedule mismatches ")
        .u32(mismatches)
        .str("\ncontroller: C_R fixed at ")
        .i32(c_r_ppm)
        .str(" ppm, command checksum ")
        .hex(checksum)
        .str("\nstack: init ")
        .u32(u32::try_from(init_stack).unwrap_or(u32::MAX))
        .str(" bytes, run ")
        .u32(u32::try_from(run_stack).unwrap_or(u32::MAX))
        .str(" bytes (of ")
        .u32(u32::try_from(stack::size()).unwrap_or(u32::MAX))
        .str(")\nstate: shaper ")
        .u32(size_of::<CommandShaper>() as u32)
        .str(" bytes, estimator ")
        .u32(size_of::<TwinSonar>() as u32)
        .str(", supervisor ")
        .u32(size_of::<Supervisor<Id>>() as u32)
        .str(" (identifier ")
        .u32(size_of::<Id>() as u32)
        .str(")\n")
        .str(if passed { "PASS\n" } else { "FAIL\n" });
    out::exit(passed)
}
