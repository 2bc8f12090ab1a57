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
//! On boot, `load`: with a record, start the supervisor fixed on its gains
//! (and, when it carries an identified gauge, calibrate the odometry with
//! its `C_R` and gauge: `crosstrack-executive`'s `Boot::geometry`);
//! without, identify. After a successful identification, `store` once.
//!
//! # The record on the medium
//!
//! [`CalibrationRecord::SIZE`] bytes (52), little-endian, as
//! [`CalibrationRecord::encode`] writes them (version 2):
//!
//! | offset | size | field |
//! |---|---|---|
//! | 0 | 4 | magic `"CTCR"` |
//! | 4 | 2 | version (2) |
//! | 6 | 2 | flags: bit 0 = `c_r_std` present, bit 1 = `gauge_mm` present, bit 2 = `gauge_std_mm` present; the other bits are written 0 and ignored on reading |
//! | 8 | 4 | generation (u32, wraps; compare with [`generation_newer`]) |
//! | 12 | 4 × 7 | `c_l`, `c_r`, `c_r_std`, `k_l`, `k_r`, `tau_l_s`, `tau_r_s` (f32) |
//! | 40 | 4 | `gauge_mm`, the identified effective gauge, mm (f32) |
//! | 44 | 4 | `gauge_std_mm`, its standard deviation, mm (f32) |
//! | 48 | 4 | CRC-32 (IEEE 802.3) of bytes 0..48 |
//!
//! An absent optional field is written as `0.0` with its flag clear.
//!
//! ## Versions
//!
//! | version | size | written by | content |
//! |---|---|---|---|
//! | 1 | 44 | earlier firmware | bytes 0..40 as above (flag bit 0 only), CRC-32 of bytes 0..40 at 40 |
//! | 2 | 52 | this code | the table above: version 1 with the gauge and its std before the CRC |
//!
//! [`CalibrationRecord::decode`] accepts both: a version 1 record decodes to
//! the same fields with `gauge_mm` and `gauge_std_mm` `None` (the robot keeps
//! its nominal gauge), so a robot calibrated by earlier firmware stays
//! calibrated after an update. The version is read before the CRC because
//! it says where the CRC is; a version this code does not know is refused
//! ([`DecodeError::Version`]).
//!
//! A version 1 reader (earlier firmware, after a downgrade) refuses a
//! version 2 record: it reads 44 bytes and checks the CRC at 40..44, which
//! holds `gauge_mm`, so it sees a CRC mismatch, and if the CRC matched by
//! chance it refuses the unknown version 2. On a two-slot medium it then
//! loads the other slot's version 1 record if there is one (an older
//! calibration, never a corrupt one) or boots uncalibrated and identifies
//! again.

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
    /// The identified effective gauge, mm, when the identification
    /// estimated it with `C_R` (the joint estimator,
    /// `crosstrack_core::track_geometry`); `None` when only `C_R` was
    /// identified (and in every version 1 record): the nominal gauge stands.
    pub gauge_mm: Option<f32>,
    /// Standard deviation of `gauge_mm`, mm, if known (only with `gauge_mm`).
    pub gauge_std_mm: Option<f32>,
}

/// Why stored bytes were not accepted as a record.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum DecodeError {
    /// Not the size of the record's version: 44 bytes for version 1,
    /// [`CalibrationRecord::SIZE`] (52) for version 2 (with
    /// [`CalibrationRecord::decode_prefix`], fewer bytes than that), or too
    /// short for the magic and version.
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
    /// Smallest plausible effective gauge, mm.
    pub gauge_min_mm: f32,
    /// Largest plausible effective gauge, mm.
    pub gauge_max_mm: f32,
}

impl Plausibility {
    /// The default absolute gauge limits, mm: from 10 mm (a toy robot) to
    /// 10 m (no tracked vehicle is wider): they reject zero, negative,
    /// non-finite and absurd gauges for any robot.
    pub const GAUGE_LIMITS_MM: (f32, f32) = (10.0, 10_000.0);

    /// The gauge factors of [`Plausibility::with_nominal_gauge`]: an
    /// effective gauge of 0.5 to 3 times the nominal one. Skid steering
    /// widens the effective gauge by the ICR expansion `χ` (1.0 to about 2
    /// on tracks), and no robot turns as if it were half its width.
    pub const GAUGE_FACTORS: (f32, f32) = (0.5, 3.0);

    /// These limits with the gauge range set to [`Plausibility::GAUGE_FACTORS`]
    /// times `nominal_gauge_mm` (mm): what a robot that knows its nominal
    /// gauge tells its store. (For other factors, set
    /// [`Plausibility::gauge_min_mm`] and [`Plausibility::gauge_max_mm`]
    /// directly.) A nominal gauge that is not positive and finite gives an
    /// empty range: every record with a gauge is then refused.
    #[must_use]
    pub fn with_nominal_gauge(self, nominal_gauge_mm: f32) -> Self {
        let valid = nominal_gauge_mm.is_finite() && nominal_gauge_mm > 0.0;
        let (lo, hi) = Self::GAUGE_FACTORS;
        Self {
            gauge_min_mm: if valid {
                lo * nominal_gauge_mm
            } else {
                f32::NAN
            },
            gauge_max_mm: if valid {
                hi * nominal_gauge_mm
            } else {
                f32::NAN
            },
            ..self
        }
    }
}

impl Default for Plausibility {
    /// `C_R/C_L` in `[0.5, 1.5]`, `K` up to 1 rad/s per mm/s (a 1 mm
    /// sprocket), `τ` up to 10 s, the gauge within the absolute
    /// [`Plausibility::GAUGE_LIMITS_MM`] (10 mm to 10 m).
    fn default() -> Self {
        let (gauge_min_mm, gauge_max_mm) = Self::GAUGE_LIMITS_MM;
        Self {
            c_r_min: 0.5,
            c_r_max: 1.5,
            k_max: 1.0,
            tau_max_s: 10.0,
            gauge_min_mm,
            gauge_max_mm,
        }
    }
}

const MAGIC: [u8; 4] = *b"CTCR";
const VERSION_1: u16 = 1;
const VERSION_2: u16 = 2;
const FLAG_STD: u16 = 1;
const FLAG_GAUGE: u16 = 1 << 1;
const FLAG_GAUGE_STD: u16 = 1 << 2;
/// Bytes before the CRC: the header and seven f32 (version 1), nine
/// (version 2).
const PAYLOAD_V1: usize = 40;
const PAYLOAD: usize = 48;

impl CalibrationRecord {
    /// Encoded size of the version [`CalibrationRecord::encode`] writes, bytes.
    pub const SIZE: usize = PAYLOAD + 4;

    /// Encoded size of a version 1 record (earlier firmware), bytes.
    pub const SIZE_V1: usize = PAYLOAD_V1 + 4;

    /// The version [`CalibrationRecord::encode`] writes.
    pub const VERSION: u16 = VERSION_2;

    /// The generation a record written after `self` should carry.
    #[must_use]
    pub const fn next_generation(&self) -> u32 {
        self.generation.wrapping_add(1)
    }

    /// The bytes to store (version 2), CRC included.
    #[must_use]
    pub fn encode(&self) -> [u8; Self::SIZE] {
        let mut out = [0_u8; Self::SIZE];
        let flag = |present: bool, bit: u16| if present { bit } else { 0 };
        let flags = flag(self.c_r_std.is_some(), FLAG_STD)
            | flag(self.gauge_mm.is_some(), FLAG_GAUGE)
            | flag(self.gauge_std_mm.is_some(), FLAG_GAUGE_STD);
        let fields = [
            self.c_l,
            self.c_r,
            self.c_r_std.unwrap_or(0.0),
            self.k_l,
            self.k_r,
            self.tau_l_s,
            self.tau_r_s,
            self.gauge_mm.unwrap_or(0.0),
            self.gauge_std_mm.unwrap_or(0.0),
        ];
        let mut w = Writer {
            buf: &mut out,
            at: 0,
        };
        w.put(&MAGIC);
        w.put(&VERSION_2.to_le_bytes());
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

    /// A record from stored bytes (version 1 or 2, exactly its size),
    /// checked for length, magic, version, CRC and the default
    /// [`Plausibility`].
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
        if Self::encoded_len(bytes)? != bytes.len() {
            return Err(DecodeError::Length);
        }
        Self::decode_prefix_with(bytes, limits)
    }

    /// The record at the start of `bytes`, whatever follows it (a flash
    /// slot read whole: the record's version says how long it is, and the
    /// padding and erased bytes after it are not part of it), with the
    /// default [`Plausibility`].
    ///
    /// # Errors
    /// The first [`DecodeError`] found; [`DecodeError::Length`] when
    /// `bytes` is shorter than the record its header announces.
    pub fn decode_prefix(bytes: &[u8]) -> Result<Self, DecodeError> {
        Self::decode_prefix_with(bytes, &Plausibility::default())
    }

    /// As [`CalibrationRecord::decode_prefix`] with explicit plausibility
    /// ranges.
    ///
    /// # Errors
    /// The first [`DecodeError`] found.
    pub fn decode_prefix_with(bytes: &[u8], limits: &Plausibility) -> Result<Self, DecodeError> {
        let len = Self::encoded_len(bytes)?;
        let payload = len.saturating_sub(4);
        let Some(record) = bytes.get(..len) else {
            return Err(DecodeError::Length);
        };
        let mut r = Reader { buf: record, at: 6 };
        let flags = r.array::<2>().map(u16::from_le_bytes).unwrap_or(0);
        let generation = r.array::<4>().map(u32::from_le_bytes).unwrap_or(0);
        // Version 1 has no gauge fields: its last two stay NaN and unused.
        let mut f = [f32::NAN; 9];
        for v in f.iter_mut().take(payload.saturating_sub(12) / 4) {
            *v = r.array::<4>().map(f32::from_le_bytes).unwrap_or(f32::NAN);
        }
        let stored_crc = r.array::<4>().map(u32::from_le_bytes);
        if stored_crc != Some(crc32(record.get(..payload).unwrap_or(&[]))) {
            return Err(DecodeError::Crc);
        }
        let v2 = payload == PAYLOAD;
        let present = |bit: u16| v2 && flags & bit != 0;
        let [
            c_l,
            c_r,
            c_r_std,
            k_l,
            k_r,
            tau_l_s,
            tau_r_s,
            gauge_mm,
            gauge_std_mm,
        ] = f;
        let record = Self {
            generation,
            c_l,
            c_r,
            c_r_std: (flags & FLAG_STD != 0).then_some(c_r_std),
            k_l,
            k_r,
            tau_l_s,
            tau_r_s,
            gauge_mm: present(FLAG_GAUGE).then_some(gauge_mm),
            gauge_std_mm: present(FLAG_GAUGE_STD).then_some(gauge_std_mm),
        };
        record.check(limits)?;
        Ok(record)
    }

    /// The encoded size of the record whose header starts `bytes`: 44 bytes
    /// for version 1, [`CalibrationRecord::SIZE`] for version 2.
    ///
    /// # Errors
    /// [`DecodeError::Length`] when `bytes` is too short for the magic and
    /// version, [`DecodeError::Magic`] or [`DecodeError::Version`].
    pub fn encoded_len(bytes: &[u8]) -> Result<usize, DecodeError> {
        let mut r = Reader { buf: bytes, at: 0 };
        let (magic, version) = (r.array::<4>(), r.array::<2>().map(u16::from_le_bytes));
        match (magic, version) {
            (Some(m), _) if m != MAGIC => Err(DecodeError::Magic),
            (Some(_), Some(VERSION_1)) => Ok(Self::SIZE_V1),
            (Some(_), Some(VERSION_2)) => Ok(Self::SIZE),
            (Some(_), Some(_)) => Err(DecodeError::Version),
            _ => Err(DecodeError::Length),
        }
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
        if self.gauge_mm.is_some_and(|g| {
            !(g.is_finite() && g >= limits.gauge_min_mm && g <= limits.gauge_max_mm)
        }) {
            return Err(DecodeError::Implausible("gauge_mm"));
        }
        // A spread without a gauge, or as large as the gauge itself, is no
        // identification of it.
        if let Some(s) = self.gauge_std_mm
            && !self
                .gauge_mm
                .is_some_and(|g| s.is_finite() && s >= 0.0 && s <= g)
        {
            return Err(DecodeError::Implausible("gauge_std_mm"));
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

    /// The paper's robot as earlier firmware stored it: no gauge.
    const PAPER: CalibrationRecord = CalibrationRecord {
        generation: 7,
        c_l: 1.0,
        c_r: 1.003,
        c_r_std: Some(2.5e-4),
        k_l: 7.608e-3,
        k_r: 7.458e-3,
        tau_l_s: 0.1,
        tau_r_s: 0.1,
        gauge_mm: None,
        gauge_std_mm: None,
    };

    /// The same robot identified with the joint estimator: an effective
    /// gauge of 663.3 mm ± 1.2 mm.
    const JOINT: CalibrationRecord = CalibrationRecord {
        gauge_mm: Some(663.3),
        gauge_std_mm: Some(1.2),
        ..PAPER
    };

    /// Version 1 records written by the encoder before version 2 (its
    /// output, captured then; the first also by the hand-written CRC-32
    /// before the switch to `crc`).
    const GOLDEN_V1: [u8; 44] = [
        67, 84, 67, 82, 1, 0, 1, 0, 7, 0, 0, 0, 0, 0, 128, 63, 78, 98, 128, 63, 111, 18, 131, 57,
        136, 76, 249, 59, 61, 98, 244, 59, 205, 204, 204, 61, 205, 204, 204, 61, 89, 154, 216, 233,
    ];
    const GOLDEN_V1_NO_STD: [u8; 44] = [
        67, 84, 67, 82, 1, 0, 0, 0, 254, 255, 255, 255, 0, 0, 128, 63, 78, 98, 128, 63, 0, 0, 0, 0,
        136, 76, 249, 59, 61, 98, 244, 59, 205, 204, 204, 61, 205, 204, 204, 61, 124, 223, 36, 74,
    ];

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
    fn version_1_records_of_earlier_firmware_decode_without_a_gauge() {
        assert_eq!(CalibrationRecord::decode(&GOLDEN_V1), Ok(PAPER));
        let other = CalibrationRecord {
            c_r_std: None,
            generation: 0xFFFF_FFFE,
            ..PAPER
        };
        assert_eq!(CalibrationRecord::decode(&GOLDEN_V1_NO_STD), Ok(other));
        // Every bit of a version 1 record is still checked.
        for i in 0..GOLDEN_V1.len() * 8 {
            let mut b = GOLDEN_V1;
            b[i / 8] ^= 1 << (i % 8);
            assert!(CalibrationRecord::decode(&b).is_err(), "bit {i}");
        }
        // The gauge flags mean nothing in version 1 (it has no gauge fields).
        let mut flagged = GOLDEN_V1;
        flagged[6] |= (FLAG_GAUGE | FLAG_GAUGE_STD) as u8;
        let crc = bitwise_crc32(&flagged[..40]);
        flagged[40..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(CalibrationRecord::decode(&flagged), Ok(PAPER));
        let mut data = [0_u8; 257];
        for (i, b) in data.iter_mut().enumerate() {
            *b = (i as u8).wrapping_mul(37).wrapping_add(11);
        }
        for n in 0..data.len() {
            assert_eq!(crc32(&data[..n]), bitwise_crc32(&data[..n]), "{n} bytes");
        }
    }

    /// Version 2 built by hand from the version 1 bytes: version 2, the
    /// gauge flags, the two fields inserted before the CRC, the CRC over
    /// 48 bytes by the bitwise CRC-32.
    fn by_hand_v2(v1: &[u8; 44], flags: u16, gauge: f32, std: f32) -> [u8; 52] {
        let mut out = [0_u8; 52];
        out[..40].copy_from_slice(&v1[..40]);
        out[4] = 2;
        out[6..8].copy_from_slice(&(u16::from_le_bytes([v1[6], v1[7]]) | flags).to_le_bytes());
        out[40..44].copy_from_slice(&gauge.to_le_bytes());
        out[44..48].copy_from_slice(&std.to_le_bytes());
        let crc = bitwise_crc32(&out[..48]);
        out[48..].copy_from_slice(&crc.to_le_bytes());
        out
    }

    #[test]
    fn version_2_is_version_1_with_the_gauge_before_the_crc() {
        const GOLDEN_V2: [u8; 52] = [
            67, 84, 67, 82, 2, 0, 7, 0, 7, 0, 0, 0, 0, 0, 128, 63, 78, 98, 128, 63, 111, 18, 131,
            57, 136, 76, 249, 59, 61, 98, 244, 59, 205, 204, 204, 61, 205, 204, 204, 61, 51, 211,
            37, 68, 154, 153, 153, 63, 193, 194, 244, 236,
        ];
        let hand = by_hand_v2(&GOLDEN_V1, FLAG_GAUGE | FLAG_GAUGE_STD, 663.3, 1.2);
        assert_eq!(hand, GOLDEN_V2);
        assert_eq!(JOINT.encode(), GOLDEN_V2);
        assert_eq!(CalibrationRecord::decode(&GOLDEN_V2), Ok(JOINT));
        // Without a gauge, version 2 writes zeros with the flags clear.
        assert_eq!(PAPER.encode(), by_hand_v2(&GOLDEN_V1, 0, 0.0, 0.0));
        assert_eq!(CalibrationRecord::SIZE, 52);
        assert_eq!(CalibrationRecord::SIZE_V1, 44);
        assert_eq!(CalibrationRecord::VERSION, 2);
    }

    #[test]
    fn round_trip() {
        for r in [
            PAPER,
            JOINT,
            CalibrationRecord {
                c_r_std: None,
                ..JOINT
            },
            CalibrationRecord {
                gauge_std_mm: None,
                ..JOINT
            },
        ] {
            let bytes = r.encode();
            assert_eq!(CalibrationRecord::decode(&bytes), Ok(r));
            assert_eq!(&bytes[..4], b"CTCR");
            assert_eq!(u16::from_le_bytes([bytes[4], bytes[5]]), 2);
        }
    }

    #[test]
    fn every_single_bit_flip_is_detected() {
        for r in [PAPER, JOINT] {
            let bytes = r.encode();
            for i in 0..bytes.len() * 8 {
                let mut b = bytes;
                b[i / 8] ^= 1 << (i % 8);
                assert!(CalibrationRecord::decode(&b).is_err(), "bit {i}");
                assert!(CalibrationRecord::decode_prefix(&b).is_err(), "bit {i}");
            }
        }
    }

    /// What earlier firmware did with the bytes of a slot: 44 bytes,
    /// magic, CRC-32 of bytes 0..40 at 40, version 1 (this crate's decoder
    /// before version 2, without the field checks).
    fn version_1_reader(slot: &[u8]) -> Result<(), DecodeError> {
        let bytes = slot.get(..44).ok_or(DecodeError::Length)?;
        if bytes[..4] != MAGIC {
            return Err(DecodeError::Magic);
        }
        let crc = u32::from_le_bytes([bytes[40], bytes[41], bytes[42], bytes[43]]);
        if crc != bitwise_crc32(&bytes[..40]) {
            return Err(DecodeError::Crc);
        }
        if u16::from_le_bytes([bytes[4], bytes[5]]) != 1 {
            return Err(DecodeError::Version);
        }
        Ok(())
    }

    #[test]
    fn a_version_1_reader_refuses_version_2() {
        assert_eq!(version_1_reader(&GOLDEN_V1), Ok(()));
        for r in [PAPER, JOINT] {
            // Its CRC field holds `gauge_mm`: a mismatch.
            assert_eq!(version_1_reader(&r.encode()), Err(DecodeError::Crc));
        }
        // Had the CRC matched, the version would still be refused.
        let mut lucky = GOLDEN_V1;
        lucky[4] = 2;
        let crc = bitwise_crc32(&lucky[..40]);
        lucky[40..].copy_from_slice(&crc.to_le_bytes());
        assert_eq!(version_1_reader(&lucky), Err(DecodeError::Version));
    }

    #[test]
    fn framing_errors() {
        let bytes = JOINT.encode();
        assert_eq!(
            CalibrationRecord::decode(&bytes[..51]),
            Err(DecodeError::Length)
        );
        assert_eq!(
            CalibrationRecord::decode(&GOLDEN_V1[..43]),
            Err(DecodeError::Length)
        );
        assert_eq!(
            CalibrationRecord::decode(&bytes[..5]),
            Err(DecodeError::Length)
        );
        assert_eq!(
            CalibrationRecord::decode(&[0xFF; 52]),
            Err(DecodeError::Magic)
        );
        // Exactly the version's size, unless read as a prefix.
        let mut long = [0xFF_u8; 64];
        long[..52].copy_from_slice(&bytes);
        assert_eq!(CalibrationRecord::decode(&long), Err(DecodeError::Length));
        assert_eq!(CalibrationRecord::decode_prefix(&long), Ok(JOINT));
        long[..44].copy_from_slice(&GOLDEN_V1);
        assert_eq!(CalibrationRecord::decode_prefix(&long), Ok(PAPER));
        assert_eq!(
            CalibrationRecord::decode_prefix(&long[..43]),
            Err(DecodeError::Length)
        );
        // A version this code does not know, whatever its length.
        for v in [0_u16, 3, 0xFFFF] {
            let mut unknown = bytes;
            unknown[4..6].copy_from_slice(&v.to_le_bytes());
            let crc = crc32(&unknown[..48]);
            unknown[48..].copy_from_slice(&crc.to_le_bytes());
            assert_eq!(
                CalibrationRecord::decode(&unknown),
                Err(DecodeError::Version)
            );
            assert_eq!(
                CalibrationRecord::encoded_len(&unknown),
                Err(DecodeError::Version)
            );
        }
    }

    #[test]
    fn gauge_fields_are_checked() {
        let limits = Plausibility::default().with_nominal_gauge(600.0);
        assert_eq!((limits.gauge_min_mm, limits.gauge_max_mm), (300.0, 1800.0));
        assert_eq!(JOINT.check(&limits), Ok(()));
        for g in [f32::NAN, f32::INFINITY, -663.3, 0.0, 299.0, 1801.0] {
            let r = CalibrationRecord {
                gauge_mm: Some(g),
                gauge_std_mm: None,
                ..JOINT
            };
            assert_eq!(
                r.check(&limits),
                Err(DecodeError::Implausible("gauge_mm")),
                "{g}"
            );
        }
        for s in [f32::NAN, f32::INFINITY, -0.1, 663.4] {
            let r = CalibrationRecord {
                gauge_std_mm: Some(s),
                ..JOINT
            };
            assert_eq!(
                r.check(&limits),
                Err(DecodeError::Implausible("gauge_std_mm")),
                "{s}"
            );
        }
        let orphan = CalibrationRecord {
            gauge_mm: None,
            ..JOINT
        };
        assert_eq!(
            orphan.check(&limits),
            Err(DecodeError::Implausible("gauge_std_mm"))
        );
        // A nominal gauge that is not a gauge refuses every record with one,
        // and none without.
        let broken = Plausibility::default().with_nominal_gauge(f32::NAN);
        assert_eq!(
            JOINT.check(&broken),
            Err(DecodeError::Implausible("gauge_mm"))
        );
        assert_eq!(PAPER.check(&broken), Ok(()));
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
