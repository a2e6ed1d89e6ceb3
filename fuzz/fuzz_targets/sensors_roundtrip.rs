//! Any datagram: parse never panics; whatever parses emits, and the emitted
//! message parses back to the same sensors (bit for bit).
#![no_main]
use libfuzzer_sys::fuzz_target;
use runtime::scr::{self, ServerMessage};

fuzz_target!(|data: &[u8]| {
    let _ = ServerMessage::parse(data);
    if let Ok(sensors) = scr::parse_sensors(data) {
        let mut buf = [0u8; scr::MAX_MESSAGE_LEN];
        let n = scr::emit_sensors(&sensors, &mut buf).expect("any sensors fit the max message");
        let again = scr::parse_sensors(&buf[..n]).expect("emitted message parses");
        let bits = |s: &scr::Sensors| {
            let mut b = [0u8; scr::MAX_MESSAGE_LEN];
            let n = scr::emit_sensors(s, &mut b).unwrap();
            (b, n)
        };
        assert!(bits(&sensors).0[..n] == bits(&again).0[..n], "emit -> parse -> emit is stable");
    }
});
