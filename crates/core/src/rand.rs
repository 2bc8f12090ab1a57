//! A small, seedable, allocation-free pseudo-random source.
//!
//! For simulation, Monte Carlo and fault injection on any target (the
//! simulated plant runs on the Cortex-M4 too), not for cryptography. The
//! generator is xoshiro128++ (Blackman & Vigna), 32-bit so that it is cheap on
//! a 32-bit core, seeded through SplitMix64 so that every `u64` seed, 0
//! included, gives a good state. The sequence for a seed is fixed: it is part
//! of the reproducibility contract of scenario files.

/// xoshiro128++ with Box–Muller normal deviates.
#[derive(Debug, Clone, PartialEq)]
pub struct Rng {
    s: [u32; 4],
    spare_normal: Option<f32>,
}

impl Rng {
    /// A generator whose sequence is determined by `seed`.
    #[must_use]
    pub fn new(seed: u64) -> Self {
        let mut sm = seed;
        let mut next = || {
            sm = sm.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = sm;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        };
        let a = next();
        let b = next();
        #[allow(clippy::cast_possible_truncation)]
        let s = [a as u32, (a >> 32) as u32, b as u32, (b >> 32) as u32];
        Self {
            s,
            spare_normal: None,
        }
    }

    /// A generator for sub-stream `stream` of `seed`: independent streams for
    /// the parts of one simulation (sonar noise, disturbances, faults) so that
    /// changing one part does not shift the random numbers of the others.
    #[must_use]
    pub fn substream(seed: u64, stream: u64) -> Self {
        Self::new(seed ^ stream.wrapping_mul(0xD1B5_4A32_D192_ED03))
    }

    /// The next 32 uniformly distributed bits.
    pub fn next_u32(&mut self) -> u32 {
        let [s0, s1, s2, s3] = self.s;
        let result = s0.wrapping_add(s3).rotate_left(7).wrapping_add(s0);
        let t = s1 << 9;
        let mut n2 = s2 ^ s0;
        let mut n3 = s3 ^ s1;
        let n1 = s1 ^ n2;
        let n0 = s0 ^ n3;
        n2 ^= t;
        n3 = n3.rotate_left(11);
        self.s = [n0, n1, n2, n3];
        result
    }

    /// A uniform deviate in `[0, 1)`, with 24 random bits.
    pub fn uniform(&mut self) -> f32 {
        #[allow(clippy::cast_precision_loss)]
        let x = (self.next_u32() >> 8) as f32;
        x * (1.0 / 16_777_216.0)
    }

    /// A uniform deviate in `[lo, hi)`.
    pub fn uniform_in(&mut self, lo: f32, hi: f32) -> f32 {
        lo + (hi - lo) * self.uniform()
    }

    /// `true` with probability `p` (clamped to `[0, 1]`; NaN counts as 0).
    pub fn chance(&mut self, p: f32) -> bool {
        self.uniform() < p
    }

    /// A standard normal deviate (mean 0, standard deviation 1).
    pub fn normal(&mut self) -> f32 {
        if let Some(z) = self.spare_normal.take() {
            return z;
        }
        // 1 - u is in (0, 1], so the logarithm is finite.
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        let r = crosstrack_fpu::sqrtf(-2.0 * libm::logf(u1));
        let (s, c) = libm::sincosf(core::f32::consts::TAU * u2);
        self.spare_normal = Some(r * s);
        r * c
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn same_seed_same_sequence() {
        let mut a = Rng::new(7);
        let mut b = Rng::new(7);
        for _ in 0..100 {
            assert_eq!(a.next_u32(), b.next_u32());
        }
        assert_ne!(Rng::new(7).next_u32(), Rng::new(8).next_u32());
        assert_ne!(
            Rng::substream(7, 1).next_u32(),
            Rng::substream(7, 2).next_u32()
        );
    }

    #[test]
    #[cfg_attr(miri, ignore = "heavy under Miri: 200 000 draws")]
    fn moments_are_right() {
        let mut r = Rng::new(1);
        let n = 200_000;
        let (mut su, mut sn, mut sn2) = (0.0_f64, 0.0_f64, 0.0_f64);
        for _ in 0..n {
            let u = r.uniform();
            assert!((0.0..1.0).contains(&u));
            su += f64::from(u);
            let z = f64::from(r.normal());
            sn += z;
            sn2 += z * z;
        }
        let n = f64::from(n);
        assert!((su / n - 0.5).abs() < 0.005);
        assert!((sn / n).abs() < 0.01);
        assert!((sn2 / n - 1.0).abs() < 0.015);
    }

    /// Known answers of SplitMix64-seeded xoshiro128++ (from an independent
    /// implementation of the published algorithm): the sequence is part of
    /// the scenario files' reproducibility contract.
    #[test]
    fn known_answers() {
        let mut r = Rng::new(0);
        let got: [u32; 4] = core::array::from_fn(|_| r.next_u32());
        assert_eq!(got, [0x4653_daa3, 0x7392_2b58, 0xb82b_4add, 0xd9fa_bd3b]);
        let mut r = Rng::new(1);
        let got: [u32; 4] = core::array::from_fn(|_| r.next_u32());
        assert_eq!(got, [0x7ff7_8de4, 0x9a17_0265, 0xdac1_27b8, 0x9859_e914]);
        // Sub-stream 2 of seed 1: seed 1 ^ 2·0xD1B5_4A32_D192_ED03.
        let mut r = Rng::substream(1, 2);
        assert_eq!([r.next_u32(), r.next_u32()], [0xcb3f_496d, 0x0810_a30f]);
        // uniform_in(lo, hi) = lo + (hi − lo)·(top 24 bits)/2²⁴.
        let mut r = Rng::new(1);
        let expected = -2.0_f32 + 5.0 * (0x7f_f78d as f32 / 16_777_216.0);
        assert_eq!(r.uniform_in(-2.0, 3.0).to_bits(), expected.to_bits());
    }

    #[test]
    fn chance_respects_extremes() {
        let mut r = Rng::new(3);
        assert!((0..1000).all(|_| !r.chance(0.0)));
        assert!((0..1000).all(|_| r.chance(1.0)));
        assert!((0..1000).all(|_| !r.chance(f32::NAN)));
    }
}
