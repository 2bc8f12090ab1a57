//! The messages: typed [`Request`]s (host → bridge) and [`Response`]s
//! (bridge → host), each with `parse(&Frame)` and `emit(seq) -> Frame`.
//!
//! Every request is answered by exactly one response with the same
//! sequence number. All multi-byte integers are **little-endian**.
//!
//! # Requests
//!
//! | Type | Request | Payload (bytes) | Response |
//! |---|---|---|---|
//! | `0x01` | [`Request::Hello`] | protocol version (1) | [`Response::Hello`] |
//! | `0x02` | [`Request::SetDirection`] | port, output mask (2) | [`Response::Done`] |
//! | `0x03` | [`Request::WritePort`] | port, value (2) | [`Response::Done`] |
//! | `0x04` | [`Request::ReadPort`] | port (1) | [`Response::Value`] |
//! | `0x05` | [`Request::WriteBit`] | port, bit, value 0/1 (3) | [`Response::Done`] |
//! | `0x06` | [`Request::Batch`] | 0–[`MAX_BATCH_OPS`] ops, 1–2 bytes each (see below) | [`Response::Batch`] |
//! | `0x07` | [`Request::PollSonar`] | — | [`Response::Pings`] |
//! | `0x08` | [`Request::GetTime`] | — | [`Response::Time`] |
//! | `0x09` | [`Request::AdvanceTime`] | µs, u64 (8) | [`Response::Time`] (emulation), else `Error(Unsupported)` |
//! | `0x0A` | [`Request::GetTruth`] | — | [`Response::Truth`] (emulation), else `Error(Unsupported)` |
//! | `0x0B` | [`Request::Reset`] | seed, u64 (8) | [`Response::Time`] (emulation), else `Error(Unsupported)` |
//! | `0x0C` | [`Request::GetPlant`] | — | [`Response::Plant`] (emulation), else `Error(Unsupported)` |
//!
//! Any request may instead be answered by [`Response::Error`].
//!
//! # Responses
//!
//! | Type | Response | Payload (bytes) |
//! |---|---|---|
//! | `0x81` | [`Response::Hello`] | protocol version, port count, max batch ops, max pings, capabilities (bit 0: virtual time) (5) |
//! | `0x82` | [`Response::Done`] | — |
//! | `0x83` | [`Response::Value`] | the value read (1) |
//! | `0x86` | [`Response::Batch`] | the values of the batch's reads, in order (0–48) |
//! | `0x87` | [`Response::Pings`] | flags (bit 0: pings were lost), then 0–[`MAX_PINGS`] pings of 13 bytes |
//! | `0x88` | [`Response::Time`] | µs since the bridge's epoch, u64 (8) |
//! | `0x8A` | [`Response::Truth`] | µs (u64), then x, y, heading, left and right ground speed, left and right slip as `f32` bits (36) |
//! | `0x8C` | [`Response::Plant`] | the robot's fingerprint (u32), then its true `C_R` as `f32` bits (8) |
//! | `0xFF` | [`Response::Error`] | code ([`ErrorCode`]), index (2) |
//!
//! A ping is 13 bytes: sensor byte (bit 0: 0 front, 1 rear; bit 1: an echo
//! came back), the instant in µs (u64), the range in mm as the bits of an
//! `f32` (0 when there is no echo). Reserved bits must be 0.
//!
//! # Emulation only
//!
//! `AdvanceTime`, `GetTruth`, `Reset` and `GetPlant` exist so that a
//! laptop can run the controller against an emulated robot (`crosstrack
//! emulate`) faster than real time and score it: the simulated world moves
//! only when told to, tells the true pose, restarts with a seed for each
//! run, and says which robot it simulates (so that the laptop scores the
//! runs against that robot's truth, or refuses a different one). A real
//! bridge answers them `Error(Unsupported)`; controller code never needs
//! them.
//!
//! # Batch ops
//!
//! One op byte `kind << 5 | port` (so batched ports are 0–[`MAX_BATCH_PORT`]
//! (31)), then an argument byte for all but reads:
//!
//! | Kind | Op | Argument |
//! |---|---|---|
//! | 0 | [`Op::SetDirection`] | output mask |
//! | 1 | [`Op::Write`] | value |
//! | 2 | [`Op::Read`] | — (its value goes into the response) |
//! | 3 | [`Op::WriteBit`] clear | bit number |
//! | 4 | [`Op::WriteBit`] set | bit number |
//!
//! The bridge executes the ops in order and stops at the first that fails,
//! answering `Error { code, index }` with the failing op's index (the ops
//! before it have been executed).
//!
//! # Why batches (the throughput arithmetic)
//!
//! At 115 200 Bd with 8N1 a byte takes 10 bits: 11 520 bytes/s, **86.8 µs
//! per byte**. A single port operation as its own request is a 9-byte
//! request frame (2 flags, 3 header, 2 payload, 2 CRC) and a 7–8-byte
//! response: about 17 bytes, **1.5 ms per operation** on the wire, before
//! any turnaround latency (a USB serial adapter adds ~1 ms or more per
//! direction). One HCTL-1100 register access is 8 port operations (write)
//! or 10 (read) (see [`hctl_bus`](crate::hctl_bus)); a control period that
//! reads the 24-bit position of both chips and writes one command byte to
//! each is 2 × (3 × 10 + 8) = 76 operations, 1 272 bytes: **≈ 110 ms** of
//! wire time, far beyond a 30 ms period. Batched, an operation costs 1–2 bytes: those 76
//! operations are 146 op bytes, two [`Request::Batch`] frames of ≤ 96
//! payload bytes (≈ 160 bytes with framing) and two short responses (≈ 20
//! bytes): **≈ 16 ms** of wire time and two turnarounds, which fits (escaped
//! bytes — only `0x7E` and `0x7D` — add one byte each).

use core::fmt;

use super::frame::{Direction, Frame, MAX_PAYLOAD};
use crosstrack_core::dead_reckoning::Pose;
use crosstrack_core::time::Instant;
use crosstrack_core::tracks::Tracks;
use crosstrack_hal::orientation::{Echo, Ping, SonarId};
use crosstrack_hal::parallel_bus::ErrorKind;

/// The message protocol version exchanged by [`Request::Hello`].
pub const PROTOCOL_VERSION: u8 = 1;
/// Most operations in one [`Batch`].
pub const MAX_BATCH_OPS: usize = 48;
/// Highest port number a [`Batch`] op can carry (5 bits).
pub const MAX_BATCH_PORT: u8 = 31;
/// Most pings in one [`Response::Pings`].
pub const MAX_PINGS: usize = 8;
/// Length of one encoded ping, bytes.
pub const PING_LEN: usize = 13;

/// Longest [`Request::Batch`] payload: every op two bytes.
const MAX_BATCH_PAYLOAD: usize = 2 * MAX_BATCH_OPS;
/// Longest [`Response::Pings`] payload: the flags and [`MAX_PINGS`] pings.
const MAX_PINGS_PAYLOAD: usize = 1 + MAX_PINGS * PING_LEN;
// Every message fits in a frame, and the counts in a `Hello` answer's bytes.
const _: () = assert!(MAX_BATCH_PAYLOAD <= MAX_PAYLOAD);
const _: () = assert!(MAX_PINGS_PAYLOAD <= MAX_PAYLOAD);
const _: () = assert!(MAX_BATCH_OPS <= 255);
const _: () = assert!(MAX_PINGS <= 255);

/// The message type bytes.
pub mod msg_type {
    /// [`Request::Hello`](super::Request::Hello).
    pub const HELLO: u8 = 0x01;
    /// [`Request::SetDirection`](super::Request::SetDirection).
    pub const SET_DIRECTION: u8 = 0x02;
    /// [`Request::WritePort`](super::Request::WritePort).
    pub const WRITE_PORT: u8 = 0x03;
    /// [`Request::ReadPort`](super::Request::ReadPort).
    pub const READ_PORT: u8 = 0x04;
    /// [`Request::WriteBit`](super::Request::WriteBit).
    pub const WRITE_BIT: u8 = 0x05;
    /// [`Request::Batch`](super::Request::Batch).
    pub const BATCH: u8 = 0x06;
    /// [`Request::PollSonar`](super::Request::PollSonar).
    pub const POLL_SONAR: u8 = 0x07;
    /// [`Request::GetTime`](super::Request::GetTime).
    pub const GET_TIME: u8 = 0x08;
    /// [`Request::AdvanceTime`](super::Request::AdvanceTime).
    pub const ADVANCE_TIME: u8 = 0x09;
    /// [`Request::GetTruth`](super::Request::GetTruth).
    pub const GET_TRUTH: u8 = 0x0A;
    /// [`Request::Reset`](super::Request::Reset).
    pub const RESET: u8 = 0x0B;
    /// [`Request::GetPlant`](super::Request::GetPlant).
    pub const GET_PLANT: u8 = 0x0C;
    /// [`Response::Hello`](super::Response::Hello).
    pub const HELLO_REPLY: u8 = 0x81;
    /// [`Response::Done`](super::Response::Done).
    pub const DONE: u8 = 0x82;
    /// [`Response::Value`](super::Response::Value).
    pub const VALUE: u8 = 0x83;
    /// [`Response::Batch`](super::Response::Batch).
    pub const BATCH_VALUES: u8 = 0x86;
    /// [`Response::Pings`](super::Response::Pings).
    pub const PINGS: u8 = 0x87;
    /// [`Response::Time`](super::Response::Time).
    pub const TIME: u8 = 0x88;
    /// [`Response::Truth`](super::Response::Truth).
    pub const TRUTH: u8 = 0x8A;
    /// [`Response::Plant`](super::Response::Plant).
    pub const PLANT: u8 = 0x8C;
    /// [`Response::Error`](super::Response::Error).
    pub const ERROR: u8 = 0xFF;
}

/// Why a frame is not a valid message.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ParseError {
    /// A request frame parsed as a response, or the other way round.
    WrongDirection,
    /// No message of that type goes this way.
    UnknownType(u8),
    /// The payload is too short, too long, or holds too many items.
    BadLength,
    /// A field has a value outside its range (a reserved bit set, a bit
    /// value other than 0/1, an unknown batch op kind or error code).
    BadValue,
}

impl fmt::Display for ParseError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::WrongDirection => f.write_str("message sent the wrong way"),
            Self::UnknownType(t) => write!(f, "unknown message type {t:#04x}"),
            Self::BadLength => f.write_str("payload length does not match the message type"),
            Self::BadValue => f.write_str("field value out of range"),
        }
    }
}

impl core::error::Error for ParseError {}

// ---- payload cursor -------------------------------------------------------

struct Reader<'a> {
    rest: &'a [u8],
}

impl<'a> Reader<'a> {
    const fn new(bytes: &'a [u8]) -> Self {
        Self { rest: bytes }
    }

    const fn is_empty(&self) -> bool {
        self.rest.is_empty()
    }

    fn u8(&mut self) -> Result<u8, ParseError> {
        let (b, rest) = self.rest.split_first().ok_or(ParseError::BadLength)?;
        self.rest = rest;
        Ok(*b)
    }

    fn array<const N: usize>(&mut self) -> Result<[u8; N], ParseError> {
        let (head, rest) = self
            .rest
            .split_first_chunk::<N>()
            .ok_or(ParseError::BadLength)?;
        self.rest = rest;
        Ok(*head)
    }

    fn u64(&mut self) -> Result<u64, ParseError> {
        self.array().map(u64::from_le_bytes)
    }

    fn f32(&mut self) -> Result<f32, ParseError> {
        self.array().map(|b| f32::from_bits(u32::from_le_bytes(b)))
    }

    fn bool(&mut self) -> Result<bool, ParseError> {
        match self.u8()? {
            0 => Ok(false),
            1 => Ok(true),
            _ => Err(ParseError::BadValue),
        }
    }

    fn end(&self) -> Result<(), ParseError> {
        if self.rest.is_empty() {
            Ok(())
        } else {
            Err(ParseError::BadLength)
        }
    }
}

struct Writer {
    buf: [u8; MAX_PAYLOAD],
    len: usize,
}

impl Writer {
    const fn new() -> Self {
        Self {
            buf: [0; MAX_PAYLOAD],
            len: 0,
        }
    }

    /// Appends `b`; every message fits in a payload by construction (the
    /// `const` assertions above), so a byte beyond it cannot occur and
    /// would be dropped.
    fn put(&mut self, b: u8) {
        if let Some(slot) = self.buf.get_mut(self.len) {
            *slot = b;
            self.len = self.len.saturating_add(1);
        }
    }

    fn put_all(&mut self, bytes: &[u8]) {
        bytes.iter().for_each(|&b| self.put(b));
    }

    fn put_f32(&mut self, v: f32) {
        self.put_all(&v.to_bits().to_le_bytes());
    }

    fn frame(self, direction: Direction, seq: u8, msg_type: u8) -> Frame {
        Frame::from_array(direction, seq, msg_type, self.buf, self.len)
    }
}

// ---- batches --------------------------------------------------------------

/// One port operation of a [`Batch`]; the same as the single requests.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Op {
    /// [`ParallelBus::set_direction`](crosstrack_hal::parallel_bus::ParallelBus::set_direction).
    SetDirection {
        /// Port, 0–[`MAX_BATCH_PORT`].
        port: u8,
        /// Output mask (1 = output).
        mask: u8,
    },
    /// [`ParallelBus::write`](crosstrack_hal::parallel_bus::ParallelBus::write).
    Write {
        /// Port, 0–[`MAX_BATCH_PORT`].
        port: u8,
        /// Value for the output latch.
        value: u8,
    },
    /// [`ParallelBus::read`](crosstrack_hal::parallel_bus::ParallelBus::read);
    /// the value goes into [`Response::Batch`].
    Read {
        /// Port, 0–[`MAX_BATCH_PORT`].
        port: u8,
    },
    /// [`ParallelBus::write_bit`](crosstrack_hal::parallel_bus::ParallelBus::write_bit).
    WriteBit {
        /// Port, 0–[`MAX_BATCH_PORT`].
        port: u8,
        /// Bit number (the board refuses ≥ 8).
        bit: u8,
        /// Set (`true`) or clear.
        value: bool,
    },
}

impl Op {
    /// The port the op acts on.
    #[must_use]
    pub const fn port(&self) -> u8 {
        match *self {
            Self::SetDirection { port, .. }
            | Self::Write { port, .. }
            | Self::Read { port }
            | Self::WriteBit { port, .. } => port,
        }
    }

    /// `true` for [`Op::Read`].
    #[must_use]
    pub const fn is_read(&self) -> bool {
        matches!(self, Self::Read { .. })
    }

    /// Encoded length in a batch, bytes: 1 for a read, else 2.
    #[must_use]
    pub const fn encoded_len(&self) -> usize {
        if self.is_read() { 1 } else { 2 }
    }

    fn emit(&self, w: &mut Writer) {
        let (kind, arg) = match *self {
            Self::SetDirection { mask, .. } => (0, Some(mask)),
            Self::Write { value, .. } => (1, Some(value)),
            Self::Read { .. } => (2, None),
            Self::WriteBit { bit, value, .. } => (if value { 4 } else { 3 }, Some(bit)),
        };
        w.put((kind << 5) | (self.port() & MAX_BATCH_PORT));
        if let Some(arg) = arg {
            w.put(arg);
        }
    }

    fn parse(r: &mut Reader<'_>) -> Result<Self, ParseError> {
        let head = r.u8()?;
        let port = head & MAX_BATCH_PORT;
        Ok(match head >> 5 {
            0 => Self::SetDirection {
                port,
                mask: r.u8()?,
            },
            1 => Self::Write {
                port,
                value: r.u8()?,
            },
            2 => Self::Read { port },
            3 => Self::WriteBit {
                port,
                bit: r.u8()?,
                value: false,
            },
            4 => Self::WriteBit {
                port,
                bit: r.u8()?,
                value: true,
            },
            _ => return Err(ParseError::BadValue),
        })
    }
}

/// Why an op cannot go into a [`Batch`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BatchError {
    /// Already [`MAX_BATCH_OPS`] ops.
    Full,
    /// A port beyond [`MAX_BATCH_PORT`] (31).
    PortOutOfRange(u8),
}

impl fmt::Display for BatchError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Full => write!(f, "a batch holds at most {MAX_BATCH_OPS} ops"),
            Self::PortOutOfRange(p) => {
                write!(f, "port {p} cannot be batched (0-{MAX_BATCH_PORT})")
            }
        }
    }
}

impl core::error::Error for BatchError {}

/// Up to [`MAX_BATCH_OPS`] (48) port operations, executed in order in one
/// round trip.
#[derive(Clone, Copy)]
pub struct Batch {
    ops: [Op; MAX_BATCH_OPS],
    len: usize,
}

impl Batch {
    /// No ops.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            ops: [Op::Read { port: 0 }; MAX_BATCH_OPS],
            len: 0,
        }
    }

    /// A batch of `ops`.
    ///
    /// # Errors
    /// As [`Batch::push`].
    pub fn from_ops(ops: &[Op]) -> Result<Self, BatchError> {
        let mut batch = Self::new();
        for &op in ops {
            batch.push(op)?;
        }
        Ok(batch)
    }

    /// Appends `op`.
    ///
    /// # Errors
    /// [`BatchError::Full`] beyond [`MAX_BATCH_OPS`] ops;
    /// [`BatchError::PortOutOfRange`] for a port beyond [`MAX_BATCH_PORT`].
    pub fn push(&mut self, op: Op) -> Result<(), BatchError> {
        if op.port() > MAX_BATCH_PORT {
            return Err(BatchError::PortOutOfRange(op.port()));
        }
        let slot = self.ops.get_mut(self.len).ok_or(BatchError::Full)?;
        *slot = op;
        self.len = self.len.saturating_add(1);
        Ok(())
    }

    /// The ops, in order.
    #[must_use]
    pub fn ops(&self) -> &[Op] {
        self.ops.get(..self.len).unwrap_or(&[])
    }

    /// Number of ops.
    #[must_use]
    pub const fn len(&self) -> usize {
        self.len
    }

    /// `true` without ops.
    #[must_use]
    pub const fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// Number of [`Op::Read`]s: the number of values in the response.
    #[must_use]
    pub fn reads(&self) -> usize {
        self.ops().iter().filter(|op| op.is_read()).count()
    }

    /// Encoded length of the ops, bytes.
    #[must_use]
    pub fn encoded_len(&self) -> usize {
        self.ops().iter().map(Op::encoded_len).sum()
    }
}

impl Default for Batch {
    fn default() -> Self {
        Self::new()
    }
}

impl PartialEq for Batch {
    fn eq(&self, other: &Self) -> bool {
        self.ops() == other.ops()
    }
}

impl Eq for Batch {}

impl fmt::Debug for Batch {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.ops()).finish()
    }
}

/// The values read by a batch, in the order of its [`Op::Read`]s (at most
/// [`MAX_BATCH_OPS`]).
#[derive(Clone, Copy)]
pub struct Values {
    buf: [u8; MAX_BATCH_OPS],
    len: usize,
}

impl Values {
    /// No values.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            buf: [0; MAX_BATCH_OPS],
            len: 0,
        }
    }

    /// These values, or `None` beyond [`MAX_BATCH_OPS`].
    #[must_use]
    pub fn from_slice(values: &[u8]) -> Option<Self> {
        let mut v = Self::new();
        v.buf.get_mut(..values.len())?.copy_from_slice(values);
        v.len = values.len();
        Some(v)
    }

    /// Appends a value; `false` (and nothing changes) when full.
    pub fn push(&mut self, value: u8) -> bool {
        match self.buf.get_mut(self.len) {
            Some(slot) => {
                *slot = value;
                self.len = self.len.saturating_add(1);
                true
            }
            None => false,
        }
    }

    /// The values.
    #[must_use]
    pub fn as_slice(&self) -> &[u8] {
        self.buf.get(..self.len).unwrap_or(&[])
    }
}

impl Default for Values {
    fn default() -> Self {
        Self::new()
    }
}

impl PartialEq for Values {
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl Eq for Values {}

impl fmt::Debug for Values {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.as_slice()).finish()
    }
}

/// Up to [`MAX_PINGS`] (8) pings, oldest first.
#[derive(Clone, Copy)]
pub struct Pings {
    buf: [Ping; MAX_PINGS],
    len: usize,
}

const NO_PING: Ping = Ping {
    sensor: SonarId::Front,
    at: Instant::ZERO,
    echo: Echo::None,
};

impl Pings {
    /// No pings.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            buf: [NO_PING; MAX_PINGS],
            len: 0,
        }
    }

    /// These pings, or `None` beyond [`MAX_PINGS`].
    #[must_use]
    pub fn from_slice(pings: &[Ping]) -> Option<Self> {
        let mut p = Self::new();
        p.buf.get_mut(..pings.len())?.copy_from_slice(pings);
        p.len = pings.len();
        Some(p)
    }

    /// Appends a ping; `false` (and nothing changes) when full.
    pub fn push(&mut self, ping: Ping) -> bool {
        match self.buf.get_mut(self.len) {
            Some(slot) => {
                *slot = ping;
                self.len = self.len.saturating_add(1);
                true
            }
            None => false,
        }
    }

    /// `true` with [`MAX_PINGS`] pings.
    #[must_use]
    pub const fn is_full(&self) -> bool {
        self.len >= MAX_PINGS
    }

    /// The pings, oldest first.
    #[must_use]
    pub fn as_slice(&self) -> &[Ping] {
        self.buf.get(..self.len).unwrap_or(&[])
    }
}

impl Default for Pings {
    fn default() -> Self {
        Self::new()
    }
}

impl PartialEq for Pings {
    fn eq(&self, other: &Self) -> bool {
        self.as_slice() == other.as_slice()
    }
}

impl fmt::Debug for Pings {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_list().entries(self.as_slice()).finish()
    }
}

fn emit_ping(w: &mut Writer, ping: &Ping) {
    let rear = matches!(ping.sensor, SonarId::Rear);
    let (echo, range) = match ping.echo {
        Echo::Range(mm) => (true, mm.to_bits()),
        Echo::None => (false, 0),
    };
    w.put(u8::from(rear) | (u8::from(echo) << 1));
    w.put_all(&ping.at.as_micros().to_le_bytes());
    w.put_all(&range.to_le_bytes());
}

fn parse_ping(r: &mut Reader<'_>) -> Result<Ping, ParseError> {
    let flags = r.u8()?;
    if flags & !0b11 != 0 {
        return Err(ParseError::BadValue);
    }
    let at = Instant::from_micros(r.u64()?);
    let range = u32::from_le_bytes(r.array()?);
    let sensor = if flags & 1 == 0 {
        SonarId::Front
    } else {
        SonarId::Rear
    };
    let echo = if flags & 2 == 0 {
        if range != 0 {
            return Err(ParseError::BadValue);
        }
        Echo::None
    } else {
        Echo::Range(f32::from_bits(range))
    };
    Ok(Ping { sensor, at, echo })
}

// ---- error codes ----------------------------------------------------------

/// What went wrong at the bridge (the payload of [`Response::Error`]).
///
/// | Byte | Code |
/// |---|---|
/// | `0x01`–`0x06` | [`ErrorCode::Bus`]: `InvalidPort`, `Unsupported`, `Timeout`, `Disconnected`, `Protocol`, `Other` |
/// | `0x10` | [`ErrorCode::BadRequest`] |
/// | `0x11` | [`ErrorCode::Unsupported`] |
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum ErrorCode {
    /// The board refused or failed the port operation, with this kind
    /// (a kind added to the hal later travels as `Other`).
    Bus(ErrorKind),
    /// The request was malformed: unknown message type, wrong payload
    /// length, a value out of range.
    BadRequest,
    /// This bridge does not offer that request ([`Request::AdvanceTime`] on
    /// a real robot).
    Unsupported,
}

impl ErrorCode {
    /// The code's byte.
    #[must_use]
    pub const fn to_u8(self) -> u8 {
        match self {
            Self::Bus(kind) => match kind {
                ErrorKind::InvalidPort => 0x01,
                ErrorKind::Unsupported => 0x02,
                ErrorKind::Timeout => 0x03,
                ErrorKind::Disconnected => 0x04,
                ErrorKind::Protocol => 0x05,
                _ => 0x06,
            },
            Self::BadRequest => 0x10,
            Self::Unsupported => 0x11,
        }
    }

    /// The [`ParallelBus`](crosstrack_hal::parallel_bus::ParallelBus) error
    /// kind a host reports for this code: the board's own kind,
    /// `Protocol` for `BadRequest`, `Unsupported` for `Unsupported`.
    #[must_use]
    pub const fn bus_kind(self) -> ErrorKind {
        match self {
            Self::Bus(kind) => kind,
            Self::BadRequest => ErrorKind::Protocol,
            Self::Unsupported => ErrorKind::Unsupported,
        }
    }

    /// The code of a byte, or `None` for an unknown one.
    #[must_use]
    pub const fn from_u8(byte: u8) -> Option<Self> {
        Some(match byte {
            0x01 => Self::Bus(ErrorKind::InvalidPort),
            0x02 => Self::Bus(ErrorKind::Unsupported),
            0x03 => Self::Bus(ErrorKind::Timeout),
            0x04 => Self::Bus(ErrorKind::Disconnected),
            0x05 => Self::Bus(ErrorKind::Protocol),
            0x06 => Self::Bus(ErrorKind::Other),
            0x10 => Self::BadRequest,
            0x11 => Self::Unsupported,
            _ => return None,
        })
    }
}

impl fmt::Display for ErrorCode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Bus(kind) => write!(f, "board error: {kind}"),
            Self::BadRequest => f.write_str("malformed request"),
            Self::Unsupported => f.write_str("request not supported by this bridge"),
        }
    }
}

// ---- requests -------------------------------------------------------------

/// A request, host → bridge.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Request {
    /// Announces the host's protocol version; the bridge answers with its
    /// own and what it offers ([`BoardInfo`]).
    Hello {
        /// The host's [`PROTOCOL_VERSION`].
        version: u8,
    },
    /// Sets the output mask of a port.
    SetDirection {
        /// Port.
        port: u8,
        /// Output mask (1 = output).
        mask: u8,
    },
    /// Writes a port's output latch.
    WritePort {
        /// Port.
        port: u8,
        /// Value.
        value: u8,
    },
    /// Reads a port.
    ReadPort {
        /// Port.
        port: u8,
    },
    /// Sets or clears one output bit (one request, so the bridge can use
    /// the 8255's bit set/reset).
    WriteBit {
        /// Port.
        port: u8,
        /// Bit number, 0–7.
        bit: u8,
        /// Set (`true`) or clear.
        value: bool,
    },
    /// Port operations executed in order.
    Batch(Batch),
    /// Asks for the pings not yet returned (up to [`MAX_PINGS`]).
    PollSonar,
    /// Asks for the bridge's time.
    GetTime,
    /// Emulation only: advance the simulated world by this much.
    AdvanceTime {
        /// How far, µs.
        us: u64,
    },
    /// Emulation only: the simulated robot's true state.
    GetTruth,
    /// Emulation only: restart the simulated world (plant, chips, board) at
    /// time 0 with this seed.
    Reset {
        /// The seed of the new world's random streams.
        seed: u64,
    },
    /// Emulation only: which robot the simulated world is ([`PlantIdentity`]).
    GetPlant,
}

impl Request {
    /// The message type byte.
    #[must_use]
    pub const fn msg_type(&self) -> u8 {
        match self {
            Self::Hello { .. } => msg_type::HELLO,
            Self::SetDirection { .. } => msg_type::SET_DIRECTION,
            Self::WritePort { .. } => msg_type::WRITE_PORT,
            Self::ReadPort { .. } => msg_type::READ_PORT,
            Self::WriteBit { .. } => msg_type::WRITE_BIT,
            Self::Batch(_) => msg_type::BATCH,
            Self::PollSonar => msg_type::POLL_SONAR,
            Self::GetTime => msg_type::GET_TIME,
            Self::AdvanceTime { .. } => msg_type::ADVANCE_TIME,
            Self::GetTruth => msg_type::GET_TRUTH,
            Self::Reset { .. } => msg_type::RESET,
            Self::GetPlant => msg_type::GET_PLANT,
        }
    }

    /// The request a frame carries.
    ///
    /// # Errors
    /// [`ParseError`]: a response frame, an unknown type, a malformed
    /// payload.
    pub fn parse(frame: &Frame) -> Result<Self, ParseError> {
        if frame.direction() != Direction::Request {
            return Err(ParseError::WrongDirection);
        }
        let mut r = Reader::new(frame.payload());
        let request = match frame.msg_type() {
            msg_type::HELLO => Self::Hello { version: r.u8()? },
            msg_type::SET_DIRECTION => Self::SetDirection {
                port: r.u8()?,
                mask: r.u8()?,
            },
            msg_type::WRITE_PORT => Self::WritePort {
                port: r.u8()?,
                value: r.u8()?,
            },
            msg_type::READ_PORT => Self::ReadPort { port: r.u8()? },
            msg_type::WRITE_BIT => Self::WriteBit {
                port: r.u8()?,
                bit: r.u8()?,
                value: r.bool()?,
            },
            msg_type::BATCH => {
                let mut batch = Batch::new();
                while !r.is_empty() {
                    batch
                        .push(Op::parse(&mut r)?)
                        .map_err(|_| ParseError::BadLength)?;
                }
                Self::Batch(batch)
            }
            msg_type::POLL_SONAR => Self::PollSonar,
            msg_type::GET_TIME => Self::GetTime,
            msg_type::ADVANCE_TIME => Self::AdvanceTime { us: r.u64()? },
            msg_type::GET_TRUTH => Self::GetTruth,
            msg_type::RESET => Self::Reset { seed: r.u64()? },
            msg_type::GET_PLANT => Self::GetPlant,
            other => return Err(ParseError::UnknownType(other)),
        };
        r.end()?;
        Ok(request)
    }

    /// The request as a frame with sequence number `seq`.
    #[must_use]
    pub fn emit(&self, seq: u8) -> Frame {
        let mut w = Writer::new();
        match self {
            Self::Hello { version } => w.put(*version),
            Self::SetDirection { port, mask } => w.put_all(&[*port, *mask]),
            Self::WritePort { port, value } => w.put_all(&[*port, *value]),
            Self::ReadPort { port } => w.put(*port),
            Self::WriteBit { port, bit, value } => w.put_all(&[*port, *bit, u8::from(*value)]),
            Self::Batch(batch) => batch.ops().iter().for_each(|op| op.emit(&mut w)),
            Self::PollSonar | Self::GetTime | Self::GetTruth | Self::GetPlant => {}
            Self::AdvanceTime { us } => w.put_all(&us.to_le_bytes()),
            Self::Reset { seed } => w.put_all(&seed.to_le_bytes()),
        }
        w.frame(Direction::Request, seq, self.msg_type())
    }
}

// ---- responses ------------------------------------------------------------

/// What a bridge offers, from [`Response::Hello`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub struct BoardInfo {
    /// The bridge's [`PROTOCOL_VERSION`].
    pub protocol_version: u8,
    /// Number of 8-bit ports of its board (12 on the DG96).
    pub port_count: u8,
    /// Most ops it takes in one [`Request::Batch`].
    pub max_batch_ops: u8,
    /// Most pings it returns for one [`Request::PollSonar`].
    pub max_pings: u8,
    /// `true` when it runs a simulated world and honours
    /// [`Request::AdvanceTime`].
    pub virtual_time: bool,
}

/// The simulated robot's true state ([`Response::Truth`]): what a laptop
/// scores an emulated run against.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Truth {
    /// The simulated time of this state, µs since the world's epoch.
    pub at: Instant,
    /// The body's true pose: mm, mm, rad (unwrapped).
    pub pose: Pose,
    /// Each tread's speed over the ground, mm/s.
    pub ground_speed_mm_s: Tracks<f32>,
    /// Each track's longitudinal slip ratio (dimensionless).
    pub slip: Tracks<f32>,
}

/// Which robot an emulator simulates ([`Response::Plant`]): a
/// fingerprint of its description (the laptop computes the same of its
/// own and compares), and its true `C_R`, so that a mismatch can be
/// reported with the numbers that matter.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlantIdentity {
    /// A checksum of the robot's description (the emulator's choice of
    /// what it covers: `crosstrack emulate` uses the CRC-32 of its
    /// scenario's `[plant]` and `[sonar]`).
    pub fingerprint: u32,
    /// The robot's true compensation gain `C_R = r_R/r_L` (with slip).
    pub c_r_true: f32,
}

/// A response, bridge → host.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Response {
    /// The answer to [`Request::Hello`].
    Hello(BoardInfo),
    /// A port operation without a value was done.
    Done,
    /// The value of [`Request::ReadPort`].
    Value(u8),
    /// The values read by a [`Request::Batch`], in order.
    Batch(Values),
    /// The pings of [`Request::PollSonar`].
    Pings {
        /// The pings, oldest first; fewer than [`MAX_PINGS`] means there
        /// are no more for now.
        pings: Pings,
        /// Pings were lost before these (a queue overflowed).
        overrun: bool,
    },
    /// The bridge's time ([`Request::GetTime`], [`Request::AdvanceTime`],
    /// [`Request::Reset`]).
    Time(Instant),
    /// The simulated robot's true state ([`Request::GetTruth`]).
    Truth(Truth),
    /// Which robot the emulator simulates ([`Request::GetPlant`]).
    Plant(PlantIdentity),
    /// The request failed.
    Error {
        /// What went wrong.
        code: ErrorCode,
        /// For a [`Request::Batch`], the index of the op that failed (the
        /// ops before it were executed); 0 otherwise.
        index: u8,
    },
}

impl Response {
    /// The message type byte.
    #[must_use]
    pub const fn msg_type(&self) -> u8 {
        match self {
            Self::Hello(_) => msg_type::HELLO_REPLY,
            Self::Done => msg_type::DONE,
            Self::Value(_) => msg_type::VALUE,
            Self::Batch(_) => msg_type::BATCH_VALUES,
            Self::Pings { .. } => msg_type::PINGS,
            Self::Time(_) => msg_type::TIME,
            Self::Truth(_) => msg_type::TRUTH,
            Self::Plant(_) => msg_type::PLANT,
            Self::Error { .. } => msg_type::ERROR,
        }
    }

    /// An error response for a single request.
    #[must_use]
    pub const fn error(code: ErrorCode) -> Self {
        Self::Error { code, index: 0 }
    }

    /// The response a frame carries.
    ///
    /// # Errors
    /// [`ParseError`]: a request frame, an unknown type, a malformed
    /// payload.
    pub fn parse(frame: &Frame) -> Result<Self, ParseError> {
        if frame.direction() != Direction::Response {
            return Err(ParseError::WrongDirection);
        }
        let mut r = Reader::new(frame.payload());
        let response = match frame.msg_type() {
            msg_type::HELLO_REPLY => {
                let [protocol_version, port_count, max_batch_ops, max_pings, caps] = r.array()?;
                if caps & !1 != 0 {
                    return Err(ParseError::BadValue);
                }
                Self::Hello(BoardInfo {
                    protocol_version,
                    port_count,
                    max_batch_ops,
                    max_pings,
                    virtual_time: caps & 1 != 0,
                })
            }
            msg_type::DONE => Self::Done,
            msg_type::VALUE => Self::Value(r.u8()?),
            msg_type::BATCH_VALUES => {
                let values = Values::from_slice(frame.payload()).ok_or(ParseError::BadLength)?;
                r = Reader::new(&[]);
                Self::Batch(values)
            }
            msg_type::PINGS => {
                let flags = r.u8()?;
                if flags & !1 != 0 {
                    return Err(ParseError::BadValue);
                }
                let mut pings = Pings::new();
                while !r.is_empty() {
                    if !pings.push(parse_ping(&mut r)?) {
                        return Err(ParseError::BadLength);
                    }
                }
                Self::Pings {
                    pings,
                    overrun: flags & 1 != 0,
                }
            }
            msg_type::TIME => Self::Time(Instant::from_micros(r.u64()?)),
            msg_type::TRUTH => Self::Truth(Truth {
                at: Instant::from_micros(r.u64()?),
                pose: Pose {
                    x_mm: r.f32()?,
                    y_mm: r.f32()?,
                    theta_rad: r.f32()?,
                },
                ground_speed_mm_s: Tracks::new(r.f32()?, r.f32()?),
                slip: Tracks::new(r.f32()?, r.f32()?),
            }),
            msg_type::PLANT => Self::Plant(PlantIdentity {
                fingerprint: u32::from_le_bytes(r.array()?),
                c_r_true: r.f32()?,
            }),
            msg_type::ERROR => Self::Error {
                code: ErrorCode::from_u8(r.u8()?).ok_or(ParseError::BadValue)?,
                index: r.u8()?,
            },
            other => return Err(ParseError::UnknownType(other)),
        };
        r.end()?;
        Ok(response)
    }

    /// The response as a frame with sequence number `seq`.
    #[must_use]
    pub fn emit(&self, seq: u8) -> Frame {
        let mut w = Writer::new();
        match self {
            Self::Hello(info) => w.put_all(&[
                info.protocol_version,
                info.port_count,
                info.max_batch_ops,
                info.max_pings,
                u8::from(info.virtual_time),
            ]),
            Self::Done => {}
            Self::Value(v) => w.put(*v),
            Self::Batch(values) => w.put_all(values.as_slice()),
            Self::Pings { pings, overrun } => {
                w.put(u8::from(*overrun));
                pings.as_slice().iter().for_each(|p| emit_ping(&mut w, p));
            }
            Self::Time(t) => w.put_all(&t.as_micros().to_le_bytes()),
            Self::Truth(t) => {
                w.put_all(&t.at.as_micros().to_le_bytes());
                [
                    t.pose.x_mm,
                    t.pose.y_mm,
                    t.pose.theta_rad,
                    t.ground_speed_mm_s.left,
                    t.ground_speed_mm_s.right,
                    t.slip.left,
                    t.slip.right,
                ]
                .into_iter()
                .for_each(|v| w.put_f32(v));
            }
            Self::Plant(p) => {
                w.put_all(&p.fingerprint.to_le_bytes());
                w.put_f32(p.c_r_true);
            }
            Self::Error { code, index } => w.put_all(&[code.to_u8(), *index]),
        }
        w.frame(Direction::Response, seq, self.msg_type())
    }
}
