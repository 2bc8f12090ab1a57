//! The two-slot store on an `embedded-storage` NOR flash through
//! `NorFlashMedium`: what is stored is loaded back, on a driver whose read
//! size is larger than a byte, and the adapter refuses what the hal's
//! medium contract refuses.

mod common;

use common::rec;
use crosstrack_core::time::Instant;
use crosstrack_hal::calibration::CalibrationStore;
use crosstrack_hal::flash::{Error as _, ErrorKind, Flash};
use crosstrack_storage::nor_flash::{NorFlashMedium, NorFlashMediumError};
use crosstrack_storage::{Config, TwoSlotStore};
use embedded_storage::nor_flash::{ErrorType, NorFlash, NorFlashErrorKind, ReadNorFlash};

/// A RAM NOR flash: 4 pages of 512 bytes, 8-byte writes that only clear
/// bits, 4-byte aligned reads (as some parts demand).
#[derive(Debug)]
struct RamNor {
    bytes: [u8; 2048],
    erases: u32,
}

impl ErrorType for RamNor {
    type Error = NorFlashErrorKind;
}

impl ReadNorFlash for RamNor {
    const READ_SIZE: usize = 4;
    fn read(&mut self, offset: u32, bytes: &mut [u8]) -> Result<(), Self::Error> {
        let o = offset as usize;
        if !o.is_multiple_of(4) || !bytes.len().is_multiple_of(4) {
            return Err(NorFlashErrorKind::NotAligned);
        }
        let src = self
            .bytes
            .get(o..o + bytes.len())
            .ok_or(NorFlashErrorKind::OutOfBounds)?;
        bytes.copy_from_slice(src);
        Ok(())
    }
    fn capacity(&self) -> usize {
        self.bytes.len()
    }
}

impl NorFlash for RamNor {
    const WRITE_SIZE: usize = 8;
    const ERASE_SIZE: usize = 512;
    fn erase(&mut self, from: u32, to: u32) -> Result<(), Self::Error> {
        let (f, t) = (from as usize, to as usize);
        if !f.is_multiple_of(512) || !t.is_multiple_of(512) {
            return Err(NorFlashErrorKind::NotAligned);
        }
        self.bytes
            .get_mut(f..t)
            .ok_or(NorFlashErrorKind::OutOfBounds)?
            .fill(0xFF);
        self.erases += 1;
        Ok(())
    }
    fn write(&mut self, offset: u32, bytes: &[u8]) -> Result<(), Self::Error> {
        let o = offset as usize;
        if !o.is_multiple_of(8) || !bytes.len().is_multiple_of(8) {
            return Err(NorFlashErrorKind::NotAligned);
        }
        let dst = self
            .bytes
            .get_mut(o..o + bytes.len())
            .ok_or(NorFlashErrorKind::OutOfBounds)?;
        for (d, s) in dst.iter_mut().zip(bytes) {
            *d &= s;
        }
        Ok(())
    }
}

fn chip() -> RamNor {
    RamNor {
        bytes: [0xFF; 2048],
        erases: 0,
    }
}

#[test]
fn the_store_runs_on_a_nor_flash_driver() {
    let medium = NorFlashMedium::new(chip()).unwrap();
    assert_eq!(
        (medium.page_size(), medium.page_count(), medium.word_size()),
        (512, 4, 8)
    );
    let mut store = TwoSlotStore::new(medium, Config::default(), Instant::ZERO).unwrap();
    assert_eq!(store.load().unwrap(), None, "an erased chip holds nothing");
    store.store(&rec(1)).unwrap();
    let written = store.load().unwrap().unwrap();
    assert_eq!(written.c_r.to_bits(), rec(1).c_r.to_bits());
    // A new boot on the same chip reads it back through the adapter.
    let chip = store.release().release();
    assert!(chip.erases >= 1);
    let mut again = TwoSlotStore::new(
        NorFlashMedium::new(chip).unwrap(),
        Config::default(),
        Instant::ZERO,
    )
    .unwrap();
    assert_eq!(again.load().unwrap(), Some(written));
}

#[test]
fn unaligned_reads_go_through_aligned_blocks() {
    let mut c = chip();
    for (i, b) in c.bytes.iter_mut().enumerate() {
        *b = (i % 251) as u8;
    }
    let mut m = NorFlashMedium::new(c).unwrap();
    for (offset, len) in [(0, 1), (1, 2), (3, 9), (5, 100), (2040, 8), (2047, 1)] {
        let mut buf = vec![0_u8; len];
        m.read(offset, &mut buf).unwrap();
        let expect: Vec<u8> = (offset..offset + len).map(|i| (i % 251) as u8).collect();
        assert_eq!(buf, expect, "{offset}+{len}");
    }
}

#[test]
fn the_medium_contract_is_enforced() {
    let mut m = NorFlashMedium::new(chip()).unwrap();
    assert_eq!(
        m.program(4, &[0; 8]).unwrap_err().kind(),
        ErrorKind::Misaligned
    );
    assert_eq!(
        m.program(0, &[0; 4]).unwrap_err().kind(),
        ErrorKind::Misaligned
    );
    assert_eq!(
        m.program(2048, &[0; 8]).unwrap_err().kind(),
        ErrorKind::OutOfBounds
    );
    assert_eq!(m.erase_page(4).unwrap_err().kind(), ErrorKind::OutOfBounds);
    let mut b = [0_u8; 2];
    assert_eq!(
        m.read(2047, &mut b).unwrap_err().kind(),
        ErrorKind::OutOfBounds
    );
    // Programming clears bits only, through the driver.
    m.program(0, &[0x0F; 8]).unwrap();
    m.program(8, &[0xF0; 8]).unwrap();
    let mut r = [0_u8; 16];
    m.read(0, &mut r).unwrap();
    assert_eq!(r, [[0x0F; 8], [0xF0; 8]].concat()[..]);
    m.erase_page(0).unwrap();
    m.read(0, &mut r).unwrap();
    assert_eq!(r, [0xFF; 16]);
}

/// A chip whose capacity is not a whole number of erase pages.
#[derive(Debug)]
struct Odd;
impl ErrorType for Odd {
    type Error = NorFlashErrorKind;
}
impl ReadNorFlash for Odd {
    const READ_SIZE: usize = 1;
    fn read(&mut self, _: u32, _: &mut [u8]) -> Result<(), Self::Error> {
        Ok(())
    }
    fn capacity(&self) -> usize {
        1000
    }
}
impl NorFlash for Odd {
    const WRITE_SIZE: usize = 4;
    const ERASE_SIZE: usize = 512;
    fn erase(&mut self, _: u32, _: u32) -> Result<(), Self::Error> {
        Ok(())
    }
    fn write(&mut self, _: u32, _: &[u8]) -> Result<(), Self::Error> {
        Ok(())
    }
}

#[test]
fn a_geometry_the_hal_cannot_express_is_refused() {
    assert!(matches!(
        NorFlashMedium::new(Odd),
        Err(NorFlashMediumError::Geometry(_))
    ));
}
