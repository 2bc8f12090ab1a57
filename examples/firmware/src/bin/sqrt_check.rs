//! On-target check of `crosstrack_fpu::sqrtf` (the FPU's `vsqrt.f32`)
//! against `libm::sqrtf` (software), bit for bit: every power of two and its
//! neighbours, zeros, infinities, the smallest subnormals, **every** float
//! of `[1, 4)` (both exponent parities: `√(4ᵏ·x) = 2ᵏ·√x` exactly, so
//! correct rounding there is correct rounding for every normal input) and
//! 300 000 random bit patterns. NaN results (negative and
//! NaN inputs) must be NaN on both; their payloads are not compared.
//! Prints the counts and exits QEMU with success only if nothing differs.
#![no_std]
#![no_main]

use cortex_m_rt::entry;

use crosstrack_firmware::out::{self, Out};

crosstrack_firmware::panic_handler!(a_panic_path_is_reachable_in_the_sqrt_check);

struct Tally {
    checked: u32,
    differ: u32,
    first: Option<u32>,
}

impl Tally {
    #[inline(never)]
    fn check(&mut self, bits: u32) {
        let x = f32::from_bits(core::hint::black_box(bits));
        let (hw, sw) = (crosstrack_fpu::sqrtf(x), libm::sqrtf(x));
        let same = if sw.is_nan() {
            hw.is_nan()
        } else {
            hw.to_bits() == sw.to_bits()
        };
        self.checked += 1;
        if !same {
            self.differ += 1;
            self.first.get_or_insert(bits);
        }
    }
}

#[entry]
fn main() -> ! {
    let mut t = Tally {
        checked: 0,
        differ: 0,
        first: None,
    };
    for sign in [0, 0x8000_0000_u32] {
        for exponent in 0..=255_u32 {
            let p = sign | exponent << 23;
            for bits in [p, p | 1, p | 0x7f_ffff, p.wrapping_sub(1)] {
                t.check(bits);
            }
        }
        for small in 0..64_u32 {
            t.check(sign | small);
        }
    }
    let (one, four) = (1.0_f32.to_bits(), 4.0_f32.to_bits());
    for bits in one..four {
        t.check(bits);
    }
    let mut x = 0x9e37_79b9_u32;
    for _ in 0..300_000 {
        x ^= x << 13;
        x ^= x >> 17;
        x ^= x << 5;
        t.check(x);
    }
    let mut o = Out::new();
    o.str("sqrt_check: ")
        .u32(t.checked)
        .str(" inputs, ")
        .u32(t.differ)
        .str(" differ");
    if let Some(bits) = t.first {
        o.str(", the first at bits ").hex(bits);
    }
    o.str(if t.differ == 0 {
        "\nPASS\n"
    } else {
        "\nFAIL\n"
    });
    out::exit(t.differ == 0)
}
