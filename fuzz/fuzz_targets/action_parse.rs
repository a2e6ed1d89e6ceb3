//! Any datagram as an action: never panics; a parsed action is finite, emits,
//! and parses back to itself.
#![no_main]
use libfuzzer_sys::fuzz_target;
use runtime::scr;

fuzz_target!(|data: &[u8]| {
    if let Ok(action) = scr::parse_action(data) {
        for v in [action.accel, action.brake, action.steer, action.clutch] {
            assert!(v.is_finite(), "NaN and inf become 0");
        }
        let mut buf = [0u8; 512];
        let n = scr::emit_action(&action, &mut buf).expect("an action fits 512 bytes");
        assert_eq!(scr::parse_action(&buf[..n]), Ok(action));
    }
});
