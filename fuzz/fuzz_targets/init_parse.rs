//! Any datagram as an init: never panics; a parsed init emits and parses back.
#![no_main]
use libfuzzer_sys::fuzz_target;
use runtime::scr;

fuzz_target!(|data: &[u8]| {
    if let Ok(init) = scr::parse_init(data) {
        let mut buf = [0u8; 1024];
        let n = scr::emit_init(&init, &mut buf).expect("an init fits 1 KiB");
        assert_eq!(scr::parse_init(&buf[..n]), Ok(init));
    }
});
