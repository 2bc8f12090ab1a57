//! The emulated robot behind the serial bridge: the register-level world of
//! [`register`] — the DG96 model, two emulated HCTL-1100s,
//! the motor-level plant and its sonars — served through a
//! [`BridgeServer`] to a controller on the other end of a serial link
//! (`crosstrack emulate`).
//!
//! ```text
//! laptop: executive ─ drivers ─ DualHctlBus ─ BridgeClient ══ serial ══ BridgeServer ─ Board ─ chips ─ motors ─ plant
//!                                                                            └─ EmulatedWorld: time, pings, truth, reset
//! ```
//!
//! The server owns a [`Shared`] handle on the board for the port
//! operations; [`EmulatedWorld`] holds another, because advancing time runs
//! the chips on the board's cable in lockstep with the physics
//! ([`register::lockstep`], the same function the in-process register
//! stack uses). Nothing moves between requests: the controller advances the
//! world with `AdvanceTime` once per control period, so a run over the
//! bridge computes exactly what the in-process register-level run computes.
//!
//! # Requests an emulator answers differently from a robot
//!
//! | Request | Answer |
//! |---|---|
//! | `AdvanceTime { us }` | runs the world `us` µs (at most [`MAX_ADVANCE`] per request; more is refused as unsupported, so a bad request cannot hang the emulator) |
//! | `GetTruth` | the plant's true pose, ground speeds and slips |
//! | `Reset { seed }` | a new plant with `seed` and a new board with reset chips, at time 0 |
//! | `GetPlant` | the robot's [`PlantIdentity`] (when the emulator was given one: [`plant_identity`]) |

use core::cell::RefCell;

use crosstrack_core::Error;
use crosstrack_core::time::{Duration, Instant};
use crosstrack_dg96::bridge::message::{PlantIdentity, Truth};
use crosstrack_dg96::bridge::server::{BridgeServer, Unsupported, World};
use crosstrack_hal::orientation::Ping;
use crosstrack_hal::shared::Shared;

use crate::plant::{Plant, PlantConfig};
use crate::register::{self, BoardModel, HctlLoop};

/// The longest `AdvanceTime` an emulator executes in one request: 60 s.
pub const MAX_ADVANCE: Duration = Duration::from_secs(60);

/// The bridge server of an emulated robot.
pub type EmulatorServer<'a> = BridgeServer<Shared<'a, BoardModel>, EmulatedWorld<'a>>;

/// What the emulator's bridge offers beyond the board: simulated time, the
/// sonar pings, the truth, and restarts. See the [module docs](self).
#[derive(Debug)]
pub struct EmulatedWorld<'a> {
    board: &'a RefCell<BoardModel>,
    motors: PlantConfig,
    hctl: HctlLoop,
    plant: Plant,
    overruns_seen: u32,
    identity: Option<PlantIdentity>,
}

impl<'a> EmulatedWorld<'a> {
    /// The world of the functional plant `functional` at register level
    /// ([`register::register_level`]), started with `seed`; puts a fresh
    /// board with reset chips into `board`.
    ///
    /// # Errors
    /// As [`register::register_level`] and [`Plant::new`];
    /// [`Error::InvalidState`] if `board` is borrowed.
    pub fn new(
        functional: &PlantConfig,
        hctl: &HctlLoop,
        seed: u64,
        board: &'a RefCell<BoardModel>,
    ) -> Result<Self, Error> {
        let (motors, _) = register::register_level(functional, hctl)?;
        let plant = Plant::new(motors, seed)?;
        let mut world = Self {
            board,
            motors,
            hctl: *hctl,
            plant,
            overruns_seen: 0,
            identity: None,
        };
        world.restart(seed)?;
        Ok(world)
    }

    /// The plant (the truth).
    #[must_use]
    pub const fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Says which robot this is when asked (`GetPlant`).
    #[must_use]
    pub const fn with_identity(mut self, identity: PlantIdentity) -> Self {
        self.identity = Some(identity);
        self
    }

    fn restart(&mut self, seed: u64) -> Result<(), Error> {
        let mut board = self
            .board
            .try_borrow_mut()
            .map_err(|_| Error::InvalidState("the emulated board is in use"))?;
        self.plant = Plant::new(self.motors, seed)?;
        *board = register::board(&self.hctl);
        self.overruns_seen = 0;
        Ok(())
    }
}

impl World for EmulatedWorld<'_> {
    fn now(&mut self) -> Instant {
        self.plant.now()
    }

    /// # Errors
    /// [`Unsupported`] beyond [`MAX_ADVANCE`], or (which the server's
    /// one-request-at-a-time order rules out) with the board borrowed.
    fn advance(&mut self, us: u64) -> Result<Instant, Unsupported> {
        let by = Duration::from_micros(us);
        if by > MAX_ADVANCE {
            return Err(Unsupported);
        }
        let mut board = self.board.try_borrow_mut().map_err(|_| Unsupported)?;
        let until = self.plant.now().saturating_add(by);
        register::lockstep(&mut self.plant, board.device_mut(), until);
        Ok(self.plant.now())
    }

    fn poll_sonar(&mut self) -> Option<Ping> {
        self.plant.pop_ping()
    }

    fn take_overrun(&mut self) -> bool {
        let overruns = self.plant.sonar_overruns();
        let lost = overruns != self.overruns_seen;
        self.overruns_seen = overruns;
        lost
    }

    fn virtual_time(&self) -> bool {
        true
    }

    fn truth(&mut self) -> Option<Truth> {
        Some(self.plant.truth())
    }

    fn reset(&mut self, seed: u64) -> Result<Instant, Unsupported> {
        self.restart(seed).map_err(|_| Unsupported)?;
        Ok(self.plant.now())
    }

    fn plant(&mut self) -> Option<PlantIdentity> {
        self.identity
    }
}

/// The identity of the robot `scenario` describes: the CRC-32 of its
/// `[plant]` and `[sonar]` sections as TOML (every key, defaults
/// included), and its true `C_R`. Both ends of a bridge compute it from
/// their scenarios: equal identities are the same robot.
///
/// # Errors
/// [`crate::scenario::ScenarioError`] for an invalid scenario.
#[cfg(feature = "std")]
pub fn plant_identity(
    scenario: &crate::scenario::Scenario,
) -> Result<PlantIdentity, crate::scenario::ScenarioError> {
    #[derive(serde::Serialize)]
    struct Robot<'a> {
        plant: &'a crate::scenario::PlantSection,
        sonar: &'a crate::scenario::SonarSection,
    }
    let c_r_true = scenario.plant_config()?.c_r_true();
    let text = toml::to_string(&Robot {
        plant: &scenario.plant,
        sonar: &scenario.sonar,
    })
    .unwrap_or_default();
    Ok(PlantIdentity {
        fingerprint: crosstrack_hal::calibration::crc32(text.as_bytes()),
        c_r_true,
    })
}

/// The bridge server of the emulated robot for `functional` (see
/// [`EmulatedWorld::new`]), on `board`, telling `identity` when asked.
///
/// # Errors
/// As [`EmulatedWorld::new`].
pub fn server<'a>(
    functional: &PlantConfig,
    hctl: &HctlLoop,
    seed: u64,
    board: &'a RefCell<BoardModel>,
    identity: Option<PlantIdentity>,
) -> Result<EmulatorServer<'a>, Error> {
    let mut world = EmulatedWorld::new(functional, hctl, seed, board)?;
    world.identity = identity;
    Ok(BridgeServer::new(Shared::new(board), world))
}
