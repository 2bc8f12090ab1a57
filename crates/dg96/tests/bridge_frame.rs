//! Bridge framing: CRC, byte stuffing, the encoder's vectors, and how the
//! decoder treats malformed input, partial input and garbage.

mod bridge_common;

use bridge_common::{decode_all, encoded, frames, raw_frame, reference_crc, stuffed};
use crosstrack_dg96::bridge::frame::{
    DecodeError, Decoder, Direction, EncodeError, Frame, FrameError, MAX_BODY_LEN, MAX_ENCODED_LEN,
    MAX_PAYLOAD, crc16, crc16_update, encode,
};
use proptest::prelude::*;

fn request(seq: u8, msg_type: u8, payload: &[u8]) -> Frame {
    Frame::new(Direction::Request, seq, msg_type, payload).unwrap()
}

// ---- CRC ----------------------------------------------------------------------

#[test]
fn crc_is_ccitt_false() {
    assert_eq!(crc16(b"123456789"), 0x29B1); // the catalogue's check value
    assert_eq!(crc16(b""), 0xFFFF); // the initial value, no final XOR
    assert_eq!(reference_crc(b"123456789"), 0x29B1);
    assert_eq!(crc16_update(crc16(b"1234"), b"56789"), 0x29B1);
    assert_eq!(crc16_update(0xFFFF, b"123456789"), 0x29B1);
}

// ---- the encoder ----------------------------------------------------------------

#[test]
fn encoder_vectors() {
    // GetTime, seq 0: empty payload; CRC(10 00 08) = 0x0EF7, low byte first.
    assert_eq!(
        encoded(&request(0, 0x08, &[])),
        [0x7E, 0x10, 0x00, 0x08, 0xF7, 0x0E, 0x7E]
    );
    // WritePort { port 3, value 0xA5 }, seq 1.
    assert_eq!(
        encoded(&request(1, 0x03, &[0x03, 0xA5])),
        [0x7E, 0x10, 0x01, 0x03, 0x03, 0xA5, 0xAE, 0x8A, 0x7E]
    );
    // Value(0x5A) as a response (header 0x11), seq 0x2A.
    let value = Frame::new(Direction::Response, 0x2A, 0x83, &[0x5A]).unwrap();
    assert_eq!(
        encoded(&value),
        [0x7E, 0x11, 0x2A, 0x83, 0x5A, 0xA0, 0x1D, 0x7E]
    );
    // The same frames built by hand from the spec.
    assert_eq!(encoded(&value), raw_frame(&[0x11, 0x2A, 0x83, 0x5A]));
}

#[test]
fn flag_and_escape_are_escaped_everywhere() {
    // In the sequence number, the type and the payload.
    let f = request(0x7E, 0x7D, &[0x7E, 0x7D]);
    assert_eq!(
        encoded(&f),
        [
            0x7E, 0x10, 0x7D, 0x5E, 0x7D, 0x5D, 0x7D, 0x5E, 0x7D, 0x5D, 0x4C, 0xEB, 0x7E
        ]
    );
    assert_eq!(frames(&encoded(&f)), [f]);
    // In the CRC: ReadPort { port 122 } has CRC 0x8C7E.
    let f = request(0, 0x04, &[122]);
    assert_eq!(f.crc(), 0x8C7E);
    assert_eq!(
        encoded(&f),
        [0x7E, 0x10, 0x00, 0x04, 0x7A, 0x7D, 0x5E, 0x8C, 0x7E]
    );
    assert_eq!(frames(&encoded(&f)), [f]);
    // 0x5E, 0x5D and 0x20 themselves are not escaped.
    let f = request(0, 0x01, &[0x5E, 0x5D, 0x20]);
    assert_eq!(encoded(&f)[4..7], [0x5E, 0x5D, 0x20]);
    // Only the two flags of a frame are 0x7E.
    let f = request(0x7E, 0x7E, &[0x7E; MAX_PAYLOAD]);
    let wire = encoded(&f);
    assert_eq!(wire.iter().filter(|&&b| b == 0x7E).count(), 2);
    assert_eq!((wire[0], wire[wire.len() - 1]), (0x7E, 0x7E));
}

#[test]
fn empty_and_maximal_payloads() {
    let empty = request(9, 0x07, &[]);
    assert_eq!(empty.body_len(), 5);
    assert_eq!(empty.encoded_len(), 7);
    assert_eq!(frames(&encoded(&empty)), [empty]);

    let max = request(9, 0x06, &[0xA5; MAX_PAYLOAD]);
    assert_eq!(max.body_len(), MAX_BODY_LEN);
    assert_eq!(frames(&encoded(&max)), [max]);

    // Everything escaped but the header byte (never 0x7E or 0x7D): close to
    // the worst case, and within the bound.
    let worst = request(0x7D, 0x7E, &[0x7D; MAX_PAYLOAD]);
    let wire = encoded(&worst);
    assert!(wire.len() <= MAX_ENCODED_LEN);
    assert!(wire.len() >= MAX_ENCODED_LEN - 5);
    assert_eq!(frames(&wire), [worst]);

    assert_eq!(
        Frame::new(Direction::Request, 0, 0, &[0; MAX_PAYLOAD + 1]),
        Err(FrameError::PayloadTooLong(MAX_PAYLOAD + 1))
    );
}

#[test]
fn encode_refuses_a_short_buffer_and_leaves_it_alone() {
    let f = request(1, 0x03, &[0x03, 0xA5]);
    let mut buf = [0xEE; 8];
    assert_eq!(
        encode(&f, &mut buf),
        Err(EncodeError::BufferTooSmall {
            needed: 9,
            available: 8
        })
    );
    assert_eq!(buf, [0xEE; 8]);
    let mut buf = [0; 9];
    assert_eq!(encode(&f, &mut buf), Ok(9));
}

// ---- malformed frames -------------------------------------------------------------

#[test]
fn bad_crc_is_dropped_and_the_next_frame_recovered() {
    let good = request(1, 0x03, &[0x03, 0xA5]);
    let mut bad = encoded(&good);
    bad[4] ^= 0x01; // a payload bit
    let mut wire = bad.clone();
    wire.extend(encoded(&good));
    let mut d = Decoder::new();
    let got: Vec<_> = d.feed(&wire).collect();
    assert_eq!(got, [Err(DecodeError::BadCrc), Ok(good)]);
    assert_eq!(d.stats().bad_crc, 1);
    assert_eq!(d.stats().frames, 1);
    // A swapped CRC byte order is a CRC error too (the CRC is little-endian).
    let mut swapped = encoded(&good);
    swapped.swap(6, 7);
    assert_eq!(decode_all(&swapped), [Err(DecodeError::BadCrc)]);
}

#[test]
fn truncated_frames_are_too_short_or_fail_the_crc() {
    let good = request(1, 0x03, &[0x03, 0xA5]);
    let wire = encoded(&good);
    // Cut after 3 body bytes, then the next frame: its flag ends the stump.
    let mut cut = wire[..4].to_vec();
    cut.extend(&wire);
    assert_eq!(decode_all(&cut), [Err(DecodeError::TooShort), Ok(good)]);
    // Cut after 6 body bytes (one CRC byte missing).
    let mut cut = wire[..7].to_vec();
    cut.extend(&wire);
    assert_eq!(decode_all(&cut), [Err(DecodeError::BadCrc), Ok(good)]);
    // One to four body bytes are too short.
    for n in 1..=4 {
        let mut short = vec![0x7E];
        short.extend(std::iter::repeat_n(0x10, n));
        short.push(0x7E);
        assert_eq!(
            decode_all(&short),
            [Err(DecodeError::TooShort)],
            "{n} bytes"
        );
    }
}

#[test]
fn over_long_frames_resynchronise_on_the_next_flag() {
    let good = request(2, 0x08, &[]);
    let mut wire = vec![0x7E];
    wire.extend([0x00; MAX_BODY_LEN + 10]);
    wire.extend(encoded(&good));
    let mut d = Decoder::new();
    let got: Vec<_> = d.feed(&wire).collect();
    assert_eq!(got, [Err(DecodeError::TooLong), Ok(good)]);
    // The 134th byte failed the frame; the 9 after it were hunted through.
    assert_eq!(d.stats().too_long, 1);
    assert_eq!(d.stats().discarded_bytes, 9);
    // Exactly MAX_BODY_LEN bytes are not too long (just a bad CRC here).
    let mut wire = vec![0x7E];
    wire.extend([0x00; MAX_BODY_LEN]);
    wire.push(0x7E);
    assert_eq!(decode_all(&wire), [Err(DecodeError::BadCrc)]);
}

#[test]
fn bad_escapes_resynchronise() {
    let good = request(3, 0x08, &[]);
    // 7D followed by a byte that does not unescape to 7E/7D: hunt.
    let mut wire = vec![0x7E, 0x10, 0x03, 0x7D, 0x41, 0x99, 0x98];
    wire.extend(encoded(&good));
    let mut d = Decoder::new();
    assert_eq!(
        d.feed(&wire).collect::<Vec<_>>(),
        [Err(DecodeError::BadEscape), Ok(good)]
    );
    assert_eq!(d.stats().bad_escape, 1);
    assert_eq!(d.stats().discarded_bytes, 2);
    // 7D 7D.
    let mut wire = vec![0x7E, 0x10, 0x7D, 0x7D];
    wire.extend(encoded(&good));
    assert_eq!(decode_all(&wire), [Err(DecodeError::BadEscape), Ok(good)]);
    // 7D 7E is an abort: the flag opens the next frame at once.
    let mut wire = vec![0x7E, 0x10, 0x03, 0x7D];
    wire.extend(&encoded(&good)[..]);
    assert_eq!(decode_all(&wire), [Err(DecodeError::BadEscape), Ok(good)]);
}

#[test]
fn a_valid_crc_with_a_bad_header_is_rejected() {
    for header in [0x00, 0x20, 0x12, 0x1F, 0xFF] {
        let wire = raw_frame(&[header, 0, 0x08]);
        assert_eq!(
            decode_all(&wire),
            [Err(DecodeError::BadHeader)],
            "{header:#04x}"
        );
    }
    assert_eq!(frames(&raw_frame(&[0x10, 0, 0x08])).len(), 1);
    assert_eq!(frames(&raw_frame(&[0x11, 0, 0x08])).len(), 1);
}

#[test]
fn an_unknown_type_is_still_a_frame() {
    // Framing does not know message types: that is the message layer's job
    // (and the server answers Error(BadRequest), see bridge_server.rs).
    let f = request(4, 0x42, &[1, 2, 3]);
    assert_eq!(frames(&encoded(&f)), [f]);
}

#[test]
fn idle_flags_are_not_errors() {
    let mut d = Decoder::new();
    assert!(d.feed(&[0x7E; 10]).next().is_none());
    assert_eq!(d.stats().errors(), 0);
    assert!(d.is_idle());
}

// ---- partial, back to back, garbage --------------------------------------------

#[test]
fn a_truncated_frame_completes_when_the_rest_arrives() {
    let f = request(5, 0x06, &[0x21, 0x7E, 0x45, 0x7D]);
    let wire = encoded(&f);
    for split in 0..wire.len() {
        let mut d = Decoder::new();
        assert_eq!(d.feed(&wire[..split]).count(), 0, "split at {split}");
        assert_eq!(d.feed(&wire[split..]).collect::<Vec<_>>(), [Ok(f)]);
    }
    // Byte by byte: nothing until the closing flag.
    let mut d = Decoder::new();
    let (last, head) = wire.split_last().unwrap();
    assert!(head.iter().all(|&b| d.push(b).is_none()));
    assert!(!d.is_idle());
    assert_eq!(d.push(*last), Some(Ok(f)));
    assert!(d.is_idle());
}

#[test]
fn two_frames_back_to_back_with_or_without_a_shared_flag() {
    let a = request(6, 0x04, &[3]);
    let b = request(7, 0x04, &[4]);
    let mut two_flags = encoded(&a);
    two_flags.extend(encoded(&b));
    assert_eq!(decode_all(&two_flags), [Ok(a), Ok(b)]);
    let mut shared = encoded(&a);
    shared.extend(&encoded(&b)[1..]);
    assert_eq!(decode_all(&shared), [Ok(a), Ok(b)]);
}

#[test]
fn garbage_between_frames_costs_one_error_at_most() {
    let a = request(6, 0x04, &[3]);
    let b = request(7, 0x04, &[4]);
    // Before the first flag: discarded, no error.
    let mut wire = b"noise".to_vec();
    wire.extend(encoded(&a));
    // Between frames: read as one bad frame, then b is found.
    wire.extend(b"hello, bridge");
    wire.extend(encoded(&b));
    let mut d = Decoder::new();
    assert_eq!(
        d.feed(&wire).collect::<Vec<_>>(),
        [Ok(a), Err(DecodeError::BadCrc), Ok(b)]
    );
    assert_eq!(d.stats().discarded_bytes, 5);
    assert_eq!(d.stats().errors(), 1);
    // Stuffed garbage looks like a frame but fails the CRC.
    let mut wire = stuffed(&[0x10, 1, 2, 3, 4, 5]);
    wire.extend(encoded(&a));
    assert_eq!(decode_all(&wire), [Err(DecodeError::BadCrc), Ok(a)]);
}

#[test]
fn reset_drops_a_partial_frame() {
    let f = request(8, 0x08, &[]);
    let wire = encoded(&f);
    let mut d = Decoder::new();
    assert_eq!(d.feed(&wire[..4]).count(), 0);
    d.reset();
    // The rest alone is garbage followed by a flag that opens nothing valid.
    assert_eq!(d.feed(&wire[4..]).count(), 0);
    assert_eq!(d.feed(&wire).collect::<Vec<_>>(), [Ok(f)]);
}

// ---- properties -------------------------------------------------------------------

fn frame_strategy() -> impl Strategy<Value = Frame> {
    (
        any::<bool>(),
        any::<u8>(),
        any::<u8>(),
        proptest::collection::vec(any::<u8>(), 0..=MAX_PAYLOAD),
    )
        .prop_map(|(resp, seq, t, payload)| {
            let dir = if resp {
                Direction::Response
            } else {
                Direction::Request
            };
            Frame::new(dir, seq, t, &payload).unwrap()
        })
}

proptest! {
    #[test]
    fn crc_matches_the_reference(data in proptest::collection::vec(any::<u8>(), 0..300)) {
        prop_assert_eq!(crc16(&data), reference_crc(&data));
    }

    #[test]
    fn any_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..3000)) {
        let mut d = Decoder::new();
        let results: Vec<_> = d.feed(&bytes).collect();
        let s = d.stats();
        let ok = results.iter().filter(|r| r.is_ok()).count();
        prop_assert_eq!(ok, s.frames as usize);
        prop_assert_eq!(results.len() - ok, s.errors() as usize);
        for frame in results.iter().flatten() {
            prop_assert!(frame.payload().len() <= MAX_PAYLOAD);
        }
    }

    #[test]
    fn slices_and_single_bytes_agree(
        bytes in proptest::collection::vec(any::<u8>(), 0..600),
        cuts in proptest::collection::vec(any::<prop::sample::Index>(), 0..8),
    ) {
        let mut one = Decoder::new();
        let by_byte: Vec<_> = bytes.iter().filter_map(|&b| one.push(b)).collect();
        let mut points: Vec<usize> = cuts.iter().map(|i| i.index(bytes.len() + 1)).collect();
        points.sort_unstable();
        let mut many = Decoder::new();
        let mut by_slice = Vec::new();
        let mut from = 0;
        for to in points.into_iter().chain([bytes.len()]) {
            by_slice.extend(many.feed(&bytes[from..to]));
            from = to;
        }
        prop_assert_eq!(by_byte, by_slice);
        prop_assert_eq!(one.stats(), many.stats());
    }

    #[test]
    fn frames_survive_surrounding_garbage(
        parts in proptest::collection::vec(
            (proptest::collection::vec(any::<u8>(), 0..200), frame_strategy()), 1..6),
        tail in proptest::collection::vec(any::<u8>(), 0..200),
    ) {
        let mut wire = Vec::new();
        for (garbage, frame) in &parts {
            wire.extend(garbage);
            wire.extend(encoded(frame));
        }
        wire.extend(&tail);
        let found = frames(&wire);
        // Every frame comes out, in order (garbage could, with a chance of
        // about 2^-16 per piece, add a valid frame of its own in between).
        let mut it = found.iter();
        for (_, frame) in &parts {
            prop_assert!(it.any(|f| f == frame), "lost {:?}", frame);
        }
    }

    #[test]
    fn encode_decode_round_trip(frame in frame_strategy()) {
        let wire = encoded(&frame);
        prop_assert_eq!(wire.len(), frame.encoded_len());
        prop_assert!(wire.len() <= MAX_ENCODED_LEN);
        prop_assert_eq!(decode_all(&wire), vec![Ok(frame)]);
    }
}

/// Frames as the hand-written CRC-16 encoded them before the switch to the
/// `crc` crate (with escaped bytes in the header, payload and CRC): the
/// bridge stays compatible with boards already flashed.
#[test]
fn frames_are_bit_exact_with_earlier_bridges() {
    use crosstrack_dg96::bridge::message::{Request, Response};
    for (frame, golden) in [
        (
            Request::GetTime.emit(7),
            &[126_u8, 16, 7, 8, 96, 151, 126][..],
        ),
        (
            Request::AdvanceTime { us: 30_000 }.emit(0x7E),
            &[126, 16, 125, 94, 9, 48, 117, 0, 0, 0, 0, 0, 0, 129, 30, 126][..],
        ),
        (
            Response::Value(0x7D).emit(200),
            &[126, 17, 200, 131, 125, 93, 116, 135, 126][..],
        ),
    ] {
        let mut out = [0_u8; MAX_ENCODED_LEN];
        let n = encode(&frame, &mut out).unwrap();
        assert_eq!(&out[..n], golden, "{frame:?}");
    }
}
