//! Framing: HDLC-style byte stuffing, a three-byte header and a CRC-16.
//!
//! # On the wire
//!
//! ```text
//! 0x7E | stuffed( header | seq | type | payload (0–128 bytes) | crc lo | crc hi ) | 0x7E
//! ```
//!
//! | Byte (unstuffed body) | Field | Meaning |
//! |---|---|---|
//! | — | flag `0x7E` | opens the frame (the encoder always sends it) |
//! | 0 | header | bits 7–4: frame version, [`FRAME_VERSION`] (1); bits 3–1: reserved, 0; bit 0: [`Direction`] (0 request, host → bridge; 1 response, bridge → host) |
//! | 1 | sequence number | u8, chosen by the host, echoed by the bridge |
//! | 2 | message type | u8, see [`message`](super::message) |
//! | 3 … 3+n−1 | payload | n bytes, 0 ≤ n ≤ [`MAX_PAYLOAD`] (128); its length is what is left between header and CRC |
//! | 3+n, 3+n+1 | CRC | CRC-16/CCITT-FALSE of bytes 0 … 3+n−1, **little-endian** (low byte first) |
//! | — | flag `0x7E` | closes the frame |
//!
//! **Byte stuffing.** Inside the flags, every `0x7E` (flag) or `0x7D`
//! (escape) of the body is sent as `0x7D` followed by the byte XOR `0x20`:
//! `0x7E` → `7D 5E`, `0x7D` → `7D 5D`. No other byte is escaped, and an
//! escape followed by anything but `5E` or `5D` is an error. The stuffed
//! body is 5 to [`MAX_BODY_LEN`] (133) bytes before stuffing, so an encoded
//! frame is 7 to [`MAX_ENCODED_LEN`] (268) bytes.
//!
//! **CRC.** CRC-16/CCITT-FALSE: polynomial 0x1021, initial value 0xFFFF, not
//! reflected, no final XOR; the check value of the ASCII bytes `123456789`
//! is 0x29B1 ([`crc16`]). It is computed over the *unstuffed* header and
//! payload.
//!
//! **Flags.** Consecutive frames may share a flag (`7E frame 7E frame 7E`)
//! or not (`7E frame 7E 7E frame 7E`); an empty body between two flags is
//! idle fill and ignored.
//!
//! # Decoding and resynchronisation
//!
//! [`Decoder`] is a byte-at-a-time state machine with a fixed 133-byte
//! buffer. It never panics and never allocates. It starts *hunting* for a
//! flag (bytes before the first flag are discarded). Then:
//!
//! | Event | Error ([`DecodeError`]) | Then |
//! |---|---|---|
//! | a flag after 1–4 body bytes | `TooShort` | a new frame starts at that flag |
//! | a flag after ≥ 5 body bytes, CRC wrong | `BadCrc` | a new frame starts at that flag |
//! | CRC right but header not `0x10`/`0x11` | `BadHeader` | a new frame starts at that flag |
//! | a 134th body byte | `TooLong` | hunt for the next flag |
//! | `7D` then a flag | `BadEscape` (HDLC abort) | a new frame starts at that flag |
//! | `7D` then any byte but `5E`/`5D` | `BadEscape` | hunt for the next flag |
//!
//! Each error is counted ([`DecoderStats`]). Because the encoder opens every
//! frame with its own flag, a valid frame is recovered whatever garbage
//! preceded it; garbage *inside* a frame is caught by the CRC (all burst
//! errors up to 16 bits, and all but 1 in 65 536 others).

use core::fmt;

/// Opens and closes every frame.
pub const FLAG: u8 = 0x7E;
/// Escapes a `FLAG` or `ESCAPE` byte of the body.
pub const ESCAPE: u8 = 0x7D;
/// An escaped byte is sent XOR this.
pub const ESCAPE_XOR: u8 = 0x20;
/// The frame-format version in the header's high nibble.
pub const FRAME_VERSION: u8 = 1;
/// Largest payload, bytes.
pub const MAX_PAYLOAD: usize = 128;
/// Header length (header byte, sequence number, message type), bytes.
pub const HEADER_LEN: usize = 3;
/// CRC length, bytes.
pub const CRC_LEN: usize = 2;
/// Shortest unstuffed body (empty payload), bytes.
pub const MIN_BODY_LEN: usize = HEADER_LEN + CRC_LEN;
/// Longest unstuffed body (maximal payload), bytes.
pub const MAX_BODY_LEN: usize = HEADER_LEN + MAX_PAYLOAD + CRC_LEN;
/// Longest encoded frame: two flags and a body in which every byte is
/// escaped, bytes (268).
pub const MAX_ENCODED_LEN: usize = 2 + 2 * MAX_BODY_LEN;

// The payload length travels in a `u8` inside `Frame`.
const _: () = assert!(MAX_PAYLOAD <= 255);

/// The `crc` crate's CRC-16/IBM-3740, also known as CCITT-FALSE; without a
/// table, so that none goes into flash.
const CRC16: crc::Crc<u16, crc::NoTable> =
    crc::Crc::<u16, crc::NoTable>::new(&crc::CRC_16_IBM_3740);

/// CRC-16/CCITT-FALSE of `data`: polynomial 0x1021, initial value 0xFFFF,
/// not reflected, no final XOR. `crc16(b"123456789") == 0x29B1`.
#[must_use]
pub const fn crc16(data: &[u8]) -> u16 {
    CRC16.checksum(data)
}

/// Continues a CRC-16/CCITT-FALSE computation: `crc16_update(crc16(a), b)`
/// is the CRC of `a` followed by `b` (no final XOR, so a finished CRC is a
/// valid running state).
#[must_use]
pub fn crc16_update(crc: u16, data: &[u8]) -> u16 {
    let mut digest = CRC16.digest_with_initial(crc);
    digest.update(data);
    digest.finalize()
}

/// Which way a frame travels (bit 0 of the header byte).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Direction {
    /// Host (laptop) → bridge.
    Request,
    /// Bridge → host.
    Response,
}

impl Direction {
    /// The header byte of a frame going this way: version in the high
    /// nibble, direction in bit 0 (`0x10` request, `0x11` response).
    #[must_use]
    pub const fn header_byte(self) -> u8 {
        (FRAME_VERSION << 4)
            | match self {
                Self::Request => 0,
                Self::Response => 1,
            }
    }

    /// The direction a header byte announces, or `None` for a wrong version
    /// or reserved bits set.
    #[must_use]
    pub const fn from_header_byte(byte: u8) -> Option<Self> {
        if byte == Self::Request.header_byte() {
            Some(Self::Request)
        } else if byte == Self::Response.header_byte() {
            Some(Self::Response)
        } else {
            None
        }
    }
}

/// Why a frame could not be built.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FrameError {
    /// A payload longer than [`MAX_PAYLOAD`] bytes.
    PayloadTooLong(usize),
}

impl fmt::Display for FrameError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::PayloadTooLong(n) => write!(
                f,
                "a payload of {n} bytes is longer than the {MAX_PAYLOAD} a frame holds"
            ),
        }
    }
}

impl core::error::Error for FrameError {}

/// One frame, unstuffed and without its CRC: direction, sequence number,
/// message type and up to [`MAX_PAYLOAD`] payload bytes (stored inline; no
/// heap).
///
/// Every accessor is total: the payload length is checked once, when the
/// frame is built ([`Frame::new`]) or decoded.
#[derive(Clone, Copy)]
pub struct Frame {
    direction: Direction,
    seq: u8,
    msg_type: u8,
    len: u8,
    payload: [u8; MAX_PAYLOAD],
}

impl Frame {
    /// A frame with this payload.
    ///
    /// # Errors
    /// [`FrameError::PayloadTooLong`] beyond [`MAX_PAYLOAD`] (128) bytes.
    pub fn new(
        direction: Direction,
        seq: u8,
        msg_type: u8,
        payload: &[u8],
    ) -> Result<Self, FrameError> {
        let mut buf = [0; MAX_PAYLOAD];
        let slot = buf
            .get_mut(..payload.len())
            .ok_or(FrameError::PayloadTooLong(payload.len()))?;
        slot.copy_from_slice(payload);
        let len =
            u8::try_from(payload.len()).map_err(|_| FrameError::PayloadTooLong(payload.len()))?;
        Ok(Self {
            direction,
            seq,
            msg_type,
            len,
            payload: buf,
        })
    }

    /// A frame from a payload buffer of which the first `len` bytes count
    /// (`len` is clamped to [`MAX_PAYLOAD`]).
    pub(crate) fn from_array(
        direction: Direction,
        seq: u8,
        msg_type: u8,
        payload: [u8; MAX_PAYLOAD],
        len: usize,
    ) -> Self {
        Self {
            direction,
            seq,
            msg_type,
            len: u8::try_from(len.min(MAX_PAYLOAD)).unwrap_or(0),
            payload,
        }
    }

    /// Which way the frame goes.
    #[must_use]
    pub const fn direction(&self) -> Direction {
        self.direction
    }

    /// The sequence number.
    #[must_use]
    pub const fn seq(&self) -> u8 {
        self.seq
    }

    /// The message type byte.
    #[must_use]
    pub const fn msg_type(&self) -> u8 {
        self.msg_type
    }

    /// The payload (0 to [`MAX_PAYLOAD`] bytes).
    #[must_use]
    pub fn payload(&self) -> &[u8] {
        self.payload
            .get(..usize::from(self.len))
            .unwrap_or(&self.payload)
    }

    /// The length of the unstuffed body (header, payload and CRC), bytes:
    /// 5 to [`MAX_BODY_LEN`].
    #[must_use]
    pub fn body_len(&self) -> usize {
        MIN_BODY_LEN.saturating_add(usize::from(self.len))
    }

    /// The CRC this frame carries on the wire.
    #[must_use]
    pub fn crc(&self) -> u16 {
        let header = [self.direction.header_byte(), self.seq, self.msg_type];
        crc16_update(crc16(&header), self.payload())
    }

    /// The length of this frame once encoded (flags and escapes included),
    /// bytes.
    #[must_use]
    pub fn encoded_len(&self) -> usize {
        let mut n: usize = 2;
        let crc = self.crc().to_le_bytes();
        let header = [self.direction.header_byte(), self.seq, self.msg_type];
        for &b in header.iter().chain(self.payload()).chain(&crc) {
            n = n.saturating_add(if needs_escape(b) { 2 } else { 1 });
        }
        n
    }
}

impl PartialEq for Frame {
    fn eq(&self, other: &Self) -> bool {
        self.direction == other.direction
            && self.seq == other.seq
            && self.msg_type == other.msg_type
            && self.payload() == other.payload()
    }
}

impl Eq for Frame {}

impl fmt::Debug for Frame {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Frame")
            .field("direction", &self.direction)
            .field("seq", &self.seq)
            .field("msg_type", &format_args!("{:#04x}", self.msg_type))
            .field("payload", &self.payload())
            .finish()
    }
}

const fn needs_escape(b: u8) -> bool {
    b == FLAG || b == ESCAPE
}

/// Why [`encode`] failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum EncodeError {
    /// The output buffer is shorter than the encoded frame (which needs at
    /// most [`MAX_ENCODED_LEN`] bytes).
    BufferTooSmall {
        /// The encoded length, bytes.
        needed: usize,
        /// The buffer's length, bytes.
        available: usize,
    },
}

impl fmt::Display for EncodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::BufferTooSmall { needed, available } => write!(
                f,
                "an encoded frame needs {needed} bytes, the buffer has {available}"
            ),
        }
    }
}

impl core::error::Error for EncodeError {}

/// Encodes `frame` into `out` (flag, stuffed body with CRC, flag); returns
/// the number of bytes written. A buffer of [`MAX_ENCODED_LEN`] (268) bytes
/// always suffices.
///
/// # Errors
/// [`EncodeError::BufferTooSmall`]; `out` is then left unchanged.
pub fn encode(frame: &Frame, out: &mut [u8]) -> Result<usize, EncodeError> {
    let needed = frame.encoded_len();
    if out.len() < needed {
        return Err(EncodeError::BufferTooSmall {
            needed,
            available: out.len(),
        });
    }
    let crc = frame.crc().to_le_bytes();
    let header = [frame.direction.header_byte(), frame.seq, frame.msg_type];
    let mut slots = out.iter_mut();
    let mut written: usize = 0;
    let mut put = |b: u8| {
        if let Some(slot) = slots.next() {
            *slot = b;
            written = written.saturating_add(1);
        }
    };
    put(FLAG);
    for &b in header.iter().chain(frame.payload()).chain(&crc) {
        if needs_escape(b) {
            put(ESCAPE);
            put(b ^ ESCAPE_XOR);
        } else {
            put(b);
        }
    }
    put(FLAG);
    Ok(written)
}

/// Why the [`Decoder`] threw a frame away.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum DecodeError {
    /// A flag after 1–4 body bytes (a truncated frame, or garbage).
    TooShort,
    /// More than [`MAX_BODY_LEN`] body bytes without a flag.
    TooLong,
    /// An escape followed by a flag (abort) or by a byte other than `0x5E`
    /// and `0x5D`.
    BadEscape,
    /// The CRC does not match.
    BadCrc,
    /// The CRC matched but the header byte is not `0x10` or `0x11` (another
    /// frame version, or reserved bits set).
    BadHeader,
}

impl fmt::Display for DecodeError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(match self {
            Self::TooShort => "frame shorter than its header and CRC",
            Self::TooLong => "frame longer than the largest payload",
            Self::BadEscape => "invalid escape sequence",
            Self::BadCrc => "CRC mismatch",
            Self::BadHeader => "unknown frame version or reserved header bits set",
        })
    }
}

impl core::error::Error for DecodeError {}

/// What the [`Decoder`] has seen since it was made (each counter saturates
/// at `u32::MAX`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub struct DecoderStats {
    /// Complete, CRC-checked frames yielded.
    pub frames: u32,
    /// [`DecodeError::TooShort`] frames.
    pub too_short: u32,
    /// [`DecodeError::TooLong`] frames.
    pub too_long: u32,
    /// [`DecodeError::BadEscape`] frames.
    pub bad_escape: u32,
    /// [`DecodeError::BadCrc`] frames.
    pub bad_crc: u32,
    /// [`DecodeError::BadHeader`] frames.
    pub bad_header: u32,
    /// Bytes dropped while hunting for a flag (before the first flag, and
    /// after an over-long frame or a bad escape), bytes.
    pub discarded_bytes: u32,
}

impl DecoderStats {
    /// All discarded frames, of every kind.
    #[must_use]
    pub const fn errors(&self) -> u32 {
        self.too_short
            .saturating_add(self.too_long)
            .saturating_add(self.bad_escape)
            .saturating_add(self.bad_crc)
            .saturating_add(self.bad_header)
    }

    fn count(&mut self, error: DecodeError) {
        let c = match error {
            DecodeError::TooShort => &mut self.too_short,
            DecodeError::TooLong => &mut self.too_long,
            DecodeError::BadEscape => &mut self.bad_escape,
            DecodeError::BadCrc => &mut self.bad_crc,
            DecodeError::BadHeader => &mut self.bad_header,
        };
        *c = c.saturating_add(1);
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum State {
    /// Waiting for a flag; everything else is dropped.
    Hunting,
    /// Inside a frame.
    Body,
    /// Inside a frame, after an escape.
    Escaped,
}

/// The streaming frame decoder. See the [module docs](self) for the
/// resynchronisation rules.
///
/// ```
/// use crosstrack_dg96::bridge::frame::{encode, Decoder, Direction, Frame, MAX_ENCODED_LEN};
///
/// let frame = Frame::new(Direction::Request, 7, 0x04, &[0x7E])?;
/// let mut wire = [0; MAX_ENCODED_LEN];
/// let n = encode(&frame, &mut wire)?;
/// // flag, header, seq, type, the escaped 0x7E, CRC 0x496A low byte first, flag
/// assert_eq!(&wire[..n], &[0x7E, 0x10, 7, 0x04, 0x7D, 0x5E, 0x6A, 0x49, 0x7E]);
///
/// let mut decoder = Decoder::new();
/// assert_eq!(decoder.feed(b"garbage").count(), 0); // hunting for a flag
/// let frames: Vec<_> = decoder.feed(&wire[..n]).collect();
/// assert_eq!(frames, [Ok(frame)]);
/// assert_eq!(decoder.stats().discarded_bytes, 7);
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
#[derive(Debug, Clone)]
pub struct Decoder {
    buf: [u8; MAX_BODY_LEN],
    len: usize,
    state: State,
    stats: DecoderStats,
}

impl Default for Decoder {
    fn default() -> Self {
        Self::new()
    }
}

impl Decoder {
    /// A decoder hunting for the first flag.
    #[must_use]
    pub const fn new() -> Self {
        Self {
            buf: [0; MAX_BODY_LEN],
            len: 0,
            state: State::Hunting,
            stats: DecoderStats {
                frames: 0,
                too_short: 0,
                too_long: 0,
                bad_escape: 0,
                bad_crc: 0,
                bad_header: 0,
                discarded_bytes: 0,
            },
        }
    }

    /// The counters.
    #[must_use]
    pub const fn stats(&self) -> DecoderStats {
        self.stats
    }

    /// Drops any partial frame and hunts for the next flag (counters are
    /// kept).
    pub const fn reset(&mut self) {
        self.len = 0;
        self.state = State::Hunting;
    }

    /// `true` between frames: hunting, or just after a flag with no body
    /// byte yet.
    #[must_use]
    pub const fn is_idle(&self) -> bool {
        matches!(self.state, State::Hunting) || (matches!(self.state, State::Body) && self.len == 0)
    }

    /// Takes one byte. Returns `Some(Ok(frame))` when it completed a valid
    /// frame, `Some(Err(_))` when it made the decoder throw a frame away,
    /// `None` otherwise.
    pub fn push(&mut self, byte: u8) -> Option<Result<Frame, DecodeError>> {
        match (self.state, byte) {
            (State::Hunting, FLAG) => {
                self.start();
                None
            }
            (State::Hunting, _) => {
                self.stats.discarded_bytes = self.stats.discarded_bytes.saturating_add(1);
                None
            }
            (State::Body, FLAG) => {
                let result = self.finish();
                self.start();
                result
            }
            (State::Body, ESCAPE) => {
                self.state = State::Escaped;
                None
            }
            (State::Body, _) => self.store(byte),
            (State::Escaped, FLAG) => {
                // 7D 7E: the HDLC abort sequence; the flag opens a new frame.
                self.start();
                Some(Err(self.fail(DecodeError::BadEscape)))
            }
            (State::Escaped, _) => {
                let unescaped = byte ^ ESCAPE_XOR;
                if needs_escape(unescaped) {
                    self.state = State::Body;
                    self.store(unescaped)
                } else {
                    self.reset();
                    Some(Err(self.fail(DecodeError::BadEscape)))
                }
            }
        }
    }

    /// Takes a slice of bytes; the iterator yields what [`Decoder::push`]
    /// returns for each byte, skipping the `None`s. Bytes the iterator has
    /// not reached when it is dropped are not consumed.
    pub fn feed<'d, 'b>(&'d mut self, bytes: &'b [u8]) -> Feed<'d, 'b> {
        Feed {
            decoder: self,
            bytes: bytes.iter(),
        }
    }

    const fn start(&mut self) {
        self.len = 0;
        self.state = State::Body;
    }

    fn fail(&mut self, error: DecodeError) -> DecodeError {
        self.stats.count(error);
        error
    }

    fn store(&mut self, byte: u8) -> Option<Result<Frame, DecodeError>> {
        if let Some(slot) = self.buf.get_mut(self.len) {
            *slot = byte;
            self.len = self.len.saturating_add(1);
            None
        } else {
            self.reset();
            Some(Err(self.fail(DecodeError::TooLong)))
        }
    }

    /// A flag closed a body of `self.len` bytes.
    fn finish(&mut self) -> Option<Result<Frame, DecodeError>> {
        if self.len == 0 {
            return None; // idle fill, or the shared flag between two frames
        }
        let result = self.check();
        match result {
            Ok(_) => self.stats.frames = self.stats.frames.saturating_add(1),
            Err(e) => self.stats.count(e),
        }
        Some(result)
    }

    fn check(&self) -> Result<Frame, DecodeError> {
        let body = self.buf.get(..self.len).ok_or(DecodeError::TooLong)?;
        let Some((covered, [crc_lo, crc_hi])) = body.split_last_chunk::<CRC_LEN>() else {
            return Err(DecodeError::TooShort);
        };
        let [header, seq, msg_type, payload @ ..] = covered else {
            return Err(DecodeError::TooShort);
        };
        if crc16(covered) != u16::from_le_bytes([*crc_lo, *crc_hi]) {
            return Err(DecodeError::BadCrc);
        }
        let direction = Direction::from_header_byte(*header).ok_or(DecodeError::BadHeader)?;
        Frame::new(direction, *seq, *msg_type, payload).map_err(|_| DecodeError::TooLong)
    }
}

/// The frames and errors found in a slice: see [`Decoder::feed`].
#[derive(Debug)]
pub struct Feed<'d, 'b> {
    decoder: &'d mut Decoder,
    bytes: core::slice::Iter<'b, u8>,
}

impl Iterator for Feed<'_, '_> {
    type Item = Result<Frame, DecodeError>;

    fn next(&mut self) -> Option<Self::Item> {
        self.bytes.by_ref().find_map(|&b| self.decoder.push(b))
    }
}
