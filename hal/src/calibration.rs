//! Calibration storage: the identified `C_R` and the drive-loop gains, kept
//! across power cycles with an integrity check.
//!
//! The paper's point is that once `C_R` is identified the robot runs without
//! the sonars, so the stored calibration is the robot's memory: losing it, or
//! silently acting on a corrupted one, is the failure that matters.
//!
//! # For driver implementers
//!
//! Store the bytes of [`CalibrationRecord::encode`] and give back what
//! [`CalibrationRecord::decode`] accepts. `load` returns `Ok(None)` when
//! nothing valid is stored ("uncalibrated"), never a record that failed its
//! check. A medium that can be interrupted mid-write (flash) should keep two
//! slots and write the older one, so that a power cut leaves the previous
//! record intact; the `generation` counter says which slot is newer.
//!
//! # For controller code
//!
//! On boot, `load`: with a record, start the supervisor fixed on its gains;
//! without, identify. After a successful identification, `store` once.
//!
//! # The record on the medium
//!
//! [`CalibrationRecord::SIZE`] bytes, little-endian:
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `"CTCR"` |
//! | 4 | 2 | version (1) |
//! | 6 | 2 | flags: bit 0 = `c_r_std` present |
//! | 8 | 4 | generation (u32, wraps; compare with [`generation_newer`]) |
//! | 12 | 4 × 7 | `c_l`, `c_r`, `c_r_std`, `k_l`, `k_r`, `tau_l_s`, `tau_r_s` (f32) |
//! | 40 | 4 | CRC-32 (IEEE 802.3) of bytes 0..40 |

crate::error_scaffold!("calibration store");

/// What kind of failure a calibration store reported.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ErrorKind {
    /// The medium failed to read, erase or program.
    Device,
    /// The medium did not answer in time.
    Timeout,
    /// The medium refused a write it could not verify (worn out or failing).
    WriteFailed,
    /// Stores are rate-limited to protect the medium; try later.
    Busy,
    /// Anything else.
    Other,
}

impl core::fmt::Display for ErrorKind {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Device => "storage device error",
            Self::Timeout => "storage timeout",
            Self::WriteFailed => "storage write not verified",
            Self::Busy => "store rate-limited",
            Self::Other => "storage error",
        })
    }
}

impl core::error::Error for ErrorKind {}

/// Where the calibration lives.
pub trait CalibrationStore: ErrorType {
    /// The newest valid record, or `None` when nothing valid is stored.
    ///
    /// # Errors
    /// `Device` or `Timeout` when the medium cannot be read at all.
    fn load(&mut self) -> Result<Option<CalibrationRecord>, Self::Error>;

    /// Stores `record` (the caller sets its generation; see
    /// [`CalibrationRecord::next_generation`]), unless the implementation
    /// documents that it assigns the generation itself from what is on the
    /// medium (`crosstrack-storage`'s two-slot flash store does, so that no
    /// two stored records share a generation).
    ///
    /// # Errors
    /// `Device`, `Timeout`, `WriteFailed`, or `Busy`.
    fn store(&mut self, record: &CalibrationRecord) -> Result<(), Self::Error>;
}

impl<T: CalibrationStore + ?Sized> CalibrationStore for &mut T {
    fn load(&mut self) -> Result<Option<CalibrationRecord>, Self::Error> {
        T::load(self)
    }
    fn store(&mut self, record: &CalibrationRecord) -> Result<(), Self::Error> {
        T::store(self, record)
    }
}

/// The calibration a robot keeps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CalibrationRecord {
    /// Write counter: the newer of two records has the later generation
    /// (modulo 2³², see [`generation_newer`]).
    pub generation: u32,
    /// Compensation gain `C_L` (dimensionless).
    pub c_l: f32,
    /// Compensation gain `C_R` (dimensionless).
    pub c_r: f32,
    /// Standard deviation of `C_R` from the identification, if known.
    pub c_r_std: Option<f32>,
    /// Left drive-loop DC gain `K_L`, rad/s per mm/s.
    pub k_l: f32,
    /// Right drive-loop DC gain `K_R`, rad/s per mm/s.
    pub k_r: f32,
    /// Left drive-loop time constant, s.
    pub tau_l_s: f32,
    /// Right drive-loop time constant, s.
    pub tau_r_s: f32,
}

/// Why stored bytes were not accepted as a record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum DecodeError {
    /// Not [`CalibrationRecord::SIZE`] bytes.
    Length,
    /// The magic is not `"CTCR"` (erased or foreign data).
    Magic,
    /// A version this code does not know.
    Version,
    /// The CRC does not match: the bytes are corrupt.
    Crc,
    /// The CRC matches but a field is physically absurd; names the field.
    Implausible(&'static str),
}

impl core::fmt::Display for DecodeError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Length => f.write_str("calibration record has the wrong length"),
            Self::Magic => f.write_str("no calibration record (magic missing)"),
            Self::Version => f.write_str("calibration record of an unknown version"),
            Self::Crc => f.write_str("calibration record corrupt (CRC mismatch)"),
            Self::Implausible(field) => {
                write!(f, "calibration record field `{field}` is implausible")
            }
        }
    }
}

impl core::error::Error for DecodeError {}

/// The ranges a decoded record must fall in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Plausibility {
    /// Smallest plausible `C_R/C_L`.
    pub c_r_min: f32,
    /// Largest plausible `C_R/C_L`.
    pub c_r_max: f32,
    /// Largest plausible drive-loop DC gain, rad/s per mm/s.
    pub k_max: f32,
    /// Largest plausible drive-loop time constant, s.
    pub tau_max_s: f32,
}

impl Default for Plausibility {
    /// `C_R/C_L` in `[0.5, 1.5]`, `K` up to 1 rad/s per mm/s (a 1 mm
    /// sprocket), `τ` up to 10 s.
    fn default() -> Self {
        Self {
            c_r_min: 0.5,
            c_r_max: 1.5,
            k_max: 1.0,
            tau_max_s: 10.0,
        }
    }
}

const MAGIC: [u8; 4] = *b"CTCR";
const VERSION: u16 = 1;
const FLAG_STD: u16 = 1;
const PAYLOAD: usize = 40;

impl CalibrationRecord {
    /// Encoded size, bytes.
    pub const SIZE: usize = PAYLOAD + 4;

    /// The generation a record written after `self` should carry.
    #[must_use]
    pub const fn next_generation(&self) -> u32 {
        self.generation.wrapping_add(1)
    }

    /// The bytes to store, CRC included.
    #[must_use]
    pub fn encode(&self) -> [u8; Self::SIZE] {
        let mut out = [0_u8; Self::SIZE];
        let flags = if self.c_r_std.is_some() { FLAG_STD } else { 0 };
        let fields = [
            self.c_l,
            self.c_r,
            self.c_r_std.unwrap_or(0.0),
            self.k_l,
            self.k_r,
            self.tau_l_s,
            self.tau_r_s,
        ];
        let mut w = Writer {
            buf: &mut out,
            at: 0,
        };
        w.put(&MAGIC);
        w.put(&VERSION.to_le_bytes());
        w.put(&flags.to_le_bytes());
        w.put(&self.generation.to_le_bytes());
        for f in fields {
            w.put(&f.to_le_bytes());
        }
        let crc = crc32(out.get(..PAYLOAD).unwrap_or(&[]));
        if let Some(tail) = out.get_mut(PAYLOAD..) {
            tail.copy_from_slice(&crc.to_le_bytes());
        }
        out
    }

    /// A record from stored bytes, checked for length, magic, version, CRC
    /// and the default [`Plausibility`].
    ///
    /// # Errors
    /// The first [`DecodeError`] found.
    pub fn decode(bytes: &[u8]) -> Result<Self, DecodeError> {
        Self::decode_with(bytes, &Plausibility::default())
    }

    /// As [`CalibrationRecord::decode`] with explicit plausibility ranges.
    ///
    /// # Errors
    /// The first [`DecodeError`] found.
    pub fn decode_with(bytes: &[u8], limits: &Plausibility) -> Result<Self, DecodeError> {
        if bytes.len() != Self::SIZE {
            return Err(DecodeError::Length);
        }
        let mut r = Reader { buf: bytes, at: 0 };
        if r.array::<4>() != Some(MAGIC) {
            return Err(DecodeError::Magic);
        }
        let version = r.array::<2>().map(u16::from_le_bytes);
        let flags = r.array::<2>().map(u16::from_le_bytes).unwrap_or(0);
        let generation = r.array::<4>().map(u32::from_le_bytes).unwrap_or(0);
        let mut f = [0.0_f32; 7];
        for v in &mut f {
            *v = r.array::<4>().map(f32::from_le_bytes).unwrap_or(f32::NAN);
        }
        let stored_crc = r.array::<4>().map(u32::from_le_bytes);
        if stored_crc != Some(crc32(bytes.get(..PAYLOAD).unwrap_or(&[]))) {
            return Err(DecodeError::Crc);
        }
        if version != Some(VERSION) {
            return Err(DecodeError::Version);
        }
        let [c_l, c_r, c_r_std, k_l, k_r, tau_l_s, tau_r_s] = f;
        let record = Self {
            generation,
            c_l,
            c_r,
            c_r_std: (flags & FLAG_STD != 0).then_some(c_r_std),
            k_l,
            k_r,
            tau_l_s,
            tau_r_s,
        };
        record.check(limits)?;
        Ok(record)
    }

    /// Checks every field against `limits`.
    ///
    /// # Errors
    /// [`DecodeError::Implausible`] naming the first absurd field.
    pub fn check(&self, limits: &Plausibility) -> Result<(), DecodeError> {
        let positive = |x: f32, max: f32| x.is_finite() && x > 0.0 && x <= max;
        if !positive(self.c_l, f32::MAX) {
            return Err(DecodeError::Implausible("c_l"));
        }
        let ratio = self.c_r / self.c_l;
        if !(positive(self.c_r, f32::MAX) && ratio >= limits.c_r_min && ratio <= limits.c_r_max) {
            return Err(DecodeError::Implausible("c_r"));
        }
        if self.c_r_std.is_some_and(|s| !(s.is_finite() && s >= 0.0)) {
            return Err(DecodeError::Implausible("c_r_std"));
        }
        for (value, max, name) in [
            (self.k_l, limits.k_max, "k_l"),
            (self.k_r, limits.k_max, "k_r"),
            (self.tau_l_s, limits.tau_max_s, "tau_l_s"),
            (self.tau_r_s, limits.tau_max_s, "tau_r_s"),
        ] {
            if !positive(value, max) {
                return Err(DecodeError::Implausible(name));
            }
        }
        Ok(())
    }
}

/// `true` when generation `a` is newer than `b`, modulo 2³²: the counter may
/// wrap, and of two records written one after the other the later is the one
/// less than half the range ahead.
#[must_use]
pub const fn generation_newer(a: u32, b: u32) -> bool {
    let d = a.wrapping_sub(b);
    d != 0 && d < 0x8000_0000
}

/// CRC-32 (IEEE 802.3, reflected, polynomial `0xEDB88320`), the checksum of
/// zip and Ethernet (the `crc` crate's `CRC_32_ISO_HDLC`); computed without
/// a table, so it needs none in flash.
#[must_use]
pub fn crc32(bytes: &[u8]) -> u32 {
    const CRC32: crc::Crc<u32, crc::NoTable> =
        crc::Crc::<u32, crc::NoTable>::new(&crc::CRC_32_ISO_HDLC);
    CRC32.checksum(bytes)
}

struct Writer<'a> {
    buf: &'a mut [u8],
    at: usize,
}

impl Writer<'_> {
    fn put(&mut self, bytes: &[u8]) {
        let end = self.at.saturating_add(bytes.len());
        if let Some(dst) = self.buf.get_mut(self.at..end) {
            dst.copy_from_slice(bytes);
        }
        self.at = end;
    }
}

struct Reader<'a> {
    buf: &'a [u8],
    at: usize,
}

impl Reader<'_> {
    fn array<const N: usize>(&mut self) -> Option<[u8; N]> {
        let end = self.at.saturating_add(N);
        let out = self.buf.get(self.at..end)?.try_into().ok();
        self.at = end;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const PAPER: CalibrationRecord = CalibrationRecord {
        generation: 7,
        c_l: 1.0,
        c_r: 1.003,
        c_r_std: Some(2.5e-4),
        k_l: 7.608e-3,
        k_r: 7.458e-3,
        tau_l_s: 0.1,
        tau_r_s: 0.1,
    };

    #[test]
    fn crc_check_value() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }

    /// The bitwise CRC-32 this crate computed before it used the `crc`
    /// crate: every record written by earlier firmware must still verify.
    fn bitwise_crc32(bytes: &[u8]) -> u32 {
        let mut crc = 0xFFFF_FFFF_u32;
        for &b in bytes {
            crc ^= u32::from(b);
            for _ in 0..8 {
                let mask = (crc & 1).wrapping_neg();
                crc = (crc >> 1) ^ (0xEDB8_8320 & mask);
            }
        }
        !crc
    }

    #[test]
    fn records_are_bit_exact_with_earlier_firmware() {
        // Encoded by the hand-written CRC-32 before the switch to `crc`.
        const GOLDEN: [u8; 44] = [
            67, 84, 67, 82, 1, 0, 1, 0, 7, 0, 0, 0, 0, 0, 128, 63, 78, 98, 128, 63, 111, 18, 131,
            57, 136, 76, 249, 59, 61, 98, 244, 59, 205, 204, 204, 61, 205, 204, 204, 61, 89, 154,
            216, 233,
        ];
        const GOLDEN_NO_STD: [u8; 44] = [
            67, 84, 67, 82, 1, 0, 0, 0, 254, 255, 255, 255, 0, 0, 128, 63, 78, 98, 128, 63, 0, 0,
            0, 0, 136, 76, 249, 59, 61, 98, 244, 59, 205, 204, 204, 61, 205, 204, 204, 61, 124,
            223, 36, 74,
        ];
        assert_eq!(PAPER.encode(), GOLDEN);
        assert_eq!(CalibrationRecord::decode(&GOLDEN), Ok(PAPER));
        let other = CalibrationRecord {
            c_r_std: None,
            generation: 0xFFFF_FFFE,
            ..PAPER
        };
        assert_eq!(other.encode(), GOLDEN_NO_STD);
        let mut data = [0_u8; 257];
        for (i, b) in data.iter_mut().enumerate() {
            *b = (i as u8).wrapping_mul(37).wrapping_add(11);
        }
        for n in 0..data.len() {
            assert_eq!(crc32(&data[..n]), bitwise_crc32(&data[..n]), "{n} bytes");
        }
    }

    #[test]
    fn round_trip() {
        let bytes = PAPER.encode();
        assert_eq!(CalibrationRecord::decode(&bytes), Ok(PAPER));
        let no_std = CalibrationRecord {
            c_r_std: None,
            ..PAPER
        };
        assert_eq!(CalibrationRecord::decode(&no_std.encode()), Ok(no_std));
        assert_eq!(&bytes[..4], b"CTCR");
    }

    #[test]
    fn every_single_bit_flip_is_detected() {
        let bytes = PAPER.encode();
        for i in 0..bytes.len() * 8 {
            let mut b = bytes;
            b[i / 8] ^= 1 << (i % 8);
            assert!(CalibrationRecord::decode(&b).is_err(), "bit {i}");
        }
    }

    #[test]
    fn framing_errors() {
        let bytes = PAPER.encode();
        assert_eq!(
            CalibrationRecord::decode(&bytes[..43]),
            Err(DecodeError::Length)
        );
        assert_eq!(
            CalibrationRecord::decode(&[0xFF; 44]),
            Err(DecodeError::Magic)
        );
        let mut v2 = bytes;
        v2[4] = 2;
        let crc = crc32(&v2[..40]);
        v2[40..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(CalibrationRecord::decode(&v2), Err(DecodeError::Version));
    }

    #[test]
    fn generations_wrap() {
        assert!(generation_newer(1, 0));
        assert!(generation_newer(0, u32::MAX));
        assert!(!generation_newer(u32::MAX, 0));
        assert!(!generation_newer(5, 5));
        let last = CalibrationRecord {
            generation: u32::MAX,
            ..PAPER
        };
        assert!(generation_newer(last.next_generation(), last.generation));
    }
}
