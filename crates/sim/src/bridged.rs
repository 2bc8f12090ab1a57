//! The controller on the laptop, the robot behind a serial bridge: the
//! runner's stack for `crosstrack run SCENARIO --port DEVICE`.
//!
//! One [`BridgeClient`] carries everything, shared through
//! [`Shared`] handles: the HCTL-1100 bus cycles of both track drivers (a
//! [`DualHctlBus`] over the client as its [`ParallelBus`]), the sonar pings
//! (the client as the executive's `OrientationSensor`), and — emulation
//! only — time, truth and restarts. The client runs with write-behind, so
//! a register write is one round trip and a read two.
//!
//! Each phase and run starts with `Reset { seed }` (the seeds the
//! in-process runner gives its plants), then a fresh [`DualHctlBus::init`]
//! on the new board; time advances by `AdvanceTime` once per control
//! period. The peer must be an emulator (`crosstrack emulate`): a real
//! robot cannot be reset, advanced or asked for the truth, and refuses.
//!
//! [`ParallelBus`]: crosstrack_hal::parallel_bus::ParallelBus

use std::cell::{Cell, RefCell};
use std::io::{Read, Write};

use crosstrack_core::time::Instant;
use crosstrack_core::tracks::Tracks;
use crosstrack_dg96::bridge::host::{BridgeClient, ClientConfig, ClientError};
use crosstrack_dg96::bridge::message::ErrorCode;
use crosstrack_dg96::hctl_bus::{
    BusTiming, Chip, DualHctlBus, HctlBusError, NoDelay, PinAssignment, SharedChipBus,
};
use crosstrack_hal::shared::{Shared, SharedError};
use crosstrack_hctl1100::driver::{DriverConfig, Hctl1100};

use crate::plant::{PlantConfig, Truth};
use crate::register::{HctlLoop, register_level};
use crate::runner::{RunError, Stack};

/// The bridge client as the DG96 bus and as the sonar pair.
type Link<'c, T> = Shared<'c, BridgeClient<T>>;

/// One phase or run over the bridge: see the [module docs](self).
pub(crate) struct BridgedStack<'c, T> {
    client: &'c RefCell<BridgeClient<T>>,
    bus: RefCell<DualHctlBus<Link<'c, T>, NoDelay>>,
    driver: DriverConfig,
    now: Cell<Instant>,
}

fn link(e: impl core::fmt::Display) -> RunError {
    RunError::Link(e.to_string())
}

fn busy() -> RunError {
    RunError::Link("the bridge client is in use".to_string())
}

impl<'c, T: Read + Write> BridgedStack<'c, T> {
    /// Restarts the emulated world with `seed` and initialises the bus.
    ///
    /// # Errors
    /// [`RunError::Link`] when the bridge does not answer or is not an
    /// emulator; [`RunError::Scenario`] when the drive loops cannot be
    /// matched at register level.
    pub(crate) fn new(
        client: &'c RefCell<BridgeClient<T>>,
        functional: &PlantConfig,
        seed: u64,
    ) -> Result<Self, RunError> {
        let (_, driver) = register_level(functional, &HctlLoop::default()).map_err(|e| {
            crate::scenario::ScenarioError::Invalid {
                key: "stack",
                reason: e.to_string(),
            }
        })?;
        let now = client
            .try_borrow_mut()
            .map_err(|_| busy())?
            .reset_world(seed)
            .map_err(not_an_emulator)?;
        let mut bus = DualHctlBus::new(
            Shared::new(client),
            PinAssignment::default(),
            BusTiming::default(),
            NoDelay,
        );
        bus.init().map_err(hctl_error)?;
        Ok(Self {
            client,
            bus: RefCell::new(bus),
            driver,
            now: Cell::new(now),
        })
    }
}

fn hctl_error(e: HctlBusError<SharedError<ClientError>>) -> RunError {
    match e {
        HctlBusError::Bus(SharedError::Device(e)) => link(e),
        other => link(format_args!("{other:?}")),
    }
}

fn not_an_emulator(e: ClientError) -> RunError {
    match e {
        ClientError::Remote {
            code: ErrorCode::Unsupported,
            ..
        } => RunError::Link(
            "the bridge is not an emulator (it refused Reset): \
             `crosstrack run --port` scores runs and needs `crosstrack emulate` on the other end"
                .to_string(),
        ),
        e => link(e),
    }
}

impl<'c, T: Read + Write + 'c> Stack for BridgedStack<'c, T> {
    type Drive<'a>
        = Hctl1100<SharedChipBus<'a, Link<'c, T>, NoDelay>>
    where
        Self: 'a;
    type Sonar<'a>
        = Link<'c, T>
    where
        Self: 'a;
    type Heading<'a>
        = crosstrack_hal::orientation::NoHeading
    where
        Self: 'a;

    fn heading(&self) -> crosstrack_hal::orientation::NoHeading {
        crosstrack_hal::orientation::NoHeading
    }

    fn drives(&self) -> Tracks<Self::Drive<'_>> {
        Tracks::new(
            Hctl1100::new(SharedChipBus::new(&self.bus, Chip::Left), self.driver),
            Hctl1100::new(SharedChipBus::new(&self.bus, Chip::Right), self.driver),
        )
    }

    /// Not emulated: the protocol has no brown-out request (yet).
    fn brown_out(&self) -> Result<(), RunError> {
        Err(RunError::Link(
            "faults.power_cut_at_s is not emulated over the bridge".to_string(),
        ))
    }

    /// Not emulated: the protocol cannot turn the emulator's sonars.
    fn set_sonar_facing(&self, _side: crosstrack_sonar::WallSide) -> Result<(), RunError> {
        Err(RunError::Link(
            "identify.protocol = \"out_and_back\" is not emulated over the bridge".to_string(),
        ))
    }

    fn sonar(&self) -> Link<'c, T> {
        Shared::new(self.client)
    }

    fn truth(&self) -> Result<Truth, RunError> {
        self.client
            .try_borrow_mut()
            .map_err(|_| busy())?
            .truth()
            .map_err(link)
    }

    fn advance_to(&self, until: Instant) -> Result<(), RunError> {
        let now = self.now.get();
        let Some(by) = until.checked_duration_since(now) else {
            return Ok(());
        };
        let reached = self
            .client
            .try_borrow_mut()
            .map_err(|_| busy())?
            .advance_time(by.as_micros())
            .map_err(link)?;
        self.now.set(reached);
        if reached < until {
            return Err(RunError::Link(format!(
                "the emulator stopped at {} µs instead of {} µs",
                reached.as_micros(),
                until.as_micros()
            )));
        }
        Ok(())
    }
}

/// Prepares `client` for scored runs: `Hello` (if not yet exchanged),
/// write-behind on, and the scenario's sonar baseline.
///
/// # Errors
/// [`RunError::Link`] when the bridge does not answer `Hello` or has no
/// virtual time.
pub(crate) fn prepare<T: Read + Write>(
    client: &mut BridgeClient<T>,
    baseline_mm: f32,
) -> Result<(), RunError> {
    client.set_config(ClientConfig {
        write_behind: true,
        baseline_mm,
        ..client.config()
    });
    let info = match client.info() {
        Some(info) => info,
        None => client.hello().map_err(link)?,
    };
    if !info.virtual_time {
        return Err(RunError::Link(
            "the bridge has no virtual time: it is a robot, not `crosstrack emulate`".to_string(),
        ));
    }
    Ok(())
}

/// Refuses to score runs against a robot other than the one `scenario`
/// describes: the emulator's [`PlantIdentity`] must be the scenario's
/// ([`crate::emulation::plant_identity`]), so that the runs' `c_r_true`
/// and errors are the truth of the robot that drove them.
///
/// # Errors
/// [`RunError::Scenario`] (key `plant`) for a different robot, with both
/// true `C_R`s; [`RunError::Link`] when the emulator does not say.
pub(crate) fn same_robot<T: Read + Write>(
    scenario: &crate::scenario::Scenario,
    client: &mut BridgeClient<T>,
) -> Result<(), RunError> {
    let ours = crate::emulation::plant_identity(scenario)?;
    let theirs = client.plant().map_err(|e| match e {
        ClientError::Remote {
            code: ErrorCode::Unsupported,
            ..
        } => RunError::Link(
            "the emulator does not say which robot it simulates (GetPlant): \
             the runs could not be scored against its truth"
                .to_string(),
        ),
        e => link(e),
    })?;
    if theirs.fingerprint != ours.fingerprint {
        return Err(RunError::Scenario(
            crate::scenario::ScenarioError::Invalid {
                key: "plant",
                reason: format!(
                    "the emulator simulates another robot (its C_R is {:.5}, this scenario's {:.5}): \
                 give `crosstrack run --port` the same [plant] and [sonar] as `crosstrack emulate`",
                    theirs.c_r_true, ours.c_r_true
                ),
            },
        ));
    }
    Ok(())
}
