//! Any `embedded-storage` NOR flash as the medium of the calibration store:
//! [`NorFlashMedium`] implements the hal's [`Flash`] for every
//! [`NorFlash`], so [`TwoSlotStore`](crate::TwoSlotStore) runs on the flash
//! driver a board already has (a microcontroller's internal flash HAL, a
//! SPI NOR driver).
//!
//! | hal [`Flash`] | `embedded-storage` |
//! |---|---|
//! | `page_size` | `ERASE_SIZE` |
//! | `page_count` | `capacity() / ERASE_SIZE` |
//! | `word_size` | `WRITE_SIZE` |
//! | `erase_page(p)` | `erase(p·ERASE_SIZE, (p + 1)·ERASE_SIZE)` |
//! | `program(offset, data)` | `write(offset, data)` |
//! | `read(offset, buf)` | `read`, through a small aligned buffer when `READ_SIZE > 1` |
//!
//! The store's power-cut safety rests on the medium's semantics (see
//! `crosstrack_hal::flash`): programming only clears bits, and a word is
//! programmed once per erase. `NorFlash` promises the first; the store
//! keeps the second. Geometries the hal cannot express are refused at
//! [`NorFlashMedium::new`]: a capacity that is not a whole number of erase
//! pages, a write size that does not divide the page, a read size above
//! [`MAX_READ_SIZE`].
//!
//! ```
//! use crosstrack_storage::nor_flash::NorFlashMedium;
//! # use embedded_storage::nor_flash::{ErrorType, NorFlash, NorFlashErrorKind, ReadNorFlash};
//! # struct Chip([u8; 1024]);
//! # impl ErrorType for Chip { type Error = NorFlashErrorKind; }
//! # impl ReadNorFlash for Chip {
//! #     const READ_SIZE: usize = 1;
//! #     fn read(&mut self, o: u32, b: &mut [u8]) -> Result<(), Self::Error> { b.copy_from_slice(&self.0[o as usize..o as usize + b.len()]); Ok(()) }
//! #     fn capacity(&self) -> usize { 1024 }
//! # }
//! # impl NorFlash for Chip {
//! #     const WRITE_SIZE: usize = 4;
//! #     const ERASE_SIZE: usize = 256;
//! #     fn erase(&mut self, f: u32, t: u32) -> Result<(), Self::Error> { self.0[f as usize..t as usize].fill(0xFF); Ok(()) }
//! #     fn write(&mut self, o: u32, b: &[u8]) -> Result<(), Self::Error> { for (d, s) in self.0[o as usize..].iter_mut().zip(b) { *d &= s; } Ok(()) }
//! # }
//! use crosstrack_hal::flash::Flash;
//! let medium = NorFlashMedium::new(Chip([0xFF; 1024]))?;
//! assert_eq!((medium.page_size(), medium.page_count(), medium.word_size()), (256, 4, 4));
//! # Ok::<(), crosstrack_storage::nor_flash::NorFlashMediumError<NorFlashErrorKind>>(())
//! ```

use crosstrack_hal::flash::{self, ErrorKind, Flash};
use embedded_storage::nor_flash::{NorFlash, NorFlashError, NorFlashErrorKind};

/// The largest `READ_SIZE` [`NorFlashMedium`] supports, bytes (its aligned
/// read buffer lives on the stack).
pub const MAX_READ_SIZE: usize = 64;

/// What went wrong: the adapter's own checks, or the driver's error.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum NorFlashMediumError<E> {
    /// The geometry cannot be a hal [`Flash`] (see the module docs).
    Geometry(&'static str),
    /// Outside the medium.
    OutOfBounds,
    /// A program offset or length that is not a whole number of words.
    Misaligned,
    /// The driver's error.
    Device(E),
}

impl<E: NorFlashError> flash::Error for NorFlashMediumError<E> {
    fn kind(&self) -> ErrorKind {
        match self {
            Self::Geometry(_) => ErrorKind::Other,
            Self::OutOfBounds => ErrorKind::OutOfBounds,
            Self::Misaligned => ErrorKind::Misaligned,
            Self::Device(e) => match e.kind() {
                NorFlashErrorKind::NotAligned => ErrorKind::Misaligned,
                NorFlashErrorKind::OutOfBounds => ErrorKind::OutOfBounds,
                _ => ErrorKind::Device,
            },
        }
    }
}

/// A [`NorFlash`] as a hal [`Flash`]; it owns the driver and gives it back
/// with [`NorFlashMedium::release`].
#[derive(Debug)]
pub struct NorFlashMedium<F> {
    flash: F,
    pages: usize,
}

impl<F: NorFlash> NorFlashMedium<F> {
    /// Wraps `flash`.
    ///
    /// # Errors
    /// [`NorFlashMediumError::Geometry`] for a geometry the hal cannot
    /// express (the driver is dropped with the error: check the geometry
    /// first if it must be kept).
    pub fn new(flash: F) -> Result<Self, NorFlashMediumError<F::Error>> {
        let (erase, write, read) = (F::ERASE_SIZE, F::WRITE_SIZE, F::READ_SIZE);
        if erase == 0 || write == 0 || read == 0 {
            return Err(NorFlashMediumError::Geometry(
                "zero erase, write or read size",
            ));
        }
        if !erase.is_multiple_of(write) {
            return Err(NorFlashMediumError::Geometry(
                "WRITE_SIZE does not divide ERASE_SIZE",
            ));
        }
        if read > MAX_READ_SIZE {
            return Err(NorFlashMediumError::Geometry(
                "READ_SIZE above MAX_READ_SIZE",
            ));
        }
        let capacity = flash.capacity();
        if !capacity.is_multiple_of(erase) || u32::try_from(capacity).is_err() {
            return Err(NorFlashMediumError::Geometry(
                "capacity not a whole number of pages below 4 GiB",
            ));
        }
        Ok(Self {
            pages: capacity.checked_div(erase).unwrap_or(0),
            flash,
        })
    }

    /// The driver back.
    pub fn release(self) -> F {
        self.flash
    }

    fn offset(&self, offset: usize, len: usize) -> Result<u32, NorFlashMediumError<F::Error>> {
        let end = offset
            .checked_add(len)
            .ok_or(NorFlashMediumError::OutOfBounds)?;
        if end > self.capacity() {
            return Err(NorFlashMediumError::OutOfBounds);
        }
        u32::try_from(offset).map_err(|_| NorFlashMediumError::OutOfBounds)
    }
}

impl<F: NorFlash> flash::ErrorType for NorFlashMedium<F> {
    type Error = NorFlashMediumError<F::Error>;
}

impl<F: NorFlash> Flash for NorFlashMedium<F> {
    fn page_size(&self) -> usize {
        F::ERASE_SIZE
    }

    fn page_count(&self) -> usize {
        self.pages
    }

    fn word_size(&self) -> usize {
        F::WRITE_SIZE
    }

    fn erase_page(&mut self, page: usize) -> Result<(), Self::Error> {
        if page >= self.pages {
            return Err(NorFlashMediumError::OutOfBounds);
        }
        let from = page
            .checked_mul(F::ERASE_SIZE)
            .ok_or(NorFlashMediumError::OutOfBounds)?;
        let start = self.offset(from, F::ERASE_SIZE)?;
        let end = u32::try_from(from.saturating_add(F::ERASE_SIZE))
            .map_err(|_| NorFlashMediumError::OutOfBounds)?;
        self.flash
            .erase(start, end)
            .map_err(NorFlashMediumError::Device)
    }

    fn program(&mut self, offset: usize, data: &[u8]) -> Result<(), Self::Error> {
        if !offset.is_multiple_of(F::WRITE_SIZE) || !data.len().is_multiple_of(F::WRITE_SIZE) {
            return Err(NorFlashMediumError::Misaligned);
        }
        let at = self.offset(offset, data.len())?;
        self.flash
            .write(at, data)
            .map_err(NorFlashMediumError::Device)
    }

    fn read(&mut self, offset: usize, buf: &mut [u8]) -> Result<(), Self::Error> {
        self.offset(offset, buf.len())?;
        let r = F::READ_SIZE;
        if r == 1 {
            let at = u32::try_from(offset).map_err(|_| NorFlashMediumError::OutOfBounds)?;
            return self
                .flash
                .read(at, buf)
                .map_err(NorFlashMediumError::Device);
        }
        // Aligned blocks of READ_SIZE through a stack buffer.
        let mut block = [0_u8; MAX_READ_SIZE];
        let mut done = 0;
        while done < buf.len() {
            let pos = offset.saturating_add(done);
            let skip = pos.checked_rem(r).unwrap_or(0);
            let start = pos.saturating_sub(skip);
            let at = u32::try_from(start).map_err(|_| NorFlashMediumError::OutOfBounds)?;
            let tmp = block.get_mut(..r).ok_or(NorFlashMediumError::OutOfBounds)?;
            self.flash
                .read(at, tmp)
                .map_err(NorFlashMediumError::Device)?;
            let n = r.saturating_sub(skip).min(buf.len().saturating_sub(done));
            let src = tmp
                .get(skip..skip.saturating_add(n))
                .ok_or(NorFlashMediumError::OutOfBounds)?;
            buf.get_mut(done..done.saturating_add(n))
                .ok_or(NorFlashMediumError::OutOfBounds)?
                .copy_from_slice(src);
            done = done.saturating_add(n.max(1));
        }
        Ok(())
    }
}
