//! Bridge messages: the payload of every request and response byte by byte,
//! the parse errors, and round trips through frames and bytes.

mod bridge_common;

use bridge_common::{decode_all, encoded, request, response};
use crosstrack_core::dead_reckoning::Pose;
use crosstrack_core::tracks::Tracks;
use crosstrack_dg96::bridge::frame::{Direction, Frame};
use crosstrack_dg96::bridge::message::{
    Batch, BatchError, BoardInfo, ErrorCode, MAX_BATCH_OPS, MAX_PINGS, Op, ParseError, Pings,
    PlantIdentity, Request, Response, Truth, Values, msg_type,
};
use crosstrack_hal::orientation::{Echo, Ping, SonarId};
use crosstrack_hal::parallel_bus::ErrorKind;
use crosstrack_hal::time::Instant;
use proptest::prelude::*;

fn req(t: u8, payload: &[u8]) -> Frame {
    Frame::new(Direction::Request, 0, t, payload).unwrap()
}

fn resp(t: u8, payload: &[u8]) -> Frame {
    Frame::new(Direction::Response, 0, t, payload).unwrap()
}

/// `(message, type byte, payload)`: the tables of the module docs.
fn request_vectors() -> Vec<(Request, u8, Vec<u8>)> {
    let batch = Batch::from_ops(&[
        Op::SetDirection {
            port: 0,
            mask: 0xFF,
        },
        Op::Write {
            port: 0,
            value: 0x12,
        },
        Op::WriteBit {
            port: 5,
            bit: 0,
            value: true,
        },
        Op::WriteBit {
            port: 5,
            bit: 0,
            value: false,
        },
        Op::Read { port: 31 },
    ])
    .unwrap();
    vec![
        (Request::Hello { version: 1 }, 0x01, vec![1]),
        (
            Request::SetDirection {
                port: 3,
                mask: 0xFF,
            },
            0x02,
            vec![3, 0xFF],
        ),
        (
            Request::WritePort {
                port: 3,
                value: 0xA5,
            },
            0x03,
            vec![3, 0xA5],
        ),
        (Request::ReadPort { port: 11 }, 0x04, vec![11]),
        (
            Request::WriteBit {
                port: 5,
                bit: 2,
                value: true,
            },
            0x05,
            vec![5, 2, 1],
        ),
        (
            Request::Batch(batch),
            0x06,
            vec![0x00, 0xFF, 0x20, 0x12, 0x85, 0, 0x65, 0, 0x5F],
        ),
        (Request::Batch(Batch::new()), 0x06, vec![]),
        (Request::PollSonar, 0x07, vec![]),
        (Request::GetTime, 0x08, vec![]),
        (
            Request::AdvanceTime { us: 30_000 },
            0x09,
            vec![0x30, 0x75, 0, 0, 0, 0, 0, 0],
        ),
        (Request::GetTruth, 0x0A, vec![]),
        (
            Request::Reset {
                seed: 0x0807_0605_0403_0201,
            },
            0x0B,
            vec![1, 2, 3, 4, 5, 6, 7, 8],
        ),
        (Request::GetPlant, 0x0C, vec![]),
    ]
}

fn response_vectors() -> Vec<(Response, u8, Vec<u8>)> {
    let pings = Pings::from_slice(&[
        Ping {
            sensor: SonarId::Rear,
            at: Instant::from_micros(0x0102),
            echo: Echo::Range(1.0), // 0x3F80_0000
        },
        Ping {
            sensor: SonarId::Front,
            at: Instant::from_micros(3),
            echo: Echo::None,
        },
    ])
    .unwrap();
    vec![
        (
            Response::Hello(BoardInfo {
                protocol_version: 1,
                port_count: 12,
                max_batch_ops: 48,
                max_pings: 8,
                virtual_time: true,
            }),
            0x81,
            vec![1, 12, 48, 8, 1],
        ),
        (Response::Done, 0x82, vec![]),
        (Response::Value(0x5A), 0x83, vec![0x5A]),
        (
            Response::Batch(Values::from_slice(&[1, 2, 3]).unwrap()),
            0x86,
            vec![1, 2, 3],
        ),
        (
            Response::Pings {
                pings,
                overrun: true,
            },
            0x87,
            vec![
                1, //
                0b11, 0x02, 0x01, 0, 0, 0, 0, 0, 0, 0x00, 0x00, 0x80, 0x3F, //
                0b00, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
            ],
        ),
        (
            Response::Time(Instant::from_micros(0x0102_0304_0506_0708)),
            0x88,
            vec![8, 7, 6, 5, 4, 3, 2, 1],
        ),
        (
            Response::Truth(Truth {
                at: Instant::from_micros(0x0102),
                pose: Pose {
                    x_mm: 1.0,      // 0x3F80_0000
                    y_mm: -2.0,     // 0xC000_0000
                    theta_rad: 0.5, // 0x3F00_0000
                },
                ground_speed_mm_s: Tracks::new(100.0, 0.25), // 0x42C8_0000, 0x3E80_0000
                slip: Tracks::new(0.0, -0.0),
            }),
            0x8A,
            vec![
                0x02, 0x01, 0, 0, 0, 0, 0, 0, //
                0, 0, 0x80, 0x3F, 0, 0, 0, 0xC0, 0, 0, 0, 0x3F, //
                0, 0, 0xC8, 0x42, 0, 0, 0x80, 0x3E, //
                0, 0, 0, 0, 0, 0, 0, 0x80,
            ],
        ),
        (
            Response::Plant(PlantIdentity {
                fingerprint: 0x0403_0201,
                c_r_true: 1.0, // 0x3F80_0000
            }),
            0x8C,
            vec![1, 2, 3, 4, 0, 0, 0x80, 0x3F],
        ),
        (
            Response::Error {
                code: ErrorCode::Bus(ErrorKind::InvalidPort),
                index: 4,
            },
            0xFF,
            vec![0x01, 4],
        ),
        (Response::error(ErrorCode::BadRequest), 0xFF, vec![0x10, 0]),
        (Response::error(ErrorCode::Unsupported), 0xFF, vec![0x11, 0]),
    ]
}

#[test]
fn requests_byte_by_byte() {
    for (message, t, payload) in request_vectors() {
        let frame = message.emit(0x42);
        assert_eq!(frame.direction(), Direction::Request);
        assert_eq!(frame.seq(), 0x42);
        assert_eq!(frame.msg_type(), t, "{message:?}");
        assert_eq!(frame.payload(), payload, "{message:?}");
        assert_eq!(Request::parse(&frame), Ok(message));
    }
}

#[test]
fn responses_byte_by_byte() {
    for (message, t, payload) in response_vectors() {
        let frame = message.emit(0x42);
        assert_eq!(frame.direction(), Direction::Response);
        assert_eq!(frame.msg_type(), t, "{message:?}");
        assert_eq!(frame.payload(), payload, "{message:?}");
        assert_eq!(Response::parse(&frame), Ok(message));
    }
}

#[test]
fn type_constants_match_the_tables() {
    assert_eq!(msg_type::HELLO, 0x01);
    assert_eq!(msg_type::ADVANCE_TIME, 0x09);
    assert_eq!(msg_type::HELLO_REPLY, 0x81);
    assert_eq!(msg_type::ERROR, 0xFF);
}

#[test]
fn wrong_direction_is_refused() {
    let frame = Request::GetTime.emit(1);
    assert_eq!(Response::parse(&frame), Err(ParseError::WrongDirection));
    let frame = Response::Done.emit(1);
    assert_eq!(Request::parse(&frame), Err(ParseError::WrongDirection));
}

#[test]
fn unknown_types_are_refused() {
    for t in [0x00, 0x0D, 0x42, 0x80, 0x81, 0xFF] {
        assert_eq!(
            Request::parse(&req(t, &[])),
            Err(ParseError::UnknownType(t))
        );
    }
    for t in [0x00, 0x01, 0x84, 0x85, 0x89, 0xFE] {
        assert_eq!(
            Response::parse(&resp(t, &[])),
            Err(ParseError::UnknownType(t))
        );
    }
}

#[test]
fn wrong_lengths_are_refused() {
    use ParseError::BadLength;
    for (t, payload) in [
        (0x01, &[][..]),
        (0x01, &[1, 2]),
        (0x02, &[3]),
        (0x03, &[3, 4, 5]),
        (0x04, &[]),
        (0x05, &[5, 2]),
        (0x06, &[0x00]), // a set-direction op without its mask
        (0x07, &[0]),
        (0x08, &[0]),
        (0x09, &[0; 7]),
        (0x09, &[0; 9]),
        (0x0A, &[0]),
        (0x0B, &[0; 7]),
    ] {
        assert_eq!(
            Request::parse(&req(t, payload)),
            Err(BadLength),
            "{t:#04x} {payload:?}"
        );
    }
    // More than MAX_BATCH_OPS ops, although they fit in a payload.
    assert_eq!(
        Request::parse(&req(0x06, &[0x40; MAX_BATCH_OPS + 1])),
        Err(BadLength)
    );
    assert!(Request::parse(&req(0x06, &[0x40; MAX_BATCH_OPS])).is_ok());
    for (t, payload) in [
        (0x81, &[1, 12, 48, 8][..]),
        (0x82, &[0]),
        (0x83, &[]),
        (0x86, &[0; MAX_BATCH_OPS + 1]),
        (0x87, &[]),
        (0x87, &[0, 1, 2]),
        (0x88, &[0; 4]),
        (0x8A, &[0; 35]),
        (0x8A, &[0; 37]),
        (0xFF, &[0x10]),
    ] {
        assert_eq!(
            Response::parse(&resp(t, payload)),
            Err(BadLength),
            "{t:#04x} {payload:?}"
        );
    }
    // More than MAX_PINGS pings.
    let mut too_many = vec![0];
    too_many.extend(std::iter::repeat_n(0, 13 * (MAX_PINGS + 1)));
    assert_eq!(Response::parse(&resp(0x87, &too_many)), Err(BadLength));
}

#[test]
fn out_of_range_values_are_refused() {
    use ParseError::BadValue;
    assert_eq!(Request::parse(&req(0x05, &[5, 2, 2])), Err(BadValue));
    for kind in 5..8_u8 {
        assert_eq!(Request::parse(&req(0x06, &[kind << 5, 0])), Err(BadValue));
    }
    assert_eq!(
        Response::parse(&resp(0x81, &[1, 12, 48, 8, 2])),
        Err(BadValue)
    );
    assert_eq!(Response::parse(&resp(0x87, &[2])), Err(BadValue));
    let mut ping = vec![0, 0b100];
    ping.extend([0; 12]);
    assert_eq!(Response::parse(&resp(0x87, &ping)), Err(BadValue));
    let mut no_echo_with_range = vec![0, 0b00];
    no_echo_with_range.extend([0; 8]);
    no_echo_with_range.extend(1.0_f32.to_bits().to_le_bytes());
    assert_eq!(
        Response::parse(&resp(0x87, &no_echo_with_range)),
        Err(BadValue)
    );
    for code in [0x00, 0x07, 0x0F, 0x12, 0xFF] {
        assert_eq!(Response::parse(&resp(0xFF, &[code, 0])), Err(BadValue));
    }
}

#[test]
fn batches_are_bounded() {
    let mut batch = Batch::new();
    for _ in 0..MAX_BATCH_OPS {
        batch.push(Op::Read { port: 0 }).unwrap();
    }
    assert_eq!(batch.push(Op::Read { port: 0 }), Err(BatchError::Full));
    assert_eq!(batch.len(), MAX_BATCH_OPS);
    assert_eq!(
        Batch::new().push(Op::Write { port: 32, value: 0 }),
        Err(BatchError::PortOutOfRange(32))
    );
    // The largest batch fits in one frame.
    let ops = [Op::Write {
        port: 31,
        value: 0x7E,
    }; MAX_BATCH_OPS];
    let frame = Request::Batch(Batch::from_ops(&ops).unwrap()).emit(0);
    assert_eq!(frame.payload().len(), 2 * MAX_BATCH_OPS);
    assert!(Values::from_slice(&[0; MAX_BATCH_OPS + 1]).is_none());
    assert!(Pings::from_slice(&[bridge_common::test_ping(0); MAX_PINGS + 1]).is_none());
}

#[test]
fn error_codes_map_to_bus_kinds() {
    assert_eq!(ErrorCode::BadRequest.bus_kind(), ErrorKind::Protocol);
    assert_eq!(ErrorCode::Unsupported.bus_kind(), ErrorKind::Unsupported);
    assert_eq!(
        ErrorCode::Bus(ErrorKind::Timeout).bus_kind(),
        ErrorKind::Timeout
    );
    for byte in 0..=255 {
        if let Some(code) = ErrorCode::from_u8(byte) {
            assert_eq!(code.to_u8(), byte);
        }
    }
}

#[test]
fn a_nan_range_survives_by_its_bits() {
    let nan = f32::from_bits(0x7FC0_1234);
    let pings = Pings::from_slice(&[Ping {
        sensor: SonarId::Front,
        at: Instant::ZERO,
        echo: Echo::Range(nan),
    }])
    .unwrap();
    let frame = Response::Pings {
        pings,
        overrun: false,
    }
    .emit(0);
    let Response::Pings { pings, .. } = Response::parse(&frame).unwrap() else {
        panic!()
    };
    let Echo::Range(r) = pings.as_slice()[0].echo else {
        panic!()
    };
    assert_eq!(r.to_bits(), 0x7FC0_1234);
}

proptest! {
    #[test]
    fn requests_round_trip(message in request(), seq in any::<u8>()) {
        let frame = message.emit(seq);
        let wire = encoded(&frame);
        let back = decode_all(&wire);
        prop_assert_eq!(back.len(), 1);
        let back = back[0].unwrap();
        prop_assert_eq!(back.seq(), seq);
        prop_assert_eq!(Request::parse(&back), Ok(message));
    }

    #[test]
    fn responses_round_trip(message in response(), seq in any::<u8>()) {
        let frame = message.emit(seq);
        let back = decode_all(&encoded(&frame))[0].unwrap();
        prop_assert_eq!(back.seq(), seq);
        prop_assert_eq!(Response::parse(&back), Ok(message));
    }

    #[test]
    fn parsing_any_frame_never_panics(
        resp in any::<bool>(),
        t in any::<u8>(),
        payload in proptest::collection::vec(any::<u8>(), 0..=128),
    ) {
        let dir = if resp { Direction::Response } else { Direction::Request };
        let frame = Frame::new(dir, 0, t, &payload).unwrap();
        // What parses re-emits to the same payload: parse is strict.
        if let Ok(m) = Request::parse(&frame) {
            prop_assert_eq!(m.emit(0), frame);
        }
        if let Ok(m) = Response::parse(&frame) {
            prop_assert_eq!(m.emit(0), frame);
        }
    }
}
