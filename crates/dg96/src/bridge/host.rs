//! The laptop side (feature `std`): [`BridgeClient`] over any
//! `std::io::Read + Write` — a serial port ([`BridgeClient::open`]), a
//! pseudo-terminal, an in-memory pipe.
//!
//! # One request at a time
//!
//! Each request gets a fresh sequence number (wrapping u8) and is sent; the
//! client then reads until a response frame **with that sequence number**
//! arrives. Everything else is dropped: garbage and malformed frames (the
//! [`Decoder`] resynchronises), request frames (an echo), and responses with
//! another sequence number (**late** answers to earlier requests, e.g. the
//! second copy of an answer to a retried request) — counted in
//! [`ClientStats`].
//!
//! # Timeouts and retries
//!
//! If no matching response arrives within [`ClientConfig::timeout`], the
//! same frame (same sequence number) is sent again, up to
//! [`ClientConfig::retries`] times; the bridge recognises the retry and
//! re-sends its cached answer without executing the request twice. After
//! the last attempt the request fails with [`ClientError::Timeout`]. The
//! time spent is at most `(retries + 1) × (timeout + t_read)`, where
//! `t_read` is the longest a single `read` of the transport blocks without
//! data (the serial port's own timeout: [`READ_SLICE`] for
//! [`BridgeClient::open`]). The transport must time out (`TimedOut` or
//! `WouldBlock`) rather than block forever; a `read` of 0 bytes is taken as
//! the end of the link ([`ClientError::Disconnected`]).
//!
//! # The hal traits
//!
//! | Trait | Requests | Errors |
//! |---|---|---|
//! | [`ParallelBus`] | `SetDirection`, `WritePort`, `ReadPort`, `WriteBit` (one request: the bridge's board uses its bit set/reset) | `Timeout`, `Disconnected`, `Protocol` (a bad answer, `BadRequest`), the board's own kind |
//! | [`Clock`] | `GetTime` | `Timeout`, `NonMonotonic` (the bridge's time went backwards), `Other` |
//! | [`OrientationSensor`] | `PollSonar`, buffering up to [`MAX_PINGS`](super::message::MAX_PINGS) pings | `Timeout`, `Disconnected`, `Overrun` (once, before the pings that follow a loss), `Other` |
//!
//! [`BridgeClient::batch`] runs many port operations in few round trips,
//! and [`BridgeClient::advance_time`], [`BridgeClient::truth`] and
//! [`BridgeClient::reset_world`] drive and score an emulator.
//!
//! # Write-behind ([`ClientConfig::write_behind`])
//!
//! A driver that bit-bangs a bus cycle makes 8 (write) or 10 (read) port
//! operations, of which at most one is a read. With write-behind the client queues every
//! operation without a result and sends the queue as one
//! [`Request::Batch`] together with the next read, at the next
//! [`ParallelBus::flush`], before any other request, or when
//! [`MAX_BATCH_OPS`] are queued — so operations always reach the board in
//! the order they were made. An HCTL-1100 register write then costs one
//! round trip instead of eight, a read two instead of ten
//! ([`DualHctlBus`](crate::hctl_bus::DualHctlBus) flushes at the end of
//! each cycle). The price: a queued operation's error is reported by the
//! call that sends it (the read, the flush), as [`ClientError::Remote`]
//! with its index in the batch, and the operations after it are dropped.

use std::boxed::Box;
use std::collections::VecDeque;
use std::io::{self, Read, Write};
use std::time::{Duration as StdDuration, Instant as StdInstant, SystemTime, UNIX_EPOCH};
use std::vec::Vec;

use super::frame::{Decoder, DecoderStats, Direction, MAX_ENCODED_LEN, encode};
use super::message::{
    Batch, BatchError, BoardInfo, ErrorCode, MAX_BATCH_OPS, Op, PROTOCOL_VERSION, PlantIdentity,
    Request, Response, Truth,
};
use crosstrack_core::time::Instant;
use crosstrack_hal::clock::{self, Clock};
use crosstrack_hal::orientation::{self, OrientationSensor, Ping};
use crosstrack_hal::parallel_bus::{self, ParallelBus};

/// How long one `read` of a port opened by [`BridgeClient::open`] blocks
/// without data: 5 ms. It bounds how far past its deadline an attempt can
/// run.
pub const READ_SLICE: StdDuration = StdDuration::from_millis(5);

/// Timeouts and retries of a [`BridgeClient`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClientConfig {
    /// How long to wait for the response to one attempt (default 100 ms:
    /// the largest request and response, 268 bytes each, take 47 ms at
    /// 115 200 Bd, plus USB-serial latency).
    pub timeout: StdDuration,
    /// How many times to resend a request before giving up (default 2: up
    /// to 3 attempts).
    pub retries: u32,
    /// What [`OrientationSensor::baseline_mm`] reports: the distance
    /// between the sonars along the body, mm (default 840, the paper's
    /// robot).
    pub baseline_mm: f32,
    /// Queue port writes, direction changes and bit writes, and send them
    /// as one [`Request::Batch`] with the next read, the next
    /// [`ParallelBus::flush`] or any other request (default `false`: every
    /// operation is its own round trip). See the [module docs](self).
    pub write_behind: bool,
}

impl ClientConfig {
    /// 100 ms timeout, 2 retries, 840 mm baseline, no write-behind.
    pub const DEFAULT: Self = Self {
        timeout: StdDuration::from_millis(100),
        retries: 2,
        baseline_mm: 840.0,
        write_behind: false,
    };
}

impl Default for ClientConfig {
    fn default() -> Self {
        Self::DEFAULT
    }
}

/// What a [`BridgeClient`] has seen (counters saturate).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct ClientStats {
    /// Requests made (each counted once, however many attempts).
    pub requests: u64,
    /// Resends after a timeout.
    pub retries: u64,
    /// Requests that failed with [`ClientError::Timeout`].
    pub timeouts: u64,
    /// Responses discarded because their sequence number was not the one
    /// awaited (late answers, duplicate copies).
    pub late: u64,
    /// Valid frames that were not responses (echoes).
    pub ignored: u64,
    /// The frame decoder's counters (garbage, malformed frames).
    pub decoder: DecoderStats,
    /// Port operations queued by write-behind (each sent later in a batch).
    pub queued: u64,
}

/// Why a request through the bridge failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ClientError {
    /// No matching response after this many attempts.
    Timeout {
        /// Attempts made (retries + 1).
        attempts: u32,
    },
    /// The link is gone: a read of 0 bytes or an I/O error of this kind.
    Disconnected(io::ErrorKind),
    /// The bridge answered with an error.
    Remote {
        /// Its code.
        code: ErrorCode,
        /// For [`BridgeClient::batch`], the index (in the whole op slice) of
        /// the op that failed — the ops before it were executed; 0
        /// otherwise.
        index: usize,
    },
    /// A response with the right sequence number that is malformed, or of
    /// the wrong kind for the request.
    BadResponse,
    /// The bridge speaks another [`PROTOCOL_VERSION`].
    VersionMismatch {
        /// The bridge's version.
        bridge: u8,
    },
    /// An op that cannot be batched (nothing was sent).
    InvalidOp(BatchError),
    /// Sonar pings were lost at the bridge.
    Overrun,
    /// The bridge's time went backwards.
    NonMonotonic,
}

impl core::fmt::Display for ClientError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Timeout { attempts } => {
                write!(f, "no response from the bridge after {attempts} attempts")
            }
            Self::Disconnected(kind) => write!(f, "bridge link lost: {kind}"),
            Self::Remote { code, index } => write!(f, "bridge error at op {index}: {code}"),
            Self::BadResponse => f.write_str("malformed or unexpected response from the bridge"),
            Self::VersionMismatch { bridge } => write!(
                f,
                "bridge speaks protocol version {bridge}, this host {PROTOCOL_VERSION}"
            ),
            Self::InvalidOp(e) => write!(f, "op cannot be batched: {e}"),
            Self::Overrun => f.write_str("sonar pings were lost"),
            Self::NonMonotonic => f.write_str("the bridge's time went backwards"),
        }
    }
}

impl std::error::Error for ClientError {}

impl parallel_bus::Error for ClientError {
    fn kind(&self) -> parallel_bus::ErrorKind {
        use parallel_bus::ErrorKind as K;
        match self {
            Self::Timeout { .. } => K::Timeout,
            Self::Disconnected(_) => K::Disconnected,
            Self::Remote { code, .. } => code.bus_kind(),
            Self::BadResponse | Self::VersionMismatch { .. } => K::Protocol,
            Self::InvalidOp(BatchError::PortOutOfRange(_)) => K::InvalidPort,
            Self::InvalidOp(BatchError::Full) | Self::Overrun | Self::NonMonotonic => K::Other,
        }
    }
}

impl clock::Error for ClientError {
    fn kind(&self) -> clock::ErrorKind {
        match self {
            Self::Timeout { .. } => clock::ErrorKind::Timeout,
            Self::NonMonotonic => clock::ErrorKind::NonMonotonic,
            _ => clock::ErrorKind::Other,
        }
    }
}

impl orientation::Error for ClientError {
    fn kind(&self) -> orientation::ErrorKind {
        match self {
            Self::Timeout { .. } => orientation::ErrorKind::Timeout,
            Self::Disconnected(_) => orientation::ErrorKind::Disconnected,
            Self::Overrun => orientation::ErrorKind::Overrun,
            _ => orientation::ErrorKind::Other,
        }
    }
}

/// Why [`BridgeClient::open`] failed.
#[derive(Debug)]
pub enum OpenError {
    /// The serial port could not be opened or configured.
    Serial(serialport::Error),
    /// The port opened, but the `Hello` exchange failed.
    Hello(ClientError),
}

impl core::fmt::Display for OpenError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Serial(e) => write!(f, "cannot open the bridge's serial port: {e}"),
            Self::Hello(e) => write!(f, "no bridge on the serial port: {e}"),
        }
    }
}

impl std::error::Error for OpenError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Self::Serial(e) => Some(e),
            Self::Hello(e) => Some(e),
        }
    }
}

/// The host end of the bridge: see the [module docs](self).
///
/// ```no_run
/// use crosstrack_dg96::bridge::host::BridgeClient;
/// use crosstrack_dg96::bridge::message::Op;
/// use crosstrack_hal::parallel_bus::ParallelBus;
///
/// let mut bridge = BridgeClient::open("/dev/ttyUSB0", 115_200)?; // and Hello
/// assert_eq!(bridge.port_count(), 12);
/// bridge.set_direction(3, 0xFF)?; // one round trip each
/// bridge.write(3, 0xA5)?;
/// let values = bridge.batch(&[
///     Op::Write { port: 3, value: 0x5A },
///     Op::Read { port: 3 },
///     Op::Read { port: 1 },
/// ])?; // one round trip
/// assert_eq!(values.len(), 2);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug)]
pub struct BridgeClient<T> {
    io: T,
    config: ClientConfig,
    decoder: Decoder,
    next_seq: u8,
    info: Option<BoardInfo>,
    pings: VecDeque<Ping>,
    last_time: Option<Instant>,
    /// Write-behind: operations not yet sent, in order.
    pending: Vec<Op>,
    stats: ClientStats,
}

impl BridgeClient<Box<dyn serialport::SerialPort>> {
    /// Opens the serial port at `path` with `baud` Bd (8N1, no flow
    /// control, reads blocking at most [`READ_SLICE`]) and the default
    /// [`ClientConfig`], and exchanges `Hello`.
    ///
    /// # Errors
    /// [`OpenError::Serial`], or [`OpenError::Hello`] when no bridge
    /// answers.
    pub fn open(path: &str, baud: u32) -> Result<Self, OpenError> {
        Self::open_with(path, baud, ClientConfig::DEFAULT)
    }

    /// [`BridgeClient::open`] with a configuration.
    ///
    /// # Errors
    /// As [`BridgeClient::open`].
    pub fn open_with(path: &str, baud: u32, config: ClientConfig) -> Result<Self, OpenError> {
        let port = serialport::new(path, baud)
            .timeout(READ_SLICE)
            .open()
            .map_err(OpenError::Serial)?;
        let mut client = Self::new(port, config);
        client.hello().map_err(OpenError::Hello)?;
        Ok(client)
    }
}

impl<T> BridgeClient<T> {
    /// The sequence number the next request will carry.
    #[must_use]
    pub const fn next_seq(&self) -> u8 {
        self.next_seq
    }

    /// Sets the sequence number of the next request.
    pub const fn set_next_seq(&mut self, seq: u8) {
        self.next_seq = seq;
    }

    /// The configuration.
    #[must_use]
    pub const fn config(&self) -> ClientConfig {
        self.config
    }

    /// Changes the configuration (from the next request on).
    pub const fn set_config(&mut self, config: ClientConfig) {
        self.config = config;
    }

    /// The counters.
    #[must_use]
    pub fn stats(&self) -> ClientStats {
        ClientStats {
            decoder: self.decoder.stats(),
            ..self.stats
        }
    }

    /// What the bridge announced in [`BridgeClient::hello`], if it has been
    /// called.
    #[must_use]
    pub const fn info(&self) -> Option<BoardInfo> {
        self.info
    }

    /// The transport.
    pub const fn get_ref(&self) -> &T {
        &self.io
    }

    /// The transport, mutably.
    pub const fn get_mut(&mut self) -> &mut T {
        &mut self.io
    }

    /// Gives the transport back.
    pub fn into_inner(self) -> T {
        self.io
    }
}

impl<T: Read + Write> BridgeClient<T> {
    /// A client on `io`. Does no I/O; call [`BridgeClient::hello`] to learn
    /// the board's port count. The first sequence number is taken from the
    /// system clock, so that a restarted host is unlikely to repeat the last
    /// sequence number the bridge saw.
    pub fn new(io: T, config: ClientConfig) -> Self {
        let first_seq = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .map_or(0, |d| d.subsec_nanos().to_le_bytes()[1]);
        Self {
            io,
            config,
            decoder: Decoder::new(),
            next_seq: first_seq,
            info: None,
            pings: VecDeque::new(),
            last_time: None,
            pending: Vec::with_capacity(MAX_BATCH_OPS),
            stats: ClientStats::default(),
        }
    }

    /// Sends `request` and returns the bridge's response — including
    /// [`Response::Error`], which this method does not turn into an error.
    /// Queued writes go first ([`BridgeClient::flush_queue`]).
    ///
    /// # Errors
    /// [`ClientError::Timeout`] after every attempt,
    /// [`ClientError::Disconnected`], [`ClientError::BadResponse`] for a
    /// malformed response with the right sequence number; an error of the
    /// queued writes (then `request` was not sent).
    pub fn request(&mut self, request: &Request) -> Result<Response, ClientError> {
        self.flush_queue()?;
        self.exchange(request)
    }

    /// Sends the operations queued by write-behind as one batch (nothing
    /// when none are queued). The queue is empty afterwards whatever the
    /// outcome.
    ///
    /// # Errors
    /// [`ClientError::Remote`] with the index (in the queue) of the first
    /// operation that failed — those before it were executed, those after
    /// it were not — or a link error (then it is unknown whether the batch
    /// was executed).
    pub fn flush_queue(&mut self) -> Result<(), ClientError> {
        if self.pending.is_empty() {
            return Ok(());
        }
        let ops = core::mem::take(&mut self.pending);
        let result = self.run_batch(&ops).map(|_| ());
        self.pending = ops;
        self.pending.clear();
        result
    }

    /// Operations queued by write-behind and not yet sent.
    #[must_use]
    pub fn queued(&self) -> usize {
        self.pending.len()
    }

    /// Write-behind: queues `op`, sending the queue when it is full. An op
    /// that cannot be batched (a port beyond 31) is sent on its own, after
    /// the queue.
    fn queue(&mut self, op: Op, single: &Request) -> Result<(), ClientError> {
        if op.port() > super::message::MAX_BATCH_PORT {
            return self.done(single);
        }
        self.pending.push(op);
        self.stats.queued = self.stats.queued.saturating_add(1);
        if self.pending.len() >= self.batch_limit() {
            self.flush_queue()?;
        }
        Ok(())
    }

    fn batch_limit(&self) -> usize {
        self.info
            .map_or(MAX_BATCH_OPS, |i| usize::from(i.max_batch_ops))
            .clamp(1, MAX_BATCH_OPS)
    }

    /// One request, one response, retries; nothing else.
    fn exchange(&mut self, request: &Request) -> Result<Response, ClientError> {
        let seq = self.next_seq;
        self.next_seq = seq.wrapping_add(1);
        let mut wire = [0; MAX_ENCODED_LEN];
        let n = encode(&request.emit(seq), &mut wire).map_err(|_| ClientError::BadResponse)?;
        let bytes = wire.get(..n).unwrap_or(&[]);
        self.stats.requests = self.stats.requests.saturating_add(1);
        let attempts = self.config.retries.saturating_add(1);
        for attempt in 0..attempts {
            if attempt > 0 {
                self.stats.retries = self.stats.retries.saturating_add(1);
            }
            self.send(bytes)?;
            if let Some(response) = self.await_response(seq)? {
                return Ok(response);
            }
        }
        self.stats.timeouts = self.stats.timeouts.saturating_add(1);
        Err(ClientError::Timeout { attempts })
    }

    /// Exchanges `Hello`: checks the protocol version and learns the port
    /// count and limits (kept in [`BridgeClient::info`]).
    ///
    /// # Errors
    /// As [`BridgeClient::request`]; [`ClientError::VersionMismatch`].
    pub fn hello(&mut self) -> Result<BoardInfo, ClientError> {
        match self.request(&Request::Hello {
            version: PROTOCOL_VERSION,
        })? {
            Response::Hello(info) if info.protocol_version == PROTOCOL_VERSION => {
                self.info = Some(info);
                Ok(info)
            }
            Response::Hello(info) => Err(ClientError::VersionMismatch {
                bridge: info.protocol_version,
            }),
            other => Err(unexpected(&other)),
        }
    }

    /// Runs `ops` in order and returns the values of the reads, in order.
    /// Up to [`MAX_BATCH_OPS`] (48) ops (or the bridge's announced limit, if
    /// smaller) go in one round trip; longer slices take several, and are
    /// then not atomic: on an error the ops before the failing one (index
    /// in [`ClientError::Remote`]) have been executed.
    ///
    /// # Errors
    /// [`ClientError::InvalidOp`] for a port beyond 31 (nothing is sent),
    /// [`ClientError::Remote`] for a failing op, or a link error.
    pub fn batch(&mut self, ops: &[Op]) -> Result<Vec<u8>, ClientError> {
        self.flush_queue()?;
        self.run_batch(ops)
    }

    fn run_batch(&mut self, ops: &[Op]) -> Result<Vec<u8>, ClientError> {
        let limit = self.batch_limit();
        let batches = ops
            .chunks(limit)
            .map(Batch::from_ops)
            .collect::<Result<Vec<_>, _>>()
            .map_err(ClientError::InvalidOp)?;
        let mut values = Vec::with_capacity(ops.iter().filter(|op| op.is_read()).count());
        let mut first: usize = 0;
        for batch in batches {
            match self.exchange(&Request::Batch(batch))? {
                Response::Batch(v) if v.as_slice().len() == batch.reads() => {
                    values.extend_from_slice(v.as_slice());
                }
                Response::Error { code, index } => {
                    return Err(ClientError::Remote {
                        code,
                        index: first.saturating_add(usize::from(index)),
                    });
                }
                _ => return Err(ClientError::BadResponse),
            }
            first = first.saturating_add(batch.len());
        }
        Ok(values)
    }

    /// Emulation: advances the bridge's simulated world by `us` µs and
    /// returns its new time.
    ///
    /// # Errors
    /// `Remote { code: Unsupported, .. }` from a real bridge, a link error,
    /// or [`ClientError::NonMonotonic`].
    pub fn advance_time(&mut self, us: u64) -> Result<Instant, ClientError> {
        let response = self.request(&Request::AdvanceTime { us })?;
        self.time_from(&response)
    }

    /// The bridge's time (`GetTime`).
    ///
    /// # Errors
    /// A link error, or [`ClientError::NonMonotonic`] when it is earlier
    /// than a time this client saw before.
    pub fn time(&mut self) -> Result<Instant, ClientError> {
        let response = self.request(&Request::GetTime)?;
        self.time_from(&response)
    }

    /// Emulation: the simulated robot's true state (`GetTruth`).
    ///
    /// # Errors
    /// `Remote { code: Unsupported, .. }` from a real bridge, or a link
    /// error.
    pub fn truth(&mut self) -> Result<Truth, ClientError> {
        match self.request(&Request::GetTruth)? {
            Response::Truth(t) => Ok(t),
            other => Err(unexpected(&other)),
        }
    }

    /// Emulation: which robot the bridge simulates (`GetPlant`).
    ///
    /// # Errors
    /// `Remote { code: Unsupported, .. }` from a real bridge (or an
    /// emulator that does not say), or a link error.
    pub fn plant(&mut self) -> Result<PlantIdentity, ClientError> {
        match self.request(&Request::GetPlant)? {
            Response::Plant(p) => Ok(p),
            other => Err(unexpected(&other)),
        }
    }

    /// Emulation: restarts the bridge's simulated world with `seed` at
    /// time 0 (`Reset`) and returns its time. The client forgets the time
    /// and the pings of the old world.
    ///
    /// # Errors
    /// `Remote { code: Unsupported, .. }` from a real bridge, or a link
    /// error.
    pub fn reset_world(&mut self, seed: u64) -> Result<Instant, ClientError> {
        let response = self.request(&Request::Reset { seed })?;
        self.pings.clear();
        self.last_time = None;
        self.time_from(&response)
    }

    fn time_from(&mut self, response: &Response) -> Result<Instant, ClientError> {
        match *response {
            Response::Time(t) => {
                if self.last_time.is_some_and(|last| t < last) {
                    return Err(ClientError::NonMonotonic);
                }
                self.last_time = Some(t);
                Ok(t)
            }
            ref other => Err(unexpected(other)),
        }
    }

    fn done(&mut self, request: &Request) -> Result<(), ClientError> {
        match self.request(request)? {
            Response::Done => Ok(()),
            other => Err(unexpected(&other)),
        }
    }

    fn send(&mut self, bytes: &[u8]) -> Result<(), ClientError> {
        match self.io.write_all(bytes).and_then(|()| self.io.flush()) {
            // A write that timed out (a full buffer) is a lost attempt.
            Err(e) if !is_timeout(&e) => Err(ClientError::Disconnected(e.kind())),
            _ => Ok(()),
        }
    }

    /// Reads until the response `seq` arrives (`Some`) or the timeout
    /// passes (`None`).
    fn await_response(&mut self, seq: u8) -> Result<Option<Response>, ClientError> {
        let start = StdInstant::now();
        let mut buf = [0_u8; 256];
        loop {
            let n = match self.io.read(&mut buf) {
                Ok(0) => return Err(ClientError::Disconnected(io::ErrorKind::UnexpectedEof)),
                Ok(n) => n,
                Err(e) if is_timeout(&e) || e.kind() == io::ErrorKind::Interrupted => 0,
                Err(e) => return Err(ClientError::Disconnected(e.kind())),
            };
            let mut found = None;
            for frame in self.decoder.feed(buf.get(..n).unwrap_or(&[])).flatten() {
                if frame.direction() != Direction::Response {
                    self.stats.ignored = self.stats.ignored.saturating_add(1);
                } else if frame.seq() != seq || found.is_some() {
                    self.stats.late = self.stats.late.saturating_add(1);
                } else {
                    found = Some(Response::parse(&frame).map_err(|_| ClientError::BadResponse));
                }
            }
            if let Some(response) = found {
                return response.map(Some);
            }
            if start.elapsed() >= self.config.timeout {
                return Ok(None);
            }
        }
    }
}

fn is_timeout(e: &io::Error) -> bool {
    matches!(
        e.kind(),
        io::ErrorKind::TimedOut | io::ErrorKind::WouldBlock
    )
}

/// The error for a response of the wrong kind: the bridge's own error if it
/// sent one.
fn unexpected(response: &Response) -> ClientError {
    match *response {
        Response::Error { code, index } => ClientError::Remote {
            code,
            index: usize::from(index),
        },
        _ => ClientError::BadResponse,
    }
}

impl<T> parallel_bus::ErrorType for BridgeClient<T> {
    type Error = ClientError;
}

impl<T: Read + Write> ParallelBus for BridgeClient<T> {
    /// The board's port count from [`BridgeClient::hello`]; 0 before it.
    fn port_count(&self) -> u8 {
        self.info.map_or(0, |i| i.port_count)
    }

    fn set_direction(&mut self, port: u8, output_mask: u8) -> Result<(), ClientError> {
        let single = Request::SetDirection {
            port,
            mask: output_mask,
        };
        if self.config.write_behind {
            let op = Op::SetDirection {
                port,
                mask: output_mask,
            };
            return self.queue(op, &single);
        }
        self.done(&single)
    }

    fn write(&mut self, port: u8, value: u8) -> Result<(), ClientError> {
        let single = Request::WritePort { port, value };
        if self.config.write_behind {
            return self.queue(Op::Write { port, value }, &single);
        }
        self.done(&single)
    }

    /// With write-behind and operations queued, the queue and this read
    /// travel as one batch; otherwise one `ReadPort` request.
    fn read(&mut self, port: u8) -> Result<u8, ClientError> {
        if !self.pending.is_empty() && port <= super::message::MAX_BATCH_PORT {
            let mut ops = core::mem::take(&mut self.pending);
            ops.push(Op::Read { port });
            let result = self.run_batch(&ops);
            ops.clear();
            self.pending = ops;
            return result?.last().copied().ok_or(ClientError::BadResponse);
        }
        match self.request(&Request::ReadPort { port })? {
            Response::Value(v) => Ok(v),
            other => Err(unexpected(&other)),
        }
    }

    /// One `WriteBit` request (or a queued op): the bridge's board does it
    /// its own way (a bit set/reset on an 8255 port C), never as a read and
    /// a write.
    fn write_bit(&mut self, port: u8, bit: u8, value: bool) -> Result<(), ClientError> {
        let single = Request::WriteBit { port, bit, value };
        if self.config.write_behind {
            return self.queue(Op::WriteBit { port, bit, value }, &single);
        }
        self.done(&single)
    }

    /// [`BridgeClient::flush_queue`].
    fn flush(&mut self) -> Result<(), ClientError> {
        self.flush_queue()
    }
}

impl<T> clock::ErrorType for BridgeClient<T> {
    type Error = ClientError;
}

impl<T: Read + Write> Clock for BridgeClient<T> {
    /// [`BridgeClient::time`].
    fn now(&mut self) -> Result<Instant, ClientError> {
        self.time()
    }
}

impl<T> orientation::ErrorType for BridgeClient<T> {
    type Error = ClientError;
}

impl<T: Read + Write> OrientationSensor for BridgeClient<T> {
    /// A buffered ping if there is one; otherwise one `PollSonar` request
    /// (up to [`MAX_PINGS`](super::message::MAX_PINGS) pings buffered). [`ClientError::Overrun`] is
    /// returned once when the bridge reports lost pings, before the pings
    /// of that answer.
    fn poll(&mut self) -> Result<Option<Ping>, ClientError> {
        if let Some(ping) = self.pings.pop_front() {
            return Ok(Some(ping));
        }
        match self.request(&Request::PollSonar)? {
            Response::Pings { pings, overrun } => {
                self.pings.extend(pings.as_slice().iter().copied());
                if overrun {
                    return Err(ClientError::Overrun);
                }
                Ok(self.pings.pop_front())
            }
            other => Err(unexpected(&other)),
        }
    }

    fn baseline_mm(&self) -> f32 {
        self.config.baseline_mm
    }
}
