//! The two-slot calibration store (see the crate documentation for the
//! scheme, the layout and the power-cut argument).

use crosstrack_core::time::{Duration, Instant};
use crosstrack_hal::calibration::{
    self, CalibrationRecord, CalibrationStore, DecodeError, Plausibility, generation_newer,
};
use crosstrack_hal::flash::{self, Flash};

/// Largest program word the store supports, bytes.
pub const MAX_WORD_SIZE: usize = 64;

/// Room for the record padded to whole words (at most 64 bytes for words of
/// up to [`MAX_WORD_SIZE`] bytes).
const BUF: usize = 128;

/// How a [`TwoSlotStore`] uses its medium.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    /// First page of slot A; slot B follows it (page index).
    pub first_page: usize,
    /// Pages per slot (at least 1; the slot must hold the record padded to
    /// whole words).
    pub pages_per_slot: usize,
    /// The ranges a loaded or stored record must fall in.
    pub plausibility: Plausibility,
    /// Shortest time between two writes (erase + program) of the medium.
    /// The window starts at construction ("boot") and at every write; see
    /// [`TwoSlotStore::store_at`].
    pub min_interval: Duration,
    /// A record whose `C_R` is within this of the stored one's (absolute,
    /// dimensionless), and whose other gains are within
    /// [`Config::gain_tolerance`], is not written again.
    pub c_r_tolerance: f32,
    /// Relative tolerance (fraction) on `C_L`, `K_L`, `K_R`, `τ_L`, `τ_R`
    /// for the "unchanged" test.
    pub gain_tolerance: f32,
    /// Relative tolerance (fraction) on the identified gauge for the
    /// "unchanged" test; a record with a gauge and one without always
    /// differ.
    pub gauge_tolerance: f32,
}

impl Config {
    /// The default [`Config::min_interval`]: 4 h. With 2 slots, a flash of
    /// 10 000 erase cycles and a robot powered 8 h a day for 10 years
    /// (29 200 h), at most 29 200 h / 4 h = 7 300 writes, so at most 3 650
    /// erases of any page: within half the budget (5 000). See the crate
    /// documentation for the arithmetic.
    pub const DEFAULT_MIN_INTERVAL: Duration = Duration::from_secs(4 * 3_600);
}

impl Default for Config {
    /// Slots at pages 0 and 1, default plausibility (give it the robot's
    /// nominal gauge with [`Plausibility::with_nominal_gauge`] to bound the
    /// identified gauge to 0.5–3 times it), 4 h between writes, `C_R`
    /// tolerance 1e-3, gain tolerance 1e-3 (0.1 %), gauge tolerance 5e-3
    /// (0.5 %). The `C_R` and gauge tolerances are about twice the spread
    /// at which the supervisor calls an identification converged (5e-4 and
    /// 0.2 %): a re-identification of the same robot is "unchanged".
    fn default() -> Self {
        Self {
            first_page: 0,
            pages_per_slot: 1,
            plausibility: Plausibility::default(),
            min_interval: Self::DEFAULT_MIN_INTERVAL,
            c_r_tolerance: 1e-3,
            gain_tolerance: 1e-3,
            gauge_tolerance: 5e-3,
        }
    }
}

/// Why a [`Config`] does not fit the medium.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum ConfigError {
    /// The medium's geometry is unusable: a zero page or word size, a page
    /// that is not whole words, or words larger than [`MAX_WORD_SIZE`].
    Geometry,
    /// The two slots do not fit in the medium's pages.
    OutOfBounds,
    /// A slot is smaller than the record padded to whole words (or has no
    /// pages).
    SlotTooSmall,
    /// A tolerance is negative or not finite.
    Tolerance,
}

impl core::fmt::Display for ConfigError {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(match self {
            Self::Geometry => "flash geometry unusable for the calibration store",
            Self::OutOfBounds => "calibration slots do not fit in the flash",
            Self::SlotTooSmall => "calibration slot smaller than the record",
            Self::Tolerance => "calibration tolerance negative or not finite",
        })
    }
}

impl core::error::Error for ConfigError {}

/// A [`TwoSlotStore::new`] that failed: the flash is given back.
#[derive(Debug)]
pub struct Rejected<F> {
    /// The flash, unchanged.
    pub flash: F,
    /// What is wrong.
    pub error: ConfigError,
}

/// One of the two slots.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Slot {
    /// The slot at [`Config::first_page`].
    A,
    /// The slot right after slot A.
    B,
}

impl Slot {
    /// 0 for A, 1 for B.
    #[must_use]
    pub const fn index(self) -> usize {
        match self {
            Self::A => 0,
            Self::B => 1,
        }
    }

    /// The other slot.
    #[must_use]
    pub const fn other(self) -> Self {
        match self {
            Self::A => Self::B,
            Self::B => Self::A,
        }
    }
}

/// A valid record and the slot it was found in.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Stored {
    /// Where it is.
    pub slot: Slot,
    /// What it is.
    pub record: CalibrationRecord,
}

/// What a successful [`TwoSlotStore::store_at`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum StoreOutcome {
    /// The record was written, with `generation`, to `slot`, and verified.
    Written {
        /// The slot written.
        slot: Slot,
        /// The generation the store gave the record.
        generation: u32,
    },
    /// The newest stored record already holds this calibration (within the
    /// tolerances): nothing was erased or programmed.
    Unchanged {
        /// The slot of the newest record.
        slot: Slot,
        /// Its generation.
        generation: u32,
    },
}

impl StoreOutcome {
    /// `true` when the medium was written (worn).
    #[must_use]
    pub const fn wrote(&self) -> bool {
        matches!(self, Self::Written { .. })
    }

    /// The generation of the newest record after the store.
    #[must_use]
    pub const fn generation(&self) -> u32 {
        match *self {
            Self::Written { generation, .. } | Self::Unchanged { generation, .. } => generation,
        }
    }
}

/// Why a store or load failed.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum StoreError<E> {
    /// The flash failed (kind `Device`, or `Other` for bounds or alignment
    /// errors, which mean a wrong driver).
    Flash(E),
    /// Rate-limited: the medium was written (or the store constructed) less
    /// than [`Config::min_interval`] ago; a store is accepted from
    /// `ready_at` on. Kind `Busy`.
    Busy {
        /// The first instant at which a store will be accepted.
        ready_at: Instant,
    },
    /// The record read back differed from the one programmed (a worn
    /// cell); the slot was erased again and the previous record, in the
    /// other slot, is intact. Kind `WriteFailed`.
    Verify {
        /// The slot that failed.
        slot: Slot,
    },
    /// The record to store fails the plausibility check (it would never
    /// load); nothing was written. Kind `Other`.
    Implausible(DecodeError),
}

impl<E: flash::Error> calibration::Error for StoreError<E> {
    fn kind(&self) -> calibration::ErrorKind {
        match self {
            Self::Flash(e) => match e.kind() {
                flash::ErrorKind::Device => calibration::ErrorKind::Device,
                _ => calibration::ErrorKind::Other,
            },
            Self::Busy { .. } => calibration::ErrorKind::Busy,
            Self::Verify { .. } => calibration::ErrorKind::WriteFailed,
            Self::Implausible(_) => calibration::ErrorKind::Other,
        }
    }
}

impl<E: core::fmt::Debug> core::fmt::Display for StoreError<E> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            Self::Flash(e) => write!(f, "calibration flash error: {e:?}"),
            Self::Busy { ready_at } => write!(f, "calibration store rate-limited until {ready_at}"),
            Self::Verify { slot } => write!(f, "calibration slot {slot:?} did not verify"),
            Self::Implausible(e) => write!(f, "calibration not stored: {e}"),
        }
    }
}

impl<E: core::fmt::Debug> core::error::Error for StoreError<E> {}

/// What the store knows of the medium without reading it.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Known {
    /// Not read since construction, or since a failed operation.
    Unknown,
    /// The newest valid record, as of the last scan or write.
    Newest(Option<Stored>),
}

/// A power-safe [`CalibrationStore`] on a [`Flash`]: two slots written
/// alternately, CRC-checked, verified, rate-limited.
///
/// **Generations are assigned by the store**: a record is written with the
/// generation after the newest valid one on the medium, and the caller's
/// `generation` is kept only when the medium holds no valid record. So the
/// two slots never hold the same generation (see the crate documentation).
#[derive(Debug)]
pub struct TwoSlotStore<F: Flash> {
    flash: F,
    config: Config,
    slot_offsets: [usize; 2],
    slot_pages: [usize; 2],
    padded: usize,
    known: Known,
    /// The rate-limit window starts here: construction, then each write.
    window_start: Instant,
    /// A write was attempted since construction.
    wrote_since_boot: bool,
    /// The time [`CalibrationStore::store`] uses.
    now: Instant,
}

impl<F: Flash> TwoSlotStore<F> {
    /// A store on `flash` laid out by `config`, constructed ("booted") at
    /// `now`: the first rate-limit window starts there. Reads nothing.
    ///
    /// # Errors
    /// [`Rejected`] (with the flash) when `config` does not fit the medium.
    pub fn new(flash: F, config: Config, now: Instant) -> Result<Self, Rejected<F>> {
        match Self::layout(&flash, &config) {
            Ok((slot_offsets, slot_pages, padded)) => Ok(Self {
                flash,
                config,
                slot_offsets,
                slot_pages,
                padded,
                known: Known::Unknown,
                window_start: now,
                wrote_since_boot: false,
                now,
            }),
            Err(error) => Err(Rejected { flash, error }),
        }
    }

    fn layout(flash: &F, config: &Config) -> Result<([usize; 2], [usize; 2], usize), ConfigError> {
        let (page, word) = (flash.page_size(), flash.word_size());
        if page == 0 || word == 0 || word > MAX_WORD_SIZE || !page.is_multiple_of(word) {
            return Err(ConfigError::Geometry);
        }
        let tolerance_ok = |t: f32| t.is_finite() && t >= 0.0;
        if !(tolerance_ok(config.c_r_tolerance)
            && tolerance_ok(config.gain_tolerance)
            && tolerance_ok(config.gauge_tolerance))
        {
            return Err(ConfigError::Tolerance);
        }
        let padded = CalibrationRecord::SIZE
            .div_ceil(word)
            .checked_mul(word)
            .filter(|&p| p <= BUF)
            .ok_or(ConfigError::Geometry)?;
        let slot_bytes = config.pages_per_slot.checked_mul(page);
        if config.pages_per_slot == 0 || slot_bytes.is_none_or(|b| b < padded) {
            return Err(ConfigError::SlotTooSmall);
        }
        let first_b = config.first_page.checked_add(config.pages_per_slot);
        let end = first_b.and_then(|b| b.checked_add(config.pages_per_slot));
        match (first_b, end) {
            (Some(first_b), Some(end)) if end <= flash.page_count() => {
                let offset = |p: usize| p.checked_mul(page).ok_or(ConfigError::OutOfBounds);
                Ok((
                    [offset(config.first_page)?, offset(first_b)?],
                    [config.first_page, first_b],
                    padded,
                ))
            }
            _ => Err(ConfigError::OutOfBounds),
        }
    }

    /// The configuration.
    #[must_use]
    pub const fn config(&self) -> &Config {
        &self.config
    }

    /// The flash, to inspect it.
    #[must_use]
    pub const fn flash(&self) -> &F {
        &self.flash
    }

    /// The flash, to change it behind the store's back (fault injection);
    /// the store forgets what it knew of the medium and reads it again.
    pub const fn flash_mut(&mut self) -> &mut F {
        self.known = Known::Unknown;
        &mut self.flash
    }

    /// Gives the flash back.
    pub fn release(self) -> F {
        self.flash
    }

    /// Byte offset of `slot` on the medium.
    #[must_use]
    pub const fn slot_offset(&self, slot: Slot) -> usize {
        let [a, b] = self.slot_offsets;
        match slot {
            Slot::A => a,
            Slot::B => b,
        }
    }

    /// First page of `slot`.
    const fn slot_page(&self, slot: Slot) -> usize {
        let [a, b] = self.slot_pages;
        match slot {
            Slot::A => a,
            Slot::B => b,
        }
    }

    /// Bytes programmed per store: [`CalibrationRecord::SIZE`] padded with
    /// `0xFF` to whole words.
    #[must_use]
    pub const fn programmed_len(&self) -> usize {
        self.padded
    }

    /// Sets the time [`CalibrationStore::store`] (which has no time
    /// argument) uses for the rate limit. Call it every tick, or use
    /// [`TwoSlotStore::store_at`].
    pub const fn set_time(&mut self, now: Instant) {
        self.now = now;
    }

    /// Decodes one slot (magic, version, CRC, plausibility with
    /// [`Config::plausibility`]): the record at the slot's start, of either
    /// version (a version 1 record of earlier firmware is followed by its
    /// padding and erased bytes, which are not part of it).
    ///
    /// # Errors
    /// [`StoreError::Flash`] when the medium cannot be read.
    pub fn decode_slot(
        &mut self,
        slot: Slot,
    ) -> Result<Result<CalibrationRecord, DecodeError>, StoreError<F::Error>> {
        let mut bytes = [0_u8; CalibrationRecord::SIZE];
        self.flash
            .read(self.slot_offset(slot), &mut bytes)
            .map_err(StoreError::Flash)?;
        Ok(CalibrationRecord::decode_prefix_with(
            &bytes,
            &self.config.plausibility,
        ))
    }

    /// Reads both slots and returns the newest valid record, by
    /// [`generation_newer`] (slot A on a tie, which only a foreign image
    /// can hold), or `None` when neither slot is valid ("uncalibrated").
    ///
    /// # Errors
    /// [`StoreError::Flash`] when the medium cannot be read.
    pub fn newest(&mut self) -> Result<Option<Stored>, StoreError<F::Error>> {
        self.known = Known::Unknown;
        let a = self.decode_slot(Slot::A)?.ok();
        let b = self.decode_slot(Slot::B)?.ok();
        let newest = match (a, b) {
            (Some(a), Some(b)) if generation_newer(b.generation, a.generation) => Some(Stored {
                slot: Slot::B,
                record: b,
            }),
            (Some(record), _) => Some(Stored {
                slot: Slot::A,
                record,
            }),
            (None, Some(record)) => Some(Stored {
                slot: Slot::B,
                record,
            }),
            (None, None) => None,
        };
        self.known = Known::Newest(newest);
        Ok(newest)
    }

    /// `true` when `a` and `b` hold the same calibration within the
    /// tolerances (generation, `c_r_std` and `gauge_std_mm` are not
    /// compared; a record with a gauge differs from one without, so a
    /// version 1 calibration is rewritten once its gauge is identified).
    #[must_use]
    pub fn same_calibration(&self, a: &CalibrationRecord, b: &CalibrationRecord) -> bool {
        let within =
            |x: f32, y: f32, tolerance: f32| (x - y).abs() <= tolerance * x.abs().max(y.abs());
        let rel = |x: f32, y: f32| within(x, y, self.config.gain_tolerance);
        let gauge = match (a.gauge_mm, b.gauge_mm) {
            (Some(x), Some(y)) => within(x, y, self.config.gauge_tolerance),
            (None, None) => true,
            _ => false,
        };
        (a.c_r - b.c_r).abs() <= self.config.c_r_tolerance
            && rel(a.c_l, b.c_l)
            && rel(a.k_l, b.k_l)
            && rel(a.k_r, b.k_r)
            && rel(a.tau_l_s, b.tau_l_s)
            && rel(a.tau_r_s, b.tau_r_s)
            && gauge
    }

    /// Stores `record` at time `now`:
    ///
    /// 1. an implausible record is refused ([`StoreError::Implausible`]);
    /// 2. when the newest stored record holds the same calibration
    ///    ([`TwoSlotStore::same_calibration`]; confirmed by reading both
    ///    slots again), nothing is written and the result is
    ///    [`StoreOutcome::Unchanged`], inside the rate-limit window too;
    /// 3. when less than [`Config::min_interval`] has passed since the last
    ///    write or, before any write, since construction, the store is
    ///    refused with [`StoreError::Busy`] — except the first write after
    ///    construction on a medium without a valid record, so that a first
    ///    calibration is never lost to the limit (a clock that went
    ///    backwards counts as no time passed);
    /// 4. otherwise the slot **not** holding the newest valid record (slot
    ///    A when there is none) is erased, the record is programmed with
    ///    the next generation (see [`TwoSlotStore`]), padded with `0xFF` to
    ///    whole words, and read back. A mismatch erases that slot again and
    ///    gives [`StoreError::Verify`]; the other slot is never touched.
    ///
    /// Each write attempt, failed or not, starts a new rate-limit window.
    ///
    /// # Errors
    /// [`StoreError`]: `Implausible`, `Busy`, `Verify`, or `Flash`.
    pub fn store_at(
        &mut self,
        now: Instant,
        record: &CalibrationRecord,
    ) -> Result<StoreOutcome, StoreError<F::Error>> {
        self.now = now;
        record
            .check(&self.config.plausibility)
            .map_err(StoreError::Implausible)?;
        let mut newest = match self.known {
            Known::Newest(n) => n,
            Known::Unknown => self.newest()?,
        };
        if newest.is_some_and(|n| self.same_calibration(&n.record, record)) {
            // Confirm on the medium before skipping: what the store knew may
            // predate a bit flip.
            newest = self.newest()?;
            if let Some(n) = newest
                && self.same_calibration(&n.record, record)
            {
                return Ok(StoreOutcome::Unchanged {
                    slot: n.slot,
                    generation: n.record.generation,
                });
            }
        }
        let first_calibration = newest.is_none() && !self.wrote_since_boot;
        if !first_calibration
            && now.saturating_duration_since(self.window_start) < self.config.min_interval
        {
            return Err(StoreError::Busy {
                ready_at: self.window_start.saturating_add(self.config.min_interval),
            });
        }
        let (slot, generation) = match newest {
            Some(n) => (n.slot.other(), n.record.next_generation()),
            None => (Slot::A, record.generation),
        };
        let record = CalibrationRecord {
            generation,
            ..*record
        };
        self.window_start = now;
        self.wrote_since_boot = true;
        self.known = Known::Unknown;
        self.write_slot(slot, &record)?;
        self.known = Known::Newest(Some(Stored { slot, record }));
        Ok(StoreOutcome::Written { slot, generation })
    }

    fn erase_slot(&mut self, slot: Slot) -> Result<(), F::Error> {
        let first = self.slot_page(slot);
        for page in first..first.saturating_add(self.config.pages_per_slot) {
            self.flash.erase_page(page)?;
        }
        Ok(())
    }

    fn write_slot(
        &mut self,
        slot: Slot,
        record: &CalibrationRecord,
    ) -> Result<(), StoreError<F::Error>> {
        let mut image = [0xFF_u8; BUF];
        if let Some(head) = image.get_mut(..CalibrationRecord::SIZE) {
            head.copy_from_slice(&record.encode());
        }
        let image = image.get(..self.padded).unwrap_or(&[]);
        let offset = self.slot_offset(slot);
        self.erase_slot(slot).map_err(StoreError::Flash)?;
        self.flash
            .program(offset, image)
            .map_err(StoreError::Flash)?;
        let mut back = [0_u8; BUF];
        let back = back.get_mut(..self.padded).unwrap_or(&mut []);
        self.flash.read(offset, back).map_err(StoreError::Flash)?;
        if back != image {
            // The slot holds neither the old record nor the new one; erase
            // it so that no CRC coincidence can ever load it. Its result
            // does not change the answer.
            let _ = self.erase_slot(slot);
            return Err(StoreError::Verify { slot });
        }
        Ok(())
    }
}

impl<F: Flash> calibration::ErrorType for TwoSlotStore<F> {
    type Error = StoreError<F::Error>;
}

impl<F: Flash> CalibrationStore for TwoSlotStore<F> {
    /// [`TwoSlotStore::newest`]'s record.
    fn load(&mut self) -> Result<Option<CalibrationRecord>, Self::Error> {
        Ok(self.newest()?.map(|s| s.record))
    }

    /// [`TwoSlotStore::store_at`] at the time last given to
    /// [`TwoSlotStore::set_time`] (or to `new` or `store_at`); an unchanged
    /// calibration is `Ok`. The store assigns the generation.
    fn store(&mut self, record: &CalibrationRecord) -> Result<(), Self::Error> {
        self.store_at(self.now, record).map(|_| ())
    }
}
