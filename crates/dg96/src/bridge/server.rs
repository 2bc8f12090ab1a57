//! The bridge side (`no_std`, no heap): bytes in, port operations on a
//! [`ParallelBus`], bytes out.
//!
//! [`BridgeServer`] owns the board (any [`ParallelBus`]) and a [`World`]
//! (the clock, the sonars, and for an emulator the simulated time). Feed it
//! every received byte; whenever a byte completes a request frame it returns
//! the encoded response to transmit.
//!
//! # Exactly once
//!
//! The host retries a request whose response it did not get, **with the
//! same sequence number**. The server keeps the last request it executed
//! and its encoded response: a request with the same sequence number, type
//! and payload is a retry, and is answered with the cached response without
//! being executed again (a retried `WritePort` or `WriteBit` must not act
//! twice, a retried `ReadPort` returns the value read the first time). A
//! request with the same sequence number but a different content (a host
//! that restarted) is executed.
//!
//! # What is answered
//!
//! | Received | Answer |
//! |---|---|
//! | a valid new request | executed once; its response |
//! | a retry of the last request | the cached response, not executed |
//! | a valid frame of unknown type, or a malformed payload | `Error(BadRequest)` (cached like any answer) |
//! | a frame with a bad CRC, escape or length | nothing (counted in [`DecoderStats`]) |
//! | a response frame (an echo) | nothing (counted in [`ServerStats::ignored`]) |
//!
//! # Link watchdog
//!
//! The server notes [`World::now`] at every valid request frame (new,
//! retried or malformed; response frames do not count).
//! [`BridgeServer::link_idle`] is the time since then, and the link is lost
//! when it exceeds [`LINK_TIMEOUT`] (250 ms): the laptop crashed, the cable
//! is off, or the line is too noisy for any frame to pass its CRC. The
//! chips would hold their last command for ever, so the firmware then
//! ramps both tracks to a stop itself ([`crate::failsafe`]), on the board
//! the server owns, taken over with
//! [`DualHctlBus::attach`](crate::hctl_bus::DualHctlBus::attach) — bit
//! writes only, no reset: the chips stay in their control mode — every few
//! ms until a valid frame arrives. That frame resets the watchdog, and the
//! next pass resets the ramp; the laptop then owns the chips again.
//!
//! The bridge firmware's main loop:
//!
//! ```no_run
//! use crosstrack_dg96::board::{Board, Unconnected};
//! use crosstrack_dg96::bridge::server::BridgeServer;
//! use crosstrack_dg96::failsafe::{self, LinkState, RampToStop};
//! use crosstrack_dg96::hctl_bus::{BusTiming, NoDelay, PinAssignment};
//! # use crosstrack_dg96::bridge::server::{Unsupported, World};
//! # use crosstrack_hal::{orientation::Ping, time::Instant};
//! # struct Robot;
//! # impl World for Robot {
//! #     fn now(&mut self) -> Instant { Instant::ZERO }
//! #     fn advance(&mut self, _: u64) -> Result<Instant, Unsupported> { Err(Unsupported) }
//! #     fn poll_sonar(&mut self) -> Option<Ping> { None }
//! # }
//! # fn uart_read() -> Option<u8> { None }
//! # fn uart_write(_: &[u8]) {}
//! # fn millis() -> u64 { 0 }
//! # fn led(_: bool) {}
//! /// How often the failsafe steps while the link is lost.
//! const FAILSAFE_PERIOD_MS: u64 = 5;
//!
//! let mut server = BridgeServer::new(Board::new(Unconnected), Robot);
//! let mut ramp = RampToStop::default(); // 500 mm/s² for the paper's robot
//! let mut next_check = 0;
//! loop {
//!     // 1. Every received byte; a completed request is answered at once.
//!     while let Some(byte) = uart_read() {
//!         if let Some(response) = server.push(byte) {
//!             uart_write(response);
//!         }
//!     }
//!     // 2. Every few ms, the watchdog: a ramp step while the link is lost
//!     //    (`link_idle() > LINK_TIMEOUT`), a ramp reset while it is alive.
//!     if millis() >= next_check {
//!         next_check = millis() + FAILSAFE_PERIOD_MS;
//!         let state = failsafe::watch_link(
//!             &mut server,
//!             &mut ramp,
//!             PinAssignment::DEFAULT,
//!             BusTiming::DEFAULT,
//!             NoDelay, // or the MCU's delay, if its port accesses are faster than 1 µs
//!         );
//!         // A failed step is retried at the next check.
//!         led(matches!(state, Ok(LinkState::Lost(_)) | Err(_)));
//!     }
//! }
//! ```
//!
//! A step is 2 register reads and at most 2 writes per chip (about 80 port
//! operations with the attach); the UART must buffer the bytes that arrive
//! meanwhile (a FIFO or DMA: at 115 200 Bd that is about one byte per
//! 87 µs).

use super::frame::{Decoder, DecoderStats, Direction, Frame, MAX_ENCODED_LEN, encode};
use super::message::{
    BoardInfo, ErrorCode, MAX_BATCH_OPS, MAX_PINGS, Op, PROTOCOL_VERSION, ParseError, Pings,
    PlantIdentity, Request, Response, Truth, Values,
};
use crosstrack_core::time::{Duration, Instant};
use crosstrack_hal::orientation::Ping;
use crosstrack_hal::parallel_bus::{Error as _, ParallelBus};

/// How long the bridge may go without a valid request frame before the link
/// counts as lost and [`failsafe::watch_link`](crate::failsafe::watch_link)
/// starts ramping the tracks to a stop: 250 ms. A live laptop sends a frame
/// at least every control period (30 ms), and after a lost frame its retry
/// follows within the client's timeout (100 ms by default): keep that
/// timeout well below 250 ms, or a single lost frame trips the failsafe.
/// 250 ms is about 40 mm of travel at 150 mm/s before the ramp begins.
pub const LINK_TIMEOUT: Duration = Duration::from_millis(250);

/// [`World::advance`] on a peer without simulated time (a real robot).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct Unsupported;

impl core::fmt::Display for Unsupported {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str("not supported by this bridge")
    }
}

impl core::error::Error for Unsupported {}

/// What the bridge's side offers beyond the board: its clock, the sonars,
/// and (emulation only) simulated time.
pub trait World {
    /// The bridge's time, µs since its epoch; never decreasing.
    fn now(&mut self) -> Instant;

    /// Emulation: advances the simulated world by `us` µs and returns the
    /// new time. A real robot returns `Err(Unsupported)`.
    ///
    /// # Errors
    /// [`Unsupported`] when there is no simulated time.
    fn advance(&mut self, us: u64) -> Result<Instant, Unsupported>;

    /// The oldest ping not yet returned, or `None`.
    fn poll_sonar(&mut self) -> Option<Ping>;

    /// `true` (once) when pings were lost since the last call (a queue
    /// overflowed). The default never loses any.
    fn take_overrun(&mut self) -> bool {
        false
    }

    /// `true` when [`World::advance`] works (announced in
    /// [`Request::Hello`]'s answer). The default: `false`.
    fn virtual_time(&self) -> bool {
        false
    }

    /// Emulation: the simulated robot's true state. The default (a real
    /// robot): `None`, answered `Error(Unsupported)`.
    fn truth(&mut self) -> Option<Truth> {
        None
    }

    /// Emulation: restarts the simulated world — plant, chips, board — at
    /// time 0 with `seed`, and returns its time. The default (a real robot):
    /// `Err(Unsupported)`.
    ///
    /// # Errors
    /// [`Unsupported`] when there is no simulated world.
    fn reset(&mut self, seed: u64) -> Result<Instant, Unsupported> {
        let _ = seed;
        Err(Unsupported)
    }

    /// Emulation: which robot the world simulates. The default (a real
    /// robot, or an emulator that does not say): `None`, answered
    /// `Error(Unsupported)`.
    fn plant(&mut self) -> Option<PlantIdentity> {
        None
    }
}

impl<T: World + ?Sized> World for &mut T {
    fn plant(&mut self) -> Option<PlantIdentity> {
        T::plant(self)
    }
    fn now(&mut self) -> Instant {
        T::now(self)
    }
    fn advance(&mut self, us: u64) -> Result<Instant, Unsupported> {
        T::advance(self, us)
    }
    fn poll_sonar(&mut self) -> Option<Ping> {
        T::poll_sonar(self)
    }
    fn take_overrun(&mut self) -> bool {
        T::take_overrun(self)
    }
    fn virtual_time(&self) -> bool {
        T::virtual_time(self)
    }
    fn truth(&mut self) -> Option<Truth> {
        T::truth(self)
    }
    fn reset(&mut self, seed: u64) -> Result<Instant, Unsupported> {
        T::reset(self, seed)
    }
}

/// What the server has done since it was made (counters saturate at
/// `u32::MAX`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct ServerStats {
    /// Requests executed (including those answered `BadRequest`).
    pub executed: u32,
    /// Retries answered from the cache, not executed.
    pub duplicates: u32,
    /// Requests answered `Error(BadRequest)`.
    pub bad_requests: u32,
    /// Valid frames that were not requests (echoes of responses).
    pub ignored: u32,
    /// The frame decoder's counters (malformed frames, garbage).
    pub decoder: DecoderStats,
}

/// The bridge: see the [module docs](self).
///
/// ```
/// use crosstrack_dg96::board::{Board, Unconnected};
/// use crosstrack_dg96::bridge::frame::{encode, Decoder, MAX_ENCODED_LEN};
/// use crosstrack_dg96::bridge::message::{Request, Response};
/// use crosstrack_dg96::bridge::server::{BridgeServer, Unsupported, World};
/// use crosstrack_hal::orientation::Ping;
/// use crosstrack_hal::time::Instant;
///
/// struct Stopped;
/// impl World for Stopped {
///     fn now(&mut self) -> Instant { Instant::from_millis(5) }
///     fn advance(&mut self, _us: u64) -> Result<Instant, Unsupported> { Err(Unsupported) }
///     fn poll_sonar(&mut self) -> Option<Ping> { None }
/// }
///
/// let mut server = BridgeServer::new(Board::new(Unconnected), Stopped);
/// let mut wire = [0; MAX_ENCODED_LEN];
/// let n = encode(&Request::ReadPort { port: 4 }.emit(9), &mut wire)?;
/// let mut answer = Vec::new();
/// server.feed(&wire[..n], |bytes| answer.extend_from_slice(bytes));
///
/// let frame = Decoder::new().feed(&answer).next().unwrap()?;
/// assert_eq!(frame.seq(), 9);
/// assert_eq!(Response::parse(&frame)?, Response::Value(0xFF)); // an input, floating
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct BridgeServer<B, W> {
    bus: B,
    world: W,
    decoder: Decoder,
    /// The last request executed, and its encoded response.
    last: Option<Frame>,
    tx: [u8; MAX_ENCODED_LEN],
    tx_len: usize,
    stats: ServerStats,
    /// The world's time of the last valid request frame (the link
    /// watchdog).
    last_request_at: Option<Instant>,
}

impl<B: ParallelBus, W: World> BridgeServer<B, W> {
    /// A server for `bus` and `world`, with nothing received yet.
    pub const fn new(bus: B, world: W) -> Self {
        Self {
            bus,
            world,
            decoder: Decoder::new(),
            last: None,
            tx: [0; MAX_ENCODED_LEN],
            tx_len: 0,
            stats: ServerStats {
                executed: 0,
                duplicates: 0,
                bad_requests: 0,
                ignored: 0,
                decoder: Decoder::new().stats(),
            },
            last_request_at: None,
        }
    }

    /// Takes one received byte. When it completes a request frame, returns
    /// the encoded response to transmit (at most [`MAX_ENCODED_LEN`] bytes).
    pub fn push(&mut self, byte: u8) -> Option<&[u8]> {
        match self.decoder.push(byte) {
            Some(Ok(frame)) => self.handle(&frame),
            Some(Err(_)) | None => None,
        }
    }

    /// Takes received bytes, calling `tx` with each response to transmit,
    /// in order.
    pub fn feed(&mut self, bytes: &[u8], mut tx: impl FnMut(&[u8])) {
        for &b in bytes {
            if let Some(response) = self.push(b) {
                tx(response);
            }
        }
    }

    /// Handles one decoded frame (what [`BridgeServer::push`] does once a
    /// frame is complete); returns the encoded response, if any.
    pub fn handle(&mut self, frame: &Frame) -> Option<&[u8]> {
        if frame.direction() != Direction::Request {
            self.stats.ignored = self.stats.ignored.saturating_add(1);
            return None;
        }
        // Any valid request — new, retried or malformed — proves the laptop
        // is there; an echo of our own response does not.
        self.last_request_at = Some(self.world.now());
        if self.last.as_ref() == Some(frame) {
            self.stats.duplicates = self.stats.duplicates.saturating_add(1);
            return self.cached();
        }
        let response = match Request::parse(frame) {
            Ok(request) => self.execute(&request),
            Err(ParseError::WrongDirection) => return None,
            Err(ParseError::UnknownType(_) | ParseError::BadLength | ParseError::BadValue) => {
                self.stats.bad_requests = self.stats.bad_requests.saturating_add(1);
                Response::error(ErrorCode::BadRequest)
            }
        };
        self.stats.executed = self.stats.executed.saturating_add(1);
        self.tx_len = encode(&response.emit(frame.seq()), &mut self.tx).unwrap_or(0);
        self.last = Some(*frame);
        self.cached()
    }

    /// Executes `request` now (no duplicate check, nothing cached) and
    /// returns its response.
    pub fn execute(&mut self, request: &Request) -> Response {
        let bus = |r: Result<(), B::Error>| match r {
            Ok(()) => Response::Done,
            Err(e) => Response::error(ErrorCode::Bus(e.kind())),
        };
        match *request {
            Request::Hello { .. } => Response::Hello(self.info()),
            Request::SetDirection { port, mask } => bus(self.bus.set_direction(port, mask)),
            Request::WritePort { port, value } => bus(self.bus.write(port, value)),
            Request::ReadPort { port } => match self.bus.read(port) {
                Ok(v) => Response::Value(v),
                Err(e) => Response::error(ErrorCode::Bus(e.kind())),
            },
            Request::WriteBit { port, bit, value } => bus(self.bus.write_bit(port, bit, value)),
            Request::Batch(ref batch) => self.batch(batch.ops()),
            Request::PollSonar => {
                let mut pings = Pings::new();
                while !pings.is_full() {
                    match self.world.poll_sonar() {
                        Some(p) => {
                            pings.push(p);
                        }
                        None => break,
                    }
                }
                Response::Pings {
                    pings,
                    overrun: self.world.take_overrun(),
                }
            }
            Request::GetTime => Response::Time(self.world.now()),
            Request::AdvanceTime { us } => match self.world.advance(us) {
                Ok(t) => Response::Time(t),
                Err(Unsupported) => Response::error(ErrorCode::Unsupported),
            },
            Request::GetTruth => self
                .world
                .truth()
                .map_or(Response::error(ErrorCode::Unsupported), Response::Truth),
            Request::Reset { seed } => match self.world.reset(seed) {
                Ok(t) => Response::Time(t),
                Err(Unsupported) => Response::error(ErrorCode::Unsupported),
            },
            Request::GetPlant => self
                .world
                .plant()
                .map_or(Response::error(ErrorCode::Unsupported), Response::Plant),
        }
    }

    /// What this bridge announces in its answer to [`Request::Hello`].
    pub fn info(&self) -> BoardInfo {
        BoardInfo {
            protocol_version: PROTOCOL_VERSION,
            port_count: self.bus.port_count(),
            max_batch_ops: u8::try_from(MAX_BATCH_OPS).unwrap_or(u8::MAX),
            max_pings: u8::try_from(MAX_PINGS).unwrap_or(u8::MAX),
            virtual_time: self.world.virtual_time(),
        }
    }

    /// The counters.
    #[must_use]
    pub fn stats(&self) -> ServerStats {
        ServerStats {
            decoder: self.decoder.stats(),
            ..self.stats
        }
    }

    /// The link watchdog: the time since the last valid request frame (any
    /// CRC-checked request, retries and malformed ones included; not
    /// response frames, so a line that echoes the bridge's own answers does
    /// not keep it alive), by [`World::now`]; `None` before the first. The
    /// link is lost when this exceeds [`LINK_TIMEOUT`]; see the [module
    /// docs](self#link-watchdog).
    pub fn link_idle(&mut self) -> Option<Duration> {
        let last = self.last_request_at?;
        Some(self.world.now().saturating_duration_since(last))
    }

    /// The world's time of the last valid request frame, if any (see
    /// [`BridgeServer::link_idle`]).
    #[must_use]
    pub const fn last_request_at(&self) -> Option<Instant> {
        self.last_request_at
    }

    /// The board.
    pub const fn bus(&self) -> &B {
        &self.bus
    }

    /// The board, mutably.
    pub const fn bus_mut(&mut self) -> &mut B {
        &mut self.bus
    }

    /// The world.
    pub const fn world(&self) -> &W {
        &self.world
    }

    /// The world, mutably.
    pub const fn world_mut(&mut self) -> &mut W {
        &mut self.world
    }

    /// Gives the board and the world back.
    pub fn release(self) -> (B, W) {
        (self.bus, self.world)
    }

    fn cached(&self) -> Option<&[u8]> {
        self.tx.get(..self.tx_len).filter(|b| !b.is_empty())
    }

    fn batch(&mut self, ops: &[Op]) -> Response {
        let mut values = Values::new();
        for (index, op) in (0_u8..).zip(ops) {
            let result = match *op {
                Op::SetDirection { port, mask } => self.bus.set_direction(port, mask),
                Op::Write { port, value } => self.bus.write(port, value),
                Op::Read { port } => self.bus.read(port).map(|v| {
                    values.push(v);
                }),
                Op::WriteBit { port, bit, value } => self.bus.write_bit(port, bit, value),
            };
            if let Err(e) = result {
                return Response::Error {
                    code: ErrorCode::Bus(e.kind()),
                    index,
                };
            }
        }
        Response::Batch(values)
    }
}
