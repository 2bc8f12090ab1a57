//! The gyro heading on the emulated part: the bias learnt at standstill is
//! removed, and the reported error figures match the error actually made
//! (Monte Carlo over the gyro's noise).

use crosstrack_core::rand::Rng;
use crosstrack_core::time::{Duration, Instant};
use crosstrack_hal::orientation::{ErrorKind, HeadingSample, HeadingSensor};
use crosstrack_imu::emulator::Emulator;
use crosstrack_imu::heading::GapError;
use crosstrack_imu::lsm6dso::I2cInterface;
use crosstrack_imu::{Address, Config, GyroConfig, GyroHeading, Lsm6dso};

type Heading = GyroHeading<Lsm6dso<I2cInterface<Emulator>>>;

fn heading() -> Heading {
    let mut imu = Lsm6dso::new_i2c(
        Emulator::new(Address::High),
        Address::High,
        Config::default(),
    );
    imu.init().unwrap();
    GyroHeading::new(imu, GyroConfig::default()).unwrap()
}

/// The LSM6DSO's noise per sample at 104 Hz: `N·√f`, rad/s.
fn sample_noise() -> f32 {
    GyroConfig::default().noise_density_rad_s_rt_hz * 104_f32.sqrt()
}

/// Runs `ms` ms of 1 ms updates from `t0`: the true rate is `rate(ms)`, the
/// gyro adds `bias` and white noise from `rng`; still for the first
/// `still_ms`. Returns the true heading integrated since the standstill's
/// end and the sample at the end.
fn run(
    h: &mut Heading,
    rng: &mut Rng,
    bias: f32,
    still_ms: u32,
    ms: u32,
    rate: impl Fn(u32) -> f32,
) -> (f32, Option<HeadingSample>) {
    let mut truth = 0.0_f64;
    let mut now = Instant::ZERO;
    let mut last = None;
    for k in 0..ms {
        let still = k < still_ms;
        let r = if still { 0.0 } else { rate(k) };
        truth += f64::from(r) * 1e-3;
        let measured = r + bias + sample_noise() * rng.normal();
        h.gyro_mut()
            .interface_mut()
            .bus_mut()
            .advance(1e-3, [0.0, 0.0, measured]);
        now = now.saturating_add(Duration::from_millis(1));
        if k % 30 == 0 {
            // The executive's 30 ms call, with its judgement of standstill.
            last = h.heading(now, still).unwrap();
        } else {
            h.update(now).unwrap();
        }
    }
    let _ = last;
    (truth as f32, h.heading(now, ms < still_ms).unwrap())
}

#[test]
fn no_heading_before_a_standstill_then_zero_at_the_reference() {
    let mut h = heading();
    let mut rng = Rng::new(1);
    // Moving from the start: no bias, no reference, no heading.
    let (_, s) = run(&mut h, &mut rng, 0.01, 0, 3000, |_| 0.05);
    assert_eq!(s, None);
    // A 1.5 s standstill (longer than the 1 s minimum): heading 0.
    let mut h = heading();
    let (_, s) = run(&mut h, &mut rng, 0.01, 1500, 1500, |_| 0.0);
    let s = s.unwrap();
    assert!(s.rad.abs() < 1e-6, "{}", s.rad);
}

#[test]
fn the_standstill_bias_is_removed_from_a_turning_robot() {
    let mut rng = Rng::new(7);
    // 0.02 rad/s of bias (1.1 °/s: an uncalibrated part), 2 s still, then
    // 30 s of a slow weave (±0.05 rad/s).
    let mut h = heading();
    let (truth, s) = run(&mut h, &mut rng, 0.02, 2000, 32_000, |k| {
        0.05 * (k as f32 * 1e-3 * 0.4).sin()
    });
    let s = s.unwrap();
    let error = s.rad - truth;
    // Uncorrected, the bias alone would be 0.6 rad after 30 s.
    assert!(
        error.abs() < 4.0 * s.std_rad(),
        "error {error} rad, std {}",
        s.std_rad()
    );
    let bias = h.bias_rad_s().unwrap();
    assert!((bias - 0.02).abs() < 4.0 * s.bias_std_rad_s, "{bias}");
}

#[test]
fn the_reported_error_figures_match_the_spread_over_many_gyros() {
    // 200 gyros with different noise, 2 s still, 30 s moving straight:
    // the heading error's spread is the reported total std, and the bias
    // estimate's spread the reported bias std.
    let (mut errors, mut biases, mut reported, mut bias_std) = (Vec::new(), Vec::new(), 0.0, 0.0);
    for seed in 0..200 {
        let mut rng = Rng::new(seed);
        let mut h = heading();
        let (truth, s) = run(&mut h, &mut rng, 0.003, 2000, 32_000, |_| 0.0);
        let s = s.unwrap();
        errors.push(f64::from(s.rad - truth));
        biases.push(f64::from(h.bias_rad_s().unwrap() - 0.003));
        reported = s.std_rad();
        bias_std = s.bias_std_rad_s;
        // One update per ms reads every 104 Hz sample: the walk is N².
        let n = GyroConfig::default().noise_density_rad_s_rt_hz;
        assert!((s.random_walk_rad2_s - n * n).abs() < 0.1 * n * n);
    }
    let rms = |v: &[f64]| (v.iter().map(|x| x * x).sum::<f64>() / v.len() as f64).sqrt();
    let (e, b) = (rms(&errors), rms(&biases));
    // 200 samples: the rms is within ±15 % of σ at 95 %; the emulator's
    // 8.75 mdps quantisation adds a little to the measured σ.
    assert!(
        (e / f64::from(reported) - 1.0).abs() < 0.2,
        "heading error rms {e} rad, reported {reported}"
    );
    assert!(
        (b / f64::from(bias_std) - 1.0).abs() < 0.2,
        "bias error rms {b} rad/s, reported {bias_std}"
    );
}

#[test]
fn a_silent_gyro_is_a_gap_and_a_lost_part_a_timeout() {
    let mut h = heading();
    let mut rng = Rng::new(3);
    run(&mut h, &mut rng, 0.0, 1500, 1500, |_| 0.0);
    // No more samples: 200 ms later the heading reports the gap.
    let later = Instant::from_millis(1700);
    let e = h.heading(later, true).unwrap_err();
    assert_eq!(e, GapError::Gap);
    assert_eq!(
        crosstrack_hal::orientation::Error::kind(&e),
        ErrorKind::Timeout
    );
    h.gyro_mut().interface_mut().bus_mut().nack = true;
    let e = h.heading(Instant::from_millis(1730), true).unwrap_err();
    assert_eq!(
        crosstrack_hal::orientation::Error::kind(&e),
        ErrorKind::Timeout
    );
}
